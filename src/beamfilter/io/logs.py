"""Event logs of real deployments (docs/filters.md): JSON Lines, CSV and plain word text.

One event is one beam crossing::

    {"t": 12.5, "label": "a", "dir": 1, "seq": 7, "source": "door"}

The fields (``label`` required; ``dir``, ``t``, ``seq``, ``source``) and how an event becomes an
observation are described in :mod:`beamfilter.io.events`, where :class:`Event` lives.

Other keys are ignored, so logs may carry extra fields. CSV files use the same names as columns,
in any order; empty cells mean "absent". In a JSON Lines file blank lines and lines starting with
``#`` are skipped.

Events are returned sorted by ``seq`` when *every* event has one (a stable sort: events with the
same ``seq`` keep their file order), else in file order.

``Event.index`` is where the event came from: the 0-based **line number** in a JSON Lines or CSV
file (the CSV header is line 0, so the first CSV record has index 1), and the 0-based token
position in a word file. Errors (:class:`~beamfilter.errors.ParseError`) carry the same index.
"""

from __future__ import annotations

import csv
import io
import sys
from collections.abc import Iterable, Iterator
from os import PathLike
from pathlib import Path
from typing import TextIO

from beamfilter.errors import ParseError, UnknownFormatError
from beamfilter.io.events import (
    SEQ_LIMIT,
    Event,
    event_from_observation,
    event_observation,
    event_to_json,
    excerpt,
    format_event,
    parse_event,
)
from beamfilter.observation import Word
from beamfilter.words import Alphabet, parse_word, tokenize

__all__ = [
    "FORMATS",
    "SEQ_LIMIT",
    "Event",
    "event_from_observation",
    "event_observation",
    "event_to_json",
    "events_to_word",
    "format_event",
    "parse_event",
    "read_events",
    "read_word_log",
    "sniff_format",
]

#: The formats :func:`read_events` understands ("auto" picks one of the others).
FORMATS = ("auto", "jsonl", "csv", "word")

_FIELDS = ("t", "label", "dir", "seq", "source")
_SUFFIXES = {".jsonl": "jsonl", ".json": "jsonl", ".ndjson": "jsonl", ".csv": "csv",
             ".txt": "word", ".word": "word", ".words": "word"}


def sniff_format(text: str, name: str | None = None) -> str:
    """Guess the format of a log: by the file suffix, else by the content.

    Examples
    --------
    >>> sniff_format('{"label": "a"}\\n'), sniff_format("t,label\\n0,a\\n"), sniff_format("a b'")
    ('jsonl', 'csv', 'word')
    >>> sniff_format("", "events.csv")
    'csv'
    """
    if name:
        fmt = _SUFFIXES.get(Path(name).suffix.lower())
        if fmt is not None:
            return fmt
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if stripped.startswith("{"):
            return "jsonl"
        header = [c.strip().strip('"').lower() for c in stripped.split(",")]
        if "label" in header:
            return "csv"
        return "word"
    return "word"


def _jsonl(text: str, name: str | None) -> Iterator[Event]:
    for i, line in enumerate(text.splitlines()):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        yield parse_event(stripped, i, source_name=name)


def _csv(text: str, name: str | None) -> Iterator[Event]:
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    for row in reader:
        line = reader.line_num - 1
        if not any(cell.strip() for cell in row):
            continue
        if header is None:
            header = [c.strip().lower() for c in row]
            if "label" not in header:
                raise ParseError(line, excerpt(",".join(row)),
                                 "CSV header has no 'label' column", source=name)
            continue
        if len(row) > len(header):
            raise ParseError(line, excerpt(",".join(row)),
                             f"{len(row)} cells but the header has {len(header)}", source=name)
        record = {h: c for h, c in zip(header, row, strict=False) if h in _FIELDS}
        yield parse_event(record, line, source_name=name)


def _words(text: str, alphabet: Alphabet | None, name: str | None) -> Iterator[Event]:
    if alphabet is not None:
        try:
            word = parse_word(text, alphabet)
        except ParseError as exc:
            raise ParseError(exc.index, exc.token, exc.problem, source=name) from None
        for i, o in enumerate(word):
            directed = alphabet.directed[o.label]
            yield Event(o.label, (-1 if o.negative else 1) if directed else None, index=i)
        return
    for i, token in enumerate(tokenize(text)):
        negative = token.endswith("'")
        label = token[:-1] if negative else token
        if not label or "'" in label:
            raise ParseError(i, token, "a token is a label, optionally followed by one '",
                             source=name)
        # a plain token is "crossed" (undirected) or a positive crossing (directed): dir 1
        # is accepted for both by event_observation
        yield Event(label, -1 if negative else 1, index=i)


