"""Sensor words as text: the one tokenizer and the one word normaliser (docs/filters.md).

A word is observations separated by whitespace or commas (``a b' c``); a directed beam's negative
crossing is its label followed by ``'``. When every label of the environment is one character the
compact form without separators is accepted too (``ab'c``). The empty string is the empty word.

This module sits in the base layer beside :mod:`beamfilter.observation` (the values a word is
made of) because every layer reads words: the filters and the reduction parse them, the log
readers and live sources split them, the CLI prints them. :func:`tokenize` is the only place the
separator and the compact form are written down; :func:`parse_word` is the only place text or
tokens become a :data:`~beamfilter.observation.Word`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

from beamfilter.errors import ParseError
from beamfilter.observation import Observation, Word

__all__ = ["Alphabet", "format_word", "parse_word", "tokenize"]

_SEPARATORS = re.compile(r"[\s,]+")
# compact form: each label is one character, optionally followed by its direction mark; a stray
# mark stays a token of its own so the error can name it
_COMPACT = re.compile(r"[^']'?|'")


def tokenize(text: str, *, compact: bool = False) -> list[str]:
    """Split word text into tokens at whitespace and commas.

    With ``compact`` a token of more than one label character is further read as one-character
    labels, each optionally followed by ``'`` (the compact form, for alphabets whose labels are
    all one character).

    Examples
    --------
    >>> tokenize(" a, b'  c ")
    ['a', "b'", 'c']
    >>> tokenize("ab'c a", compact=True)
    ['a', "b'", 'c', 'a']
    >>> tokenize("")
    []
    """
    parts = [t for t in _SEPARATORS.split(text) if t]
    if not compact:
        return parts
    out: list[str] = []
    for part in parts:
        # a part that is one label with its marks stays whole, so an error names all of it
        out.extend(_COMPACT.findall(part) if len(part.rstrip("'")) > 1 else (part,))
    return out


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
        """Every observation of the alphabet, each label's positive crossing first."""
        out = []
        for label, directed in self.directed.items():
            out.append(Observation(label))
            if directed:
                out.append(Observation(label, True))
        return tuple(out)


def parse_word(text: str | Iterable[str | Observation], alphabet: Alphabet) -> Word:
    """Normalise a sensor word (text, or an iterable of tokens and observations) to observations.

    Text is split by :func:`tokenize` (the compact form when ``alphabet`` allows it); each token
    becomes an observation through ``alphabet``. Observations pass through unchanged: whoever
    looks them up (a filter's code table) names an unknown one.

    Raises
    ------
    ParseError
        For an unknown label, a direction mark on an undirected label, or an item that is neither
        a token nor an observation, with the 0-based position of the item.

    Examples
    --------
    >>> ab = Alphabet({"a": True, "b": False})
    >>> parse_word(["a'", Observation("b")], ab)
    (Observation("a'"), Observation('b'))
    >>> parse_word("a c", ab)
    Traceback (most recent call last):
    ...
    beamfilter.errors.ParseError: position 2: 'c': unknown beam label (known labels: a, b)
    """
    if isinstance(text, str):
        tokens: Iterable[str | Observation] = tokenize(text, compact=alphabet.compact)
    else:
        tokens = text
    out: list[Observation] = []
    for i, t in enumerate(tokens):
        if isinstance(t, Observation):
            out.append(t)
        elif isinstance(t, str):
            out.append(alphabet.observation(t, i))
        else:
            raise ParseError(i, repr(t), "not an observation")
    return tuple(out)


def format_word(word: Iterable[Observation], *, compact: bool = False) -> str:
    """The text form of a word: separated by spaces, or run together when ``compact``.

    Examples
    --------
    >>> format_word([Observation("a"), Observation("b", True)])
    "a b'"
    """
    return ("" if compact else " ").join(str(o) for o in word)
