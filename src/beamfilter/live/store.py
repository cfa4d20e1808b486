"""The state file of a live run: SQLite in WAL mode, a write-ahead log of events plus checkpoints.

Tables (schema version 1):

``meta``
    ``key → value`` text: the environment (GeoJSON text), its fingerprint, the settings the filter
    state depends on (initial regions, bounce, impossible-event policy) and the schema version.
``events``
    Every accepted event, in the order it was applied (``id``), with ``(source, seq)`` unique, the
    observation it reports (``"a"``, ``"a'"``), its fields, where it came from and when it was
    received; ``flag`` is set to ``"impossible"`` for an event that no possible region allowed.
``rejected``
    Every input that was not applied: garbage, malformed lines or messages, unknown labels,
    debounced repeats — with the source, position, raw text, reason and ``count`` (a run of
    garbage bytes is one row).
``checkpoint``
    One row: the id of the last event the saved filter state includes, and that state (JSON).
``counters``
    ``duplicates`` (events received again, ignored) and other running totals.

Crash safety. Events are committed *before* they are applied, and a source's acknowledgement
(MQTT) is sent only after that commit. The checkpoint is written every so often; on a restart the
watcher loads it and re-applies exactly the events logged after it. So after any crash — also
``kill -9`` between two statements — nothing is lost (it is in the log, or the source sends it
again) and nothing is applied twice (the checkpoint says which events it covers, and ``(source,
seq)`` turns a second copy of an event into a no-op).

Durability. ``synchronous=FULL`` (the default) makes each commit survive a power loss too;
``synchronous="NORMAL"`` is faster and still survives any crash of the process.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import sqlite3
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from beamfilter.errors import BeamfilterError
from beamfilter.io.logs import SEQ_LIMIT, Event
from beamfilter.io.sources.base import Received, Rejected

__all__ = ["SCHEMA_VERSION", "LoggedEvent", "StateFileError", "Store", "fingerprint"]

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    source TEXT NOT NULL,
    seq INTEGER NOT NULL,
    observation TEXT NOT NULL,
    label TEXT NOT NULL,
    dir INTEGER,
    t REAL,
    received REAL NOT NULL,
    position TEXT NOT NULL,
    flag TEXT,
    UNIQUE (source, seq)
);
CREATE TABLE IF NOT EXISTS rejected (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    source TEXT NOT NULL,
    position TEXT NOT NULL,
    raw TEXT NOT NULL,
    reason TEXT NOT NULL,
    received REAL NOT NULL,
    count INTEGER NOT NULL DEFAULT 1,
    replay_key TEXT,
    UNIQUE (source, replay_key)
);
CREATE TABLE IF NOT EXISTS checkpoint (
    one INTEGER PRIMARY KEY CHECK (one = 1),
    applied INTEGER NOT NULL,
    state TEXT NOT NULL,
    written REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS counters (name TEXT PRIMARY KEY, value INTEGER NOT NULL);
"""


class StateFileError(BeamfilterError, ValueError):
    """A state file that cannot be used: not a beamfilter state file, or made for another setup."""


def _lock(path: Path) -> int:
    """Hold an exclusive lock on ``PATH.lock`` while the file is open for writing: two watchers
    on one state file would interleave two filters' events. The kernel drops the lock when the
    process dies, also by ``kill -9``."""
    lock_path = Path(str(path) + ".lock")
    fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 64).decode(errors="replace").strip() or "another process"
        os.close(fd)
        raise StateFileError(f"{path}: the state file is in use by {holder}; stop that watcher "
                             "or use another --state file") from None
    os.ftruncate(fd, 0)
    os.write(fd, f"pid {os.getpid()}".encode())
    return fd


def fingerprint(text: str) -> str:
    """A short stable digest of a text (the environment's GeoJSON, settings).

    Examples
    --------
    >>> fingerprint("abc")
    'ba7816bf8f01cfea'
    """
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True, slots=True)
class LoggedEvent:
    """One row of ``events``."""

    id: int
    source: str
    seq: int
    observation: str
    label: str
    dir: int | None
    t: float | None
    received: float
    position: str
    flag: str | None

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "source": self.source, "seq": self.seq,
                "observation": self.observation, "label": self.label, "dir": self.dir,
                "t": self.t, "received": self.received, "position": self.position,
                "flag": self.flag}


