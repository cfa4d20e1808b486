"""What a state file says: the reading half of :class:`~beamfilter.live.store.Store`.

:class:`StoreQueries` holds every query a watcher, ``beamfilter state``, the report and the
checks ask of a state file — its metadata, the log of events, rejected inputs, gaps, quarantine,
the checkpoint, resume positions and counts. :class:`~beamfilter.live.store.Store` adds opening
the file and writing to it (one transaction per batch); tables are in
:mod:`beamfilter.live.schema`.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from beamfilter.errors import StateFileError
from beamfilter.live.schema import EVENT_COLUMNS, LoggedEvent
from beamfilter.live.snapshot import Gap

__all__ = ["StoreQueries"]


class StoreQueries:
    """The queries of a state file (see the module docstring); a :class:`Store
    <beamfilter.live.store.Store>` is one.

    Examples
    --------
    >>> from beamfilter.io.logs import Event
    >>> from beamfilter.io.sources import Received
    >>> from beamfilter.live.store import Store
    >>> s = Store(None)
    >>> _ = s.write([(Received(Event("a", seq=n, source="x"), 0.0, "m"), "a") for n in (7, 3)],
    ...             [])
    >>> s.last_seq("x"), s.last_seq("y"), s.has_event("x", 7), s.has_event("x", 5)
    (3, None, True, False)
    >>> [e.seq for e in s.events_after(0)], s.counts()["events"]
    ([7, 3], 2)
    """

    db: sqlite3.Connection
    path: Path | None
    #: The tables the file has (an older file lacks the later ones: read as empty).
    _tables: set[str]

    def meta(self, key: str) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else str(row[0])

    def sources(self) -> list[str]:
        """The sources the file has watched, in the order they were first watched."""
        text = self.meta("sources")
        if text is None:
            return []
        try:
            data = json.loads(text)
        except ValueError:
            data = None
        if not isinstance(data, list) or not all(isinstance(x, str) for x in data):
            raise StateFileError(f"{self.path}: the stored sources cannot be read; the state "
                                 "file is damaged")
        return data

    def environment_text(self) -> str:
        text = self.meta("environment")
        if text is None:
            raise StateFileError(f"{self.path}: the state file holds no environment yet")
        return text

    def environment_data(self) -> dict[str, Any]:
        """The stored environment, parsed (never taken for a path, whatever the text is).

        Raises
        ------
        StateFileError
            When there is none, or it is not a JSON object.
        """
        return self._json_object(self.environment_text(), "the stored environment")

    def settings(self) -> dict[str, Any]:
        """The filter settings the file is bound to (``{}`` before :meth:`bind`).

        Raises
        ------
        StateFileError
            When the stored settings are not a JSON object.
        """
        text = self.meta("settings")
        return {} if text is None else self._json_object(text, "the stored settings")

    def _json_object(self, text: str, what: str) -> dict[str, Any]:
        try:
            data = json.loads(text)
        except (ValueError, RecursionError) as exc:
            raise StateFileError(f"{self.path}: {what} cannot be read ({exc}); the state "
                                 "file is damaged") from None
        if not isinstance(data, dict):
            raise StateFileError(f"{self.path}: {what} is not a JSON object; the state file "
                                 "is damaged")
        return data

    def positions(self, source: str) -> dict[str, dict[str, Any]]:
        """Where ``source`` may resume: ``key → value`` as the source saved them (a followed
        file: one entry per incarnation, see :class:`~beamfilter.io.sources.files.FileSource`).
        """
        if "positions" not in self._tables:
            return {}
        out: dict[str, dict[str, Any]] = {}
        for key, value in self.db.execute("SELECT key, value FROM positions WHERE source = ?",
                                          (source,)):
            with contextlib.suppress(ValueError):
                data = json.loads(value)
                if isinstance(data, dict):
                    out[str(key)] = data
        return out

    def gaps(self, limit: int | None = None) -> list[Gap]:
        """The recorded gaps, oldest first (the last ``limit`` of them when given)."""
        if "gaps" not in self._tables:
            return []
        rows = self.db.execute("SELECT source, first, last, detected FROM gaps ORDER BY id DESC "
                               "LIMIT ?", (-1 if limit is None else limit,)).fetchall()
        return [Gap(source=str(r[0]), first=int(r[1]), last=int(r[2]), detected=float(r[3]))
                for r in reversed(rows)]

    def gap_count(self) -> int:
        if "gaps" not in self._tables:
            return 0
        return int(self.db.execute("SELECT COUNT(*) FROM gaps").fetchone()[0])

    def quarantine(self, limit: int | None = None) -> list[dict[str, Any]]:
        """The events in quarantine, oldest first (the last ``limit`` when given)."""
        if "quarantine" not in self._tables:
            return []
        rows = self.db.execute("SELECT id, source, seq, observation, label, dir, t, received, "
                               "position, reason FROM quarantine ORDER BY id DESC LIMIT ?",
                               (-1 if limit is None else limit,)).fetchall()
        keys = ("id", "source", "seq", "observation", "label", "dir", "t", "received",
                "position", "reason")
        return [dict(zip(keys, r, strict=True)) for r in reversed(rows)]

    def quarantined_count(self) -> int:
        if "quarantine" not in self._tables:
            return 0
        return int(self.db.execute("SELECT COUNT(*) FROM quarantine").fetchone()[0])

    def load_checkpoint(self) -> tuple[int, dict[str, Any]] | None:
        """``(applied, state)`` of the saved checkpoint, ``None`` when there is none yet.

        Raises
        ------
        StateFileError
            When the checkpoint row cannot be read.
        """
        row = self.db.execute("SELECT applied, state FROM checkpoint WHERE one = 1").fetchone()
        if row is None:
            return None
        if type(row[0]) is not int or not isinstance(row[1], str):
            raise StateFileError(f"{self.path}: the checkpoint cannot be read (applied "
                                 f"{row[0]!r:.40}); the state file is damaged")
        return row[0], self._json_object(row[1], "the checkpoint")

    def events_after(self, applied: int, *, batch: int = 10_000) -> Iterator[LoggedEvent]:
        """Logged events with ``id > applied``, in order (what a restart re-applies)."""
        last = applied
        while True:
            rows = self.db.execute(f"SELECT {EVENT_COLUMNS} FROM events WHERE id > ? "
                                   "ORDER BY id LIMIT ?", (last, batch)).fetchall()
            if not rows:
                return
            for row in rows:
                yield LoggedEvent(*row)
            last = rows[-1][0]

    def last_seq(self, source: str) -> int | None:
        """The ``seq`` of the event of ``source`` logged last (``None``: none logged yet); the
        reorderer continues each source's numbering from it after a restart (class example)."""
        row = self.db.execute("SELECT seq FROM events WHERE source = ? ORDER BY id DESC LIMIT 1",
                              (source,)).fetchone()
        return None if row is None else int(row[0])

    def has_event(self, source: str, seq: int) -> bool:
        """Whether an event of ``source`` with this ``seq`` is logged (a late copy of it is then
        a duplicate, not a late event; class example)."""
        return self.db.execute("SELECT 1 FROM events WHERE source = ? AND seq = ?",
                               (source, seq)).fetchone() is not None

    def latest_events(self, limit: int = 20) -> list[LoggedEvent]:
        rows = self.db.execute(f"SELECT {EVENT_COLUMNS} FROM events ORDER BY id DESC LIMIT ?",
                               (limit,)).fetchall()
        return [LoggedEvent(*r) for r in reversed(rows)]

    def latest_rejected(self, limit: int = 20) -> list[dict[str, Any]]:
        rows = self.db.execute("SELECT id, source, position, raw, reason, received, count "
                               "FROM rejected ORDER BY id DESC LIMIT ?", (limit,)).fetchall()
        keys = ("id", "source", "position", "raw", "reason", "received", "count")
        return [dict(zip(keys, r, strict=True)) for r in reversed(rows)]

    def counts(self) -> dict[str, int]:
        """``events`` (accepted, in the log), ``rejected`` (inputs), ``duplicates`` (ignored)."""
        events = self.db.execute("SELECT COUNT(*) FROM events").fetchone()[0]
        rejected = self.db.execute("SELECT COALESCE(SUM(count), 0) FROM rejected").fetchone()[0]
        dup = self.db.execute("SELECT value FROM counters WHERE name = 'duplicates'").fetchone()
        return {"events": int(events), "rejected": int(rejected),
                "duplicates": 0 if dup is None else int(dup[0])}

    def rejected_by_reason(self) -> dict[str, int]:
        """Rejected inputs per kind of reason (the text before the first colon)."""
        out: dict[str, int] = {}
        for reason, count in self.db.execute("SELECT reason, count FROM rejected"):
            key = str(reason).split(":")[0].split(" (")[0]
            out[key] = out.get(key, 0) + int(count)
        return out

    def last_event_id(self) -> int:
        row = self.db.execute("SELECT MAX(id) FROM events").fetchone()
        return 0 if row[0] is None else int(row[0])
