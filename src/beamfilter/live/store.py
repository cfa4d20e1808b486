"""The state file of a live run: SQLite in WAL mode, a write-ahead log of events plus checkpoints.

The tables are described in :mod:`beamfilter.live.schema`; the queries (what a state file says)
are in :mod:`beamfilter.live.queries`, which :class:`Store` extends with opening, binding and
writing.

Crash safety. Events are committed *before* they are applied, and a source's acknowledgement
(MQTT) is sent only after that commit. The checkpoint is written every so often; on a restart the
watcher loads it and re-applies exactly the events logged after it. So after any crash — also
``kill -9`` between two statements — nothing is lost (it is in the log, or the source sends it
again) and nothing is applied twice (the checkpoint says which events it covers, and ``(source,
seq)`` turns a second copy of an event into a no-op).

Durability. ``synchronous=FULL`` (the default) makes each commit survive a power loss too;
``synchronous="NORMAL"`` is faster and still survives any crash of the process.

Every write of one batch is in :meth:`Store.write`, in one transaction; the lock, the bounds and
the error wording are in :mod:`beamfilter.live.safety`, checks and salvage in
:mod:`beamfilter.live.repair`.
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from beamfilter.errors import StateFileError
from beamfilter.io.logs import SEQ_LIMIT, Event
from beamfilter.io.sources.base import Received, Rejected
from beamfilter.live.queries import StoreQueries
from beamfilter.live.safety import RAW_LIMIT, bounded, bounded_rejected, damaged, fingerprint, lock
from beamfilter.live.schema import (
    POSITIONS_KEPT,
    REQUIRED_TABLES,
    SCHEMA,
    SCHEMA_VERSION,
    LoggedEvent,
)

__all__ = ["RAW_LIMIT", "SCHEMA_VERSION", "LoggedEvent", "StateFileError", "Store", "bounded",
           "bounded_rejected", "damaged", "fingerprint"]

class Store(StoreQueries):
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
        self.readonly = readonly
        self._lock_fd: int | None = None
        if self.path is not None and not readonly:
            # before SQLite opens it: the lock is what makes this the only writer
            self._lock_fd = lock(self.path)
        try:
            if self.path is None:
                self.db = sqlite3.connect(":memory:", check_same_thread=False)
            elif readonly:
                if self.path.is_dir():
                    raise StateFileError(f"{self.path}: is a directory, not a state file")
                if not self.path.exists():
                    raise StateFileError(f"state file {str(self.path)!r} does not exist")
                self.db = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True,
                                          check_same_thread=False)
            else:
                self.db = sqlite3.connect(str(self.path), check_same_thread=False)
        except BaseException:
            self._unlock()
            raise
        self.db.isolation_level = None  # explicit BEGIN/COMMIT: one transaction per batch
        try:
            if not readonly:
                self._check_ours()  # before the first write: WAL mode already changes the file
                self.db.execute("PRAGMA journal_mode=WAL")
                self.db.execute(f"PRAGMA synchronous={synchronous.upper()}")
                # tables and marker in one transaction: a crash cannot leave tables unmarked
                self.db.executescript(f"BEGIN; {SCHEMA} INSERT OR IGNORE INTO meta (key, value) "
                                      f"VALUES ('schema', '{SCHEMA_VERSION}'); COMMIT;")
            self._check_schema()
        except sqlite3.DatabaseError as exc:
            self.close()
            raise damaged(self.path, exc) from exc
        except BaseException:
            self.close()
            raise
        self._tables = {r[0] for r in self.db.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'")}
        self._next_seq: dict[str, int] = {}
        self.last_rejected: list[Rejected] = []
        #: How many events of the last :meth:`write` were copies of logged ones.
        self.last_duplicates = 0

    def verify(self) -> None:
        """SQLite's quick check of every page (reads the whole file once).

        Raises
        ------
        StateFileError
            When a page is damaged (with what to do about it).
        """
        try:
            rows = [str(r[0]) for r in self.db.execute("PRAGMA quick_check(5)")]
        except sqlite3.DatabaseError as exc:
            raise damaged(self.path, exc) from exc
        if rows != ["ok"]:
            raise damaged(self.path, sqlite3.DatabaseError(
                "database disk image is malformed: " + "; ".join(rows)[:200]))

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
        if not tables >= REQUIRED_TABLES:
            raise StateFileError(f"{self.path}: not a beamfilter state file (tables missing)")
        version = self.meta("schema")
        if version is None and not self.readonly:
            self.set_meta("schema", str(SCHEMA_VERSION))
        elif version is not None and version != str(SCHEMA_VERSION):
            raise StateFileError(f"{self.path}: schema version {version}, this beamfilter "
                                 f"reads version {SCHEMA_VERSION}")

    # metadata ---------------------------------------------------------------------------------

    def set_meta(self, key: str, value: str) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))

    def bind(self, environment_text: str, settings: dict[str, Any], *, source: str | None = None,
             append: bool = False) -> None:
        """Tie the file to an environment, filter settings and a source; a later run must use
        the same environment and settings, and the same source unless ``append``.

        Raises
        ------
        StateFileError
            When the file already belongs to another environment or other settings, or (without
            ``append``) has watched another source.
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
            if source is not None:
                self.set_meta("sources", json.dumps([source]))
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
        if source is None:
            return
        sources = self.sources()
        if source in sources:
            return
        if sources and not append:
            shown = ", ".join(sources[:3]) + (" ..." if len(sources) > 3 else "")
            raise StateFileError(f"{self.path}: this state file watched {shown}, not {source}; "
                                 "use a new --state file, or --append to add this source's "
                                 "events to the same run")
        self.set_meta("sources", json.dumps([*sources, source]))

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
              rejected: Sequence[Rejected], *,
              quarantined: Sequence[tuple[Received, str, str]] = (),
              gaps: Sequence[tuple[str, int, int]] = (),
              position: tuple[str, str, dict[str, Any]] | None = None) -> list[int | None]:
        """Log a batch in one transaction; return each accepted event's id (``None``: duplicate).

        With the batch go the events put in quarantine (``(event, observation, reason)``), the
        gaps found (``(source, first, last)`` seqs missing) and where the source may resume
        (``(source, key, value)``, see :meth:`positions`): all or nothing of it is stored.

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
            for item, observation, why in quarantined:
                e = item.event
                cur.execute(
                    "INSERT OR IGNORE INTO quarantine (source, seq, observation, label, dir, t, "
                    "received, position, reason) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (item.store_source, e.seq, observation, e.label, e.dir, e.t, item.received,
                     item.position, why))
            now = time.time()
            for source, first, last in gaps:
                cur.execute("INSERT OR IGNORE INTO gaps (source, first, last, detected) "
                            "VALUES (?, ?, ?, ?)", (source, first, last, now))
            if position is not None:
                self._save_position(cur, *position, now)
            for r in map(bounded_rejected, rejected):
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

    def _save_position(self, cur: sqlite3.Cursor, source: str, key: str, value: dict[str, Any],
                       now: float) -> None:
        cur.execute("INSERT OR REPLACE INTO positions (source, key, value, saved) "
                    "VALUES (?, ?, ?, ?)", (source, key, json.dumps(value), now))
        cur.execute("DELETE FROM positions WHERE source = ? AND key NOT IN (SELECT key FROM "
                    "positions WHERE source = ? ORDER BY saved DESC LIMIT ?)",
                    (source, source, POSITIONS_KEPT))

    def clear_quarantine(self) -> int:
        """Drop every quarantined event (an operator's decision); return how many there were.
        The number is kept in ``counters`` (``quarantine_cleared``)."""
        n = self.quarantined_count()
        if n:
            self.db.execute("BEGIN IMMEDIATE")
            self.db.execute("DELETE FROM quarantine")
            self.db.execute("INSERT INTO counters (name, value) VALUES ('quarantine_cleared', ?) "
                            "ON CONFLICT (name) DO UPDATE SET value = value + excluded.value",
                            (n,))
            self.db.execute("COMMIT")
        return n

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

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def close(self) -> None:
        """Close the file. A writable store leaves it as one file: the write-ahead log is
        folded in and removed (no ``-wal`` and ``-shm`` files next to it), as long as no other
        process still reads it."""
        db = getattr(self, "db", None)
        if db is not None:
            if not self.readonly and self.path is not None:
                with contextlib.suppress(sqlite3.Error):
                    db.execute("PRAGMA journal_mode=DELETE")
            db.close()
        self._unlock()

    def _unlock(self) -> None:
        if getattr(self, "_lock_fd", None) is not None:
            assert self._lock_fd is not None
            os.close(self._lock_fd)  # closing the descriptor drops the lock
            self._lock_fd = None


def _described(event: Event) -> str:
    """``a +1 at t=3.5``: an event in a few characters, for reasons and raw columns."""
    sign = "" if event.dir is None else (" +1" if event.dir == 1 else " -1")
    return f"{event.label}{sign}" + ("" if event.t is None else f" at t={event.t}")
