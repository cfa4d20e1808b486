"""Event logs of real deployments (docs/filters.md): JSON Lines, CSV and plain word text.

One event is one beam crossing::

    {"t": 12.5, "label": "a", "dir": 1, "seq": 7, "source": "door"}

- ``label`` (required): the beam label.
- ``dir``: ``1`` (positive crossing), ``-1`` (negative crossing) or ``null`` / absent (the beam
  does not report a direction). Also accepted: the strings ``"1"``, ``"+1"``, ``"-1"`` and ``""``
  (CSV cells are text).
- ``t``: seconds (any number), or an ISO-8601 date-time string, turned into seconds since the Unix
  epoch (a date-time without a UTC offset is taken as UTC).
- ``seq``: an integer sequence number (optional), ``0 <= seq < 2**63`` (the state file of a live
  run stores it as a signed 64-bit integer).
- ``source``: a free-form string naming the sensor or the feed (optional).

Other keys are ignored, so logs may carry extra fields. CSV files use the same names as columns,
in any order; empty cells mean "absent". In a JSON Lines file blank lines and lines starting with
``#`` are skipped.

Events are returned sorted by ``seq`` when *every* event has one (a stable sort: events with the
same ``seq`` keep their file order), else in file order.

``Event.index`` is where the event came from: the 0-based **line number** in a JSON Lines or CSV
file (the CSV header is line 0, so the first CSV record has index 1), and the 0-based token
position in a word file. Errors (:class:`~beamfilter.errors.ParseError`) carry the same index.

Turning an event into an :class:`~beamfilter.observation.Observation` needs the environment's
:class:`~beamfilter.words.Alphabet` (:func:`event_observation`):

========================  ===============  ================================================
label                     ``dir``          observation
========================  ===============  ================================================
directed                  ``1`` / ``-1``   positive ``a`` / negative ``a'``
directed                  ``null``         error: a directed beam always reports a direction
undirected                ``null`` / ``1`` ``a`` (``1`` reads as "crossed", like the text ``a``)
undirected                ``-1``           error, like the text ``a'`` on an undirected label
unknown                   any              error naming the label
========================  ===============  ================================================
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from os import PathLike
from pathlib import Path
from typing import Any, TextIO

from beamfilter.errors import ParseError
from beamfilter.observation import Observation, Word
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
_INT = re.compile(r"[+-]?\d+")
_SHOWN = 60  # characters of a bad line quoted in an error
#: ``seq`` must be below this (and at least 0): it is stored as a signed 64-bit integer.
SEQ_LIMIT = 2**63


@dataclass(frozen=True, slots=True)
class Event:
    """One beam crossing as logged.

    Examples
    --------
    >>> e = parse_event('{"label": "a", "dir": -1, "t": 1.5}', 0)
    >>> e.label, e.dir, e.t, e.seq, e.index
    ('a', -1, 1.5, None, 0)
    """

    label: str
    dir: int | None = None
    t: float | None = None
    seq: int | None = None
    source: str | None = None
    index: int = 0


def _shown(text: str) -> str:
    text = text.strip()
    return text if len(text) <= _SHOWN else text[: _SHOWN - 1] + "…"


def _big(value: int | float) -> str:
    """A number as shown in an error; an integer of thousands of digits is not spelled out
    (``str`` refuses beyond 4300 digits)."""
    if isinstance(value, int) and value.bit_length() > 200:
        return f"{'-' if value < 0 else ''}an integer of {value.bit_length()} bits"
    return str(value)


def _unicode(value: str, field: str, index: int, src: str | None) -> str:
    """``value``, if it is text that can be stored and printed: a JSON ``"\\ud800"`` escape
    gives a lone surrogate, which no UTF-8 file, database or terminal takes."""
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ParseError(index, json.dumps(value),
                         f"'{field}' is not valid Unicode (a lone surrogate at character "
                         f"{exc.start})", source=src) from None
    return value


def _label(value: Any, index: int, src: str | None) -> str:
    if value is None or value == "":
        raise ParseError(index, "" if value is None else str(value),
                         "event has no 'label'", source=src)
    if not isinstance(value, str):
        raise ParseError(index, json.dumps(value), "'label' must be a string", source=src)
    _unicode(value, "label", index, src)
    label = value.strip()
    if not label or any(c.isspace() for c in label) or "'" in label or "," in label:
        raise ParseError(index, value,
                         "'label' must be non-empty without spaces, commas or quotes", source=src)
    return label


def _dir(value: Any, index: int, src: str | None) -> int | None:
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip()
        if text == "":
            return None
        if text in ("1", "+1"):
            return 1
        if text == "-1":
            return -1
    elif isinstance(value, int | float) and not isinstance(value, bool) and value in (1, -1):
        return int(value)
    raise ParseError(index, json.dumps(value) if not isinstance(value, str) else value,
                     "'dir' must be 1, -1 or null", source=src)


def _time(value: Any, index: int, src: str | None) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool):
        raise ParseError(index, json.dumps(value), "'t' must be seconds or ISO-8601", source=src)
    if isinstance(value, int | float):
        try:
            t = float(value)
        except OverflowError:  # an integer beyond any float, e.g. 10**400
            raise ParseError(index, _big(value), "'t' must be finite", source=src) from None
    elif isinstance(value, str):
        text = value.strip()
        if text == "":
            return None
        try:
            t = float(text)
        except ValueError:
            try:
                moment = datetime.fromisoformat(text)
            except ValueError:
                raise ParseError(index, value, "'t' is neither seconds nor an ISO-8601 date-time",
                                 source=src) from None
            if moment.tzinfo is None:
                moment = moment.replace(tzinfo=UTC)
            t = moment.timestamp()
    else:
        raise ParseError(index, json.dumps(value), "'t' must be seconds or ISO-8601", source=src)
    if not math.isfinite(t):
        raise ParseError(index, str(value), "'t' must be finite", source=src)
    return t


def _seq(value: Any, index: int, src: str | None) -> int | None:
    if value is None:
        return None
    seq: int | None = None
    if (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, float) and value.is_integer()):
        seq = int(value)
    elif isinstance(value, str):
        text = value.strip()
        if text == "":
            return None
        if _INT.fullmatch(text):
            seq = int(text)
    if seq is not None:
        # the state file keeps seq in a signed 64-bit SQLite integer
        if 0 <= seq < SEQ_LIMIT:
            return seq
        raise ParseError(index, _shown(value) if isinstance(value, str) else _big(seq),
                         "'seq' must be between 0 and 2**63 - 1", source=src)
    raise ParseError(index, value if isinstance(value, str) else json.dumps(value),
                     "'seq' must be an integer", source=src)


def _source(value: Any, index: int, src: str | None) -> str | None:
    if value is None:
        return None
    if isinstance(value, str):
        return _unicode(value, "source", index, src) if value != "" else None
    if isinstance(value, int | float) and not isinstance(value, bool):
        return str(value)
    raise ParseError(index, json.dumps(value), "'source' must be a string", source=src)


def parse_event(obj: Mapping[str, Any] | str, index: int, *,
                source_name: str | None = None) -> Event:
    """Read one event from a mapping or from one line of JSON text.

    Parameters
    ----------
    obj
        A mapping with the keys of the module docstring, or a JSON object as text.
    index
        Where the event came from (line or record number); stored in the event and in errors.
    source_name
        A name for the input (a file name), used in error messages.

    Returns
    -------
    Event

    Raises
    ------
    ParseError
        For text that is not a JSON object, a missing or bad ``label``, or a bad ``dir``, ``t``,
        ``seq`` or ``source``; ``index`` is the given one and ``token`` the offending text.

    Examples
    --------
    >>> parse_event({"label": "b", "t": "1970-01-01T00:01:00Z", "seq": "3"}, 4)
    Event(label='b', dir=None, t=60.0, seq=3, source=None, index=4)
    >>> parse_event('{"label": "a", "dir": 2}', 7)
    Traceback (most recent call last):
    ...
    beamfilter.errors.ParseError: position 8: '2': 'dir' must be 1, -1 or null
    """
    if isinstance(obj, str):
        try:
            data = json.loads(obj)
        except json.JSONDecodeError as exc:
            raise ParseError(index, _shown(obj), f"not valid JSON ({exc.msg})",
                             source=source_name) from None
        except RecursionError:  # e.g. a line of 200000 "["
            raise ParseError(index, _shown(obj), "not valid JSON (nested too deeply)",
                             source=source_name) from None
        except ValueError as exc:  # e.g. an integer of more digits than Python converts
            raise ParseError(index, _shown(obj), f"not valid JSON ({exc})",
                             source=source_name) from None
        if not isinstance(data, dict):
            raise ParseError(index, _shown(obj), "an event must be a JSON object",
                             source=source_name)
    elif isinstance(obj, Mapping):
        data = obj
    else:
        raise ParseError(index, repr(obj)[:_SHOWN], "an event must be a JSON object",
                         source=source_name)
    return Event(
        label=_label(data.get("label"), index, source_name),
        dir=_dir(data.get("dir"), index, source_name),
        t=_time(data.get("t"), index, source_name),
        seq=_seq(data.get("seq"), index, source_name),
        source=_source(data.get("source"), index, source_name),
        index=index,
    )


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
                raise ParseError(line, _shown(",".join(row)),
                                 "CSV header has no 'label' column", source=name)
            continue
        if len(row) > len(header):
            raise ParseError(line, _shown(",".join(row)),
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
        raise ValueError(f"unknown log format {format!r} (known: {', '.join(FORMATS)})")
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


def event_observation(event: Event, alphabet: Alphabet, index: int) -> Observation:
    """The observation an event reports, checked against the environment's labels.

    Parameters
    ----------
    event
        The event.
    alphabet
        The environment's labels and their directedness.
    index
        The position reported in errors (usually the observation's index in the word; the
        event's own line is in ``event.index``).

    Raises
    ------
    ParseError
        For an unknown label, ``dir`` missing on a directed label, or ``dir == -1`` on an
        undirected one (see the table in the module docstring).

    Examples
    --------
    >>> abc = Alphabet({"a": True, "b": False})
    >>> event_observation(Event("a", -1), abc, 0), event_observation(Event("b", 1), abc, 1)
    (Observation("a'"), Observation('b'))
    >>> event_observation(Event("a"), abc, 2)
    Traceback (most recent call last):
    ...
    beamfilter.errors.ParseError: position 3: 'a': beam 'a' is directed: the event needs dir 1 or -1
    """
    directed = alphabet.directed.get(event.label)
    token = event.label if event.dir != -1 else f"{event.label}'"
    if directed is None:
        known = ", ".join(sorted(alphabet.directed)) or "none"
        raise ParseError(index, token, f"unknown beam label (known labels: {known})")
    if directed:
        if event.dir is None:
            raise ParseError(index, token,
                             f"beam {event.label!r} is directed: the event needs dir 1 or -1")
        return Observation(event.label, event.dir == -1)
    if event.dir == -1:
        raise ParseError(index, token,
                         f"beam {event.label!r} is undirected; dir -1 makes no sense for it")
    return Observation(event.label)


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


def event_from_observation(observation: Observation, alphabet: Alphabet, *, t: float | None = None,
                           seq: int | None = None, source: str | None = None,
                           index: int = 0) -> Event:
    """The event that reports ``observation`` (``dir`` is ``None`` for undirected labels).

    Examples
    --------
    >>> event_from_observation(Observation("a", True), Alphabet({"a": True}), seq=3)
    Event(label='a', dir=-1, t=None, seq=3, source=None, index=0)
    """
    directed = alphabet.directed.get(observation.label, True)
    d = (-1 if observation.negative else 1) if directed else None
    return Event(observation.label, d, t, seq, source, index)


def event_to_json(event: Event) -> dict[str, Any]:
    """The JSON object of an event (absent fields left out; ``index`` is not part of it).

    Examples
    --------
    >>> event_to_json(Event("a", 1, t=2.0, seq=5))
    {'t': 2.0, 'label': 'a', 'dir': 1, 'seq': 5}
    """
    out: dict[str, Any] = {}
    if event.t is not None:
        out["t"] = event.t
    out["label"] = event.label
    out["dir"] = event.dir
    if event.seq is not None:
        out["seq"] = event.seq
    if event.source is not None:
        out["source"] = event.source
    return out


def format_event(event: Event) -> str:
    """One JSON Lines line (without the newline) for an event; :func:`parse_event` reads it back.

    Examples
    --------
    >>> format_event(Event("b"))
    '{"label": "b", "dir": null}'
    """
    return json.dumps(event_to_json(event))