_EVENT_COLUMNS = "id, source, seq, observation, label, dir, t, received, position, flag"


class Store:
    """A state file (or an in-memory one when ``path`` is ``None``).

    Parameters
    ----------
    path
        The SQLite file; created when missing.
    readonly
        Open an existing file without writing anything (for ``beamfilter state``). A writable
        store holds an exclusive lock (``PATH.lock``): one watcher per state file.
    synchronous
        ``"FULL"`` (survives power loss) or ``"NORMAL"`` (survives process crashes).

    Examples
    --------
    >>> from beamfilter.io.logs import Event
    >>> s = Store(None)
    >>> s.bind("{}", {"policy": "reset"})
    >>> got = s.write([(Received(Event("a", source="x"), 0.0, "line 0"), "a")], [])
    >>> got, s.write([(Received(Event("a", seq=0, source="x"), 0.0, "line 0"), "a")], [])
    ([1], [None])
    >>> s.counts()
    {'events': 1, 'rejected': 0, 'duplicates': 1}
    """

    def __init__(self, path: str | Path | None, *, readonly: bool = False,
                 synchronous: str = "FULL") -> None:
        self.path = None if path is None else Path(path)
        if synchronous.upper() not in ("FULL", "NORMAL"):
            raise StateFileError(f"synchronous must be FULL or NORMAL, got {synchronous!r}")
        if self.path is None:
            self.db = sqlite3.connect(":memory:", check_same_thread=False)
        elif readonly:
            if not self.path.exists():
                raise StateFileError(f"state file {str(self.path)!r} does not exist")
            self.db = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True,
                                      check_same_thread=False)
        else:
            self.db = sqlite3.connect(str(self.path), check_same_thread=False)
        self.readonly = readonly
        self._lock_fd: int | None = None
        if self.path is not None and not readonly:
            self._lock_fd = _lock(self.path)
        self.db.isolation_level = None  # explicit BEGIN/COMMIT: one transaction per batch
        try:
            if not readonly:
                self._check_ours()  # before the first write: WAL mode already changes the file
                self.db.execute("PRAGMA journal_mode=WAL")
                self.db.execute(f"PRAGMA synchronous={synchronous.upper()}")
                # tables and marker in one transaction: a crash cannot leave tables unmarked
                self.db.executescript(f"BEGIN; {_SCHEMA} INSERT OR IGNORE INTO meta (key, value) "
                                      f"VALUES ('schema', '{SCHEMA_VERSION}'); COMMIT;")
            self._check_schema()
        except sqlite3.DatabaseError as exc:
            self.close()
            raise StateFileError(f"{self.path}: not a beamfilter state file ({exc})") from exc
        self._next_seq: dict[str, int] = {}
        self.last_rejected: list[Rejected] = []
        #: How many events of the last :meth:`write` were copies of logged ones.
        self.last_duplicates = 0

    def _check_ours(self) -> None:
        """Refuse a database that is not empty and not a beamfilter state file (its ``meta``
        table holds the ``schema`` marker): ``--state`` pointed at another program's database
        must not get our tables added to it."""
        names = {r[0] for r in self.db.execute("SELECT name FROM sqlite_master")}
        if not names:
            return
        marked = "meta" in names and self.db.execute(
            "SELECT 1 FROM meta WHERE key = 'schema'").fetchone() is not None
        if not marked:
            shown = ", ".join(sorted(names)[:5]) + (", ..." if len(names) > 5 else "")
            raise StateFileError(f"{self.path}: an SQLite database that is not a beamfilter "
                                 f"state file (it holds {shown}); nothing was changed — use "
                                 "a new --state file")

    def _check_schema(self) -> None:
        tables = {r[0] for r in self.db.execute("SELECT name FROM sqlite_master "
                                                "WHERE type = 'table'")}
        if not {"meta", "events", "rejected", "checkpoint", "counters"} <= tables:
            raise StateFileError(f"{self.path}: not a beamfilter state file (tables missing)")
        version = self.meta("schema")
        if version is None and not self.readonly:
            self.set_meta("schema", str(SCHEMA_VERSION))
        elif version is not None and version != str(SCHEMA_VERSION):
            raise StateFileError(f"{self.path}: schema version {version}, this beamfilter "
                                 f"reads version {SCHEMA_VERSION}")

    # metadata ---------------------------------------------------------------------------------

    def meta(self, key: str) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else str(row[0])

    def set_meta(self, key: str, value: str) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))

    def bind(self, environment_text: str, settings: dict[str, Any]) -> None:
        """Tie the file to an environment and filter settings; a later run must use the same.

        Raises
        ------
        StateFileError
            When the file already belongs to another environment or other settings.
        """
        env_print = fingerprint(environment_text)
        settings_text = json.dumps(settings, sort_keys=True)
        old_env = self.meta("environment_fingerprint")
        if old_env is None:
            self.db.execute("BEGIN")
            self.set_meta("environment", environment_text)
            self.set_meta("environment_fingerprint", env_print)
            self.set_meta("settings", settings_text)
            self.set_meta("created", str(time.time()))
            self.db.execute("COMMIT")
            return
        if old_env != env_print:
            raise StateFileError(
                f"{self.path}: this state file belongs to another environment (fingerprint "
                f"{old_env}, this one is {env_print}); use a new --state file")
        old = self.settings()
        if old != settings:
            diff = ", ".join(f"{k}: {old.get(k)!r} there, {settings.get(k)!r} here"
                             for k in sorted(set(old) | set(settings))
                             if old.get(k) != settings.get(k))
            raise StateFileError(f"{self.path}: this state file was made with other filter "
                                 f"settings ({diff}); use a new --state file")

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

    # the log ----------------------------------------------------------------------------------

    def _next_free(self, source: str) -> int:
        """The next implicit seq of ``source``: above every stored one (the cache is filled from
        the file first, so a restart cannot move it below what is stored)."""
        nxt = self._next_seq.get(source)
        if nxt is None:
            row = self.db.execute("SELECT MAX(seq) FROM events WHERE source = ?",
                                  (source,)).fetchone()
            nxt = 0 if row[0] is None else int(row[0]) + 1
            self._next_seq[source] = nxt
        return nxt

    def _seq_for(self, source: str) -> int:
        nxt = self._next_free(source)
        self._next_seq[source] = nxt + 1
        return nxt

    def write(self, accepted: Sequence[tuple[Received, str]],
              rejected: Sequence[Rejected]) -> list[int | None]:
        """Log a batch in one transaction; return each accepted event's id (``None``: duplicate).

        ``accepted`` pairs each event with the text of its observation. An event without ``seq``
        gets the next free one of its source. Afterwards :attr:`last_rejected` holds the rejected
        inputs that were new (not already logged under the same ``replay_key``) and
        :attr:`last_duplicates` the number of copies; an event whose ``seq`` cannot be stored
        (outside ``0 .. 2**63 - 1``) gets ``None`` too, but is a rejected input, not a copy.
        """
        ids: list[int | None] = []
        fresh: list[Rejected] = []
        cur = self.db.cursor()
        cur.execute("BEGIN IMMEDIATE")
        try:
            duplicates = 0
            for item, observation in accepted:
                e = item.event
                # a file's line numbers are not its explicit seqs: separate key spaces
                source = item.store_source
                seq = e.seq if e.seq is not None else self._seq_for(source)
                if not 0 <= seq < SEQ_LIMIT:
                    # SQLite integers are signed 64-bit: such an event cannot be logged (nor
                    # applied), but it must not stop the batch either
                    why = (f"'seq' {seq} is outside 0 .. 2**63 - 1" if e.seq is not None
                           else f"no sequence number left for source {source!r}")
                    rejected = [*rejected, Rejected(source, item.position, e.label, why,
                                                    item.received, token=item.token)]
                    ids.append(None)
                    continue
                cur.execute(
                    "INSERT OR IGNORE INTO events (source, seq, observation, label, dir, t, "
                    "received, position) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (source, seq, observation, e.label, e.dir, e.t, item.received,
                     item.position))
                if cur.rowcount == 1:
                    ids.append(cur.lastrowid)
                    if e.seq is not None and self._next_free(source) <= seq:
                        self._next_seq[source] = seq + 1
                    continue
                ids.append(None)
                clash = self._clash(cur, source, seq, e, numbered=item.numbered)
                if clash is None:
                    duplicates += 1
                else:
                    rejected = [*rejected, Rejected(source, item.position, _described(e), clash,
                                                    item.received, token=item.token,
                                                    replay_key=f"seq {seq} reused")]
            for r in rejected:
                # a file read again after a restart brings its bad lines again: log them once
                cur.execute(
                    "INSERT OR IGNORE INTO rejected (source, position, raw, reason, received, "
                    "count, replay_key) VALUES (?, ?, ?, ?, ?, ?, ?)",
                    (r.source, r.position, r.raw, r.reason, r.received, r.count, r.replay_key))
                if cur.rowcount == 1:
                    fresh.append(r)
            if duplicates:
                cur.execute("INSERT INTO counters (name, value) VALUES ('duplicates', ?) "
                            "ON CONFLICT (name) DO UPDATE SET value = value + excluded.value",
                            (duplicates,))
            cur.execute("COMMIT")
        except BaseException as exc:
            if self.db.in_transaction:
                cur.execute("ROLLBACK")
            self._next_seq.clear()  # the cache may hold seqs of rolled-back rows
            if isinstance(exc, sqlite3.Error):
                # nothing of the batch is stored (and so nothing is acknowledged): stop clearly
                raise StateFileError(f"{self.path or 'in-memory store'}: cannot log the batch "
                                     f"({exc})") from exc
            raise
        self.last_rejected = fresh
        self.last_duplicates = duplicates
        return ids

    def _clash(self, cur: sqlite3.Cursor, source: str, seq: int, event: Event, *,
               numbered: bool) -> str | None:
        """``None`` when the event logged under ``(source, seq)`` is ``event`` again (a replay);
        else why ``event`` is not: the source used the seq for another event, as a device does
        that restarts its numbering after a reboot (or a file rewritten in place, for line
        numbers). Such an event is a rejected input, not a silent duplicate, so that a user
        sees it."""
        row = cur.execute("SELECT label, dir, t FROM events WHERE source = ? AND seq = ?",
                          (source, seq)).fetchone()
        if row is None or (row[0], row[1], row[2]) == (event.label, event.dir, event.t):
            return None
        stored = _described(Event(row[0], row[1], row[2]))
        if numbered:
            return (f"line reused: line (or token) {seq} of {source!r} is logged for another event "
                    f"({stored}); was the file rewritten in place? Give its events a seq")
        return (f"seq reused: seq {seq} of {source!r} is logged for another event ({stored}); "
                "a device that restarts its numbering needs a new source name")

    def flag(self, flags: Sequence[tuple[int, str]]) -> None:
        """Set ``events.flag`` for ``(id, flag)`` pairs (flags are recomputed on replay)."""
        if flags:
            self.db.executemany("UPDATE events SET flag = ? WHERE id = ?",
                                [(f, i) for i, f in flags])

    def save_checkpoint(self, applied: int, state: dict[str, Any],
                        flags: Sequence[tuple[int, str]] = ()) -> None:
        """Record that ``state`` includes every event with ``id <= applied`` (one transaction,
        with the flags of the events applied since the last checkpoint)."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.flag(flags)
            self.db.execute(
                "INSERT OR REPLACE INTO checkpoint (one, applied, state, written) "
                "VALUES (1, ?, ?, ?)", (applied, json.dumps(state), time.time()))
            self.db.execute("COMMIT")
        except BaseException:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise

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
            rows = self.db.execute(f"SELECT {_EVENT_COLUMNS} FROM events WHERE id > ? "
                                   "ORDER BY id LIMIT ?", (last, batch)).fetchall()
            if not rows:
                return
            for row in rows:
                yield LoggedEvent(*row)
            last = rows[-1][0]

    def latest_events(self, limit: int = 20) -> list[LoggedEvent]:
        rows = self.db.execute(f"SELECT {_EVENT_COLUMNS} FROM events ORDER BY id DESC LIMIT ?",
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

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def close(self) -> None:
        self.db.close()
        if getattr(self, "_lock_fd", None) is not None:
            assert self._lock_fd is not None
            os.close(self._lock_fd)  # closing the descriptor drops the lock
            self._lock_fd = None


def _described(event: Event) -> str:
    """``a +1 at t=3.5``: an event in a few characters, for reasons and raw columns."""
    sign = "" if event.dir is None else (" +1" if event.dir == 1 else " -1")
    return f"{event.label}{sign}" + ("" if event.t is None else f" at t={event.t}")
