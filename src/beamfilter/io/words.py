"""Sensor words as text (docs/filters.md).

A word is observations separated by whitespace or commas (``a b' c``); a directed beam's negative
crossing is its label followed by ``'``. When every label of the environment is one character the
compact form without separators is accepted too (``ab'c``). The empty string is the empty word.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

from beamfilter.errors import ParseError
from beamfilter.observation import Observation, Word

__all__ = ["Alphabet", "format_word", "parse_word"]

_SEPARATORS = re.compile(r"[\s,]+")


class Alphabet:
    """The labels of an environment and whether each is directed.

    Examples
    --------
    >>> abc = Alphabet({"a": True, "b": False})
    >>> [str(o) for o in parse_word("a b a'", abc)]
    ['a', 'b', "a'"]
    >>> [str(o) for o in parse_word("ab'a", Alphabet({"a": False, "b": True}))]
    ['a', "b'", 'a']
    """

    def __init__(self, directed: Mapping[str, bool]) -> None:
        self.directed: dict[str, bool] = dict(directed)

    @classmethod
    def of(cls, env: object) -> Alphabet:
        """The alphabet of an :class:`~beamfilter.environment.Environment`."""
        beams = getattr(env, "beams", ())
        return cls({b.label: b.directed for b in beams})

    @property
    def compact(self) -> bool:
        """Whether the compact (unseparated) form is allowed: every label one character."""
        return bool(self.directed) and all(len(label) == 1 for label in self.directed)

    def observation(self, token: str, index: int) -> Observation:
        """Turn one token into an observation, or raise :class:`ParseError` naming ``index``."""
        negative = token.endswith("'")
        label = token[:-1] if negative else token
        if label not in self.directed:
            known = ", ".join(sorted(self.directed)) or "none"
            raise ParseError(index, token, f"unknown beam label (known labels: {known})")
        if negative and not self.directed[label]:
            raise ParseError(index, token,
                             f"beam {label!r} is undirected; it has no direction mark")
        return Observation(label, negative)

    def observations(self) -> tuple[Observation, ...]:
        out = []
        for label, directed in self.directed.items():
            out.append(Observation(label))
            if directed:
                out.append(Observation(label, True))
        return tuple(out)


def _tokens(text: str, alphabet: Alphabet) -> list[str]:
    stripped = text.strip()
    if not stripped:
        return []
    parts = [t for t in _SEPARATORS.split(stripped) if t]
    if alphabet.compact and len(parts) == 1 and len(parts[0]) > 1:
        word = parts[0]
        # compact form: every label one character, optionally followed by a mark
        tokens: list[str] = []
        for ch in word:
            if ch == "'" and tokens and not tokens[-1].endswith("'"):
                tokens[-1] += ch
            else:
                tokens.append(ch)
        return tokens
    if alphabet.compact and any(len(p.rstrip("'")) > 1 for p in parts):
        out: list[str] = []
        for p in parts:
            out.extend(_tokens(p, alphabet))
        return out
    return parts


def parse_word(text: str | Iterable[str], alphabet: Alphabet) -> Word:
    """Parse a sensor word (text, or an iterable of tokens) into observations.

    Raises
    ------
    ParseError
        For an unknown label or a direction mark on an undirected label, with the 0-based position
        of the token.
    """
    tokens = _tokens(text, alphabet) if isinstance(text, str) else list(text)
    return tuple(alphabet.observation(t, i) for i, t in enumerate(tokens))


def format_word(word: Iterable[Observation], *, compact: bool = False) -> str:
    """The text form of a word: separated by spaces, or run together when ``compact``.

    Examples
    --------
    >>> format_word([Observation("a"), Observation("b", True)])
    "a b'"
    """
    return ("" if compact else " ").join(str(o) for o in word)
