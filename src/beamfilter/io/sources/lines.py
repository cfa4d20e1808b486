"""Lines of a log, one at a time, as live items: JSON Lines, CSV or plain word text.

:class:`LineParser` is what every file-like source reads with (a file, a followed file, standard
input; the batch engine's log reader too): it picks the format as
:func:`beamfilter.io.logs.read_events` does — by the file suffix, else by the first non-blank
line — and turns each line into :class:`~beamfilter.io.sources.base.Received` events, or a
:class:`~beamfilter.io.sources.base.Rejected` item naming the bad line (or token); it never
stops at a bad line. The sources themselves are in :mod:`beamfilter.io.sources.files`.
"""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

from beamfilter.errors import ParseError, SourceError
from beamfilter.io.logs import Event, parse_event, sniff_format
from beamfilter.io.sources.base import Item, Received, Rejected, now, stamp
from beamfilter.words import Alphabet, parse_word, tokenize

__all__ = ["LineParser"]

_FIELDS = ("t", "label", "dir", "seq", "source")
_SUFFIXES = {".jsonl": "jsonl", ".json": "jsonl", ".ndjson": "jsonl", ".csv": "csv",
             ".txt": "word", ".word": "word", ".words": "word"}
_SHOWN = 80


def _shown(text: str) -> str:
    text = text.strip()
    return text if len(text) <= _SHOWN else text[: _SHOWN - 1] + "…"


class LineParser:
    """Turn lines of a log, one at a time, into items.

    Parameters
    ----------
    name
        The source name put on events that do not name their own source.
    format
        ``"auto"``, ``"jsonl"``, ``"csv"`` or ``"word"``.
    alphabet
        For word text: parse exactly like :func:`~beamfilter.words.parse_word` (compact form,
        direction marks checked). Without it a token ``a`` reads as ``dir=1``, ``a'`` as ``-1``.
    number_lines
        Give events without a ``seq`` their line (or token) number as ``seq``.
    suffix_hint
        A file name whose suffix may fix the format.

    Examples
    --------
    >>> p = LineParser("demo")
    >>> [type(i).__name__ for i in p.feed('{"label": "a", "dir": 1}', 0) + p.feed("{oops", 1)]
    ['Received', 'Rejected']
    """

    def __init__(self, name: str, format: str = "auto", *, alphabet: Alphabet | None = None,
                 number_lines: bool = True, suffix_hint: str | None = None) -> None:
        if format not in ("auto", "jsonl", "csv", "word"):
            raise SourceError(f"unknown log format {format!r} (known: auto, jsonl, csv, word)")
        self.name = name
        self.format = format
        if format == "auto" and suffix_hint:
            self.format = _SUFFIXES.get(Path(suffix_hint).suffix.lower(), "auto")
        self.alphabet = alphabet
        self.number_lines = number_lines
        self._header: list[str] | None = None
        self._tokens = 0
        #: How many events got their line (token) number as seq.
        self.numbered = 0

    def feed(self, line: str, lineno: int, received: float | None = None) -> list[Item]:
        """Items of one line (without its newline); ``lineno`` is 0-based."""
        at = now() if received is None else received
        stripped = line.strip()
        if stripped.startswith("\ufeff"):
            stripped = stripped[1:]
        if not stripped:
            return []
        if self.format == "auto":
            if stripped.startswith("#"):
                return []
            self.format = sniff_format(stripped)
        try:
            if self.format == "jsonl":
                return self._jsonl(stripped, lineno, at)
            if self.format == "csv":
                return self._csv(stripped, lineno, at)
            return self._word(stripped, lineno, at)
        except Exception as exc:  # one bad line must never stop a watcher
            where = f"line {lineno}"
            return [Rejected(self.name, where, _shown(stripped),
                             f"unreadable ({type(exc).__name__}: {_shown(str(exc))})", at,
                             replay_key=where)]

    def _received(self, event: Event, natural: int, position: str, at: float) -> Received:
        if event.seq is None and self.number_lines:
            event = replace(event, seq=natural)
            self.numbered += 1
            return Received(stamp(event, self.name), at, position, numbered=True)
        return Received(stamp(event, self.name), at, position)

    def _bad_line(self, text: str, lineno: int, at: float, problem: str) -> list[Item]:
        """A line that is no event, keyed by its line so a second reading logs it once."""
        return [Rejected(self.name, f"line {lineno}", _shown(text), problem, at,
                         replay_key=f"line {lineno}")]

    def _jsonl(self, text: str, lineno: int, at: float) -> list[Item]:
        if text.startswith("#"):
            return []
        try:
            event = parse_event(text, lineno, source_name=self.name)
        except ParseError as exc:
            return self._bad_line(text, lineno, at, exc.problem)
        return [self._received(event, lineno, f"line {lineno}", at)]

    def _csv(self, text: str, lineno: int, at: float) -> list[Item]:
        try:
            row = next(csv.reader([text]))
        except (csv.Error, StopIteration) as exc:
            return self._bad_line(text, lineno, at, f"bad CSV ({exc})")
        if self._header is None:
            header = [c.strip().lower() for c in row]
            if "label" not in header:
                return self._bad_line(text, lineno, at,
                                      "CSV header has no 'label' column (waiting for one)")
            self._header = header
            return []
        if len(row) > len(self._header):
            return self._bad_line(text, lineno, at,
                                  f"{len(row)} cells but the header has {len(self._header)}")
        record = {h: c for h, c in zip(self._header, row, strict=False) if h in _FIELDS}
        try:
            event = parse_event(record, lineno, source_name=self.name)
        except ParseError as exc:
            return self._bad_line(text, lineno, at, exc.problem)
        return [self._received(event, lineno, f"line {lineno}", at)]

    def _word(self, text: str, lineno: int, at: float) -> list[Item]:
        out: list[Item] = []
        for token in tokenize(text):
            pieces: list[tuple[str, int | None]] = []
            problem = None
            if self.alphabet is not None:
                try:
                    word = parse_word(token, self.alphabet)
                except ParseError as exc:
                    problem = exc.problem
                else:
                    for o in word:
                        directed = self.alphabet.directed[o.label]
                        pieces.append((o.label, (-1 if o.negative else 1) if directed else None))
            else:
                negative = token.endswith("'")
                label = token[:-1] if negative else token
                if not label or "'" in label:
                    problem = "a token is a label, optionally followed by one '"
                else:
                    pieces.append((label, -1 if negative else 1))
            if problem is not None:
                where = f"token {self._tokens} (line {lineno})"
                out.append(Rejected(self.name, where, _shown(token), problem, at,
                                    replay_key=where))
                self._tokens += 1
                continue
            for label, d in pieces:
                k = self._tokens
                self._tokens += 1
                out.append(self._received(Event(label, d, index=k), k,
                                          f"token {k} (line {lineno})", at))
        return out