def read_events(source: str | PathLike[str] | TextIO, format: str = "auto", *,
                alphabet: Alphabet | None = None) -> list[Event]:
    """Read every event of a log file (or open text stream).

    Parameters
    ----------
    source
        A path (``"-"`` means standard input) or an open text stream.
    format
        ``"jsonl"``, ``"csv"``, ``"word"`` (a sensor word as text, docs/filters.md) or ``"auto"``:
        by the suffix (``.jsonl``/``.json``/``.ndjson``, ``.csv``, ``.txt``/``.word``), else by the
        content (a first line starting with ``{`` is JSON Lines, a first line with a ``label``
        column is CSV, anything else a word).
    alphabet
        Only for words: with it the word is parsed exactly as :func:`~beamfilter.words.
        parse_word` does (compact form, direction marks checked; undirected labels get
        ``dir=None``). Without it tokens are split at whitespace and commas, and a token ``a``
        gets ``dir=1``, ``a'`` gets ``dir=-1``.

    Returns
    -------
    list of Event
        Sorted by ``seq`` when every event has one, else in file order.

    Raises
    ------
    ParseError
        Naming the line (or token) index and the text found there.

    Examples
    --------
    >>> import io
    >>> log = io.StringIO('{"label": "b", "seq": 2}\\n\\n{"label": "a", "dir": 1, "seq": 1}\\n')
    >>> [(e.label, e.seq, e.index) for e in read_events(log)]
    [('a', 1, 2), ('b', 2, 0)]
    >>> [(e.label, e.dir) for e in read_events(io.StringIO("label,dir\\na,-1\\nc,\\n"))]
    [('a', -1), ('c', None)]
    """
    if format not in FORMATS:
        raise UnknownFormatError(f"unknown log format {format!r} (known: {', '.join(FORMATS)})",
                                 where="format")
    name: str | None
    if isinstance(source, str | PathLike):
        if str(source) == "-":
            name, data = "<stdin>", sys.stdin.buffer.read()
        else:
            path = Path(source)
            name = str(path)
            data = path.read_bytes()
        text = _utf8(data, name)
    else:
        name = getattr(source, "name", None)
        name = name if isinstance(name, str) else None
        text = source.read()
    if text.startswith("\ufeff"):  # a BOM from spreadsheet exports
        text = text[1:]
    fmt = sniff_format(text, name) if format == "auto" else format
    if fmt == "jsonl":
        events = list(_jsonl(text, name))
    elif fmt == "csv":
        events = list(_csv(text, name))
    else:
        events = list(_words(text, alphabet, name))
    if events and all(e.seq is not None for e in events):
        events.sort(key=lambda e: e.seq if e.seq is not None else 0)
    return events


def _utf8(data: bytes, name: str) -> str:
    """Decode a log, or say on which line its first byte that is not UTF-8 stands."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n")
        bad = data[exc.start : exc.start + 1].hex()
        raise ParseError(line, f"0x{bad}", f"not UTF-8 text (byte offset {exc.start})",
                         source=name) from None


def events_to_word(events: Iterable[Event], alphabet: Alphabet) -> Word:
    """The sensor word of a list of events.

    Errors carry each event's own :attr:`Event.index` (its line in the log, or its position in a
    word file), which is where a reader finds it even after sorting by ``seq``.

    Examples
    --------
    >>> import io
    >>> abc = Alphabet({"a": True, "b": False})
    >>> log = io.StringIO('{"label":"a","dir":1}\\n{"label":"b"}\\n{"label":"a","dir":-1}\\n')
    >>> [str(o) for o in events_to_word(read_events(log), abc)]
    ['a', 'b', "a'"]
    """
    return tuple(event_observation(e, alphabet, e.index) for e in events)


def read_word_log(source: str | PathLike[str] | TextIO, alphabet: Alphabet,
                  format: str = "auto") -> Word:
    """Read a log of any format straight into a sensor word."""
    return events_to_word(read_events(source, format, alphabet=alphabet), alphabet)
