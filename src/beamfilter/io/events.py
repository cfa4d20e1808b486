"""One logged beam crossing: :class:`Event`, its fields checked, and its observation.

The fields (docs/filters.md, "Sensor words and event logs"):

- ``label`` (required): the beam label.
- ``dir``: ``1`` (positive crossing), ``-1`` (negative crossing) or ``null`` / absent (the beam
  does not report a direction). Also accepted: the strings ``"1"``, ``"+1"``, ``"-1"`` and ``""``
  (CSV cells are text).
- ``t``: seconds (any number), or an ISO-8601 date-time string, turned into seconds since the Unix
  epoch (a date-time without a UTC offset is taken as UTC).
- ``seq``: an integer sequence number (optional), ``0 <= seq < 2**63`` (the state file of a live
  run stores it as a signed 64-bit integer).
- ``source``: a free-form string naming the sensor or the feed (optional).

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

Whole files of events are read by :mod:`beamfilter.io.logs`.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from beamfilter.errors import ParseError
from beamfilter.observation import Observation
from beamfilter.words import Alphabet

__all__ = [
    "SEQ_LIMIT",
    "Event",
    "event_from_observation",
    "event_observation",
    "event_to_json",
    "format_event",
    "parse_event",
]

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


def excerpt(text: str) -> str:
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
        raise ParseError(index, excerpt(value) if isinstance(value, str) else _big(seq),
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
            raise ParseError(index, excerpt(obj), f"not valid JSON ({exc.msg})",
                             source=source_name) from None
        except RecursionError:  # e.g. a line of 200000 "["
            raise ParseError(index, excerpt(obj), "not valid JSON (nested too deeply)",
                             source=source_name) from None
        except ValueError as exc:  # e.g. an integer of more digits than Python converts
            raise ParseError(index, excerpt(obj), f"not valid JSON ({exc})",
                             source=source_name) from None
        if not isinstance(data, dict):
            raise ParseError(index, excerpt(obj), "an event must be a JSON object",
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
