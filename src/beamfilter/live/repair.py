"""Checking a state file, and salvaging the readable part of a damaged one.

:func:`check` (``beamfilter state FILE --check``) runs SQLite's own integrity check and then the
store's invariants: the environment and settings can be read and match their fingerprint, the
checkpoint covers only logged events, its count of applied and impossible events agrees with the
log, and the state it gives (checkpoint plus the events after it) is the state a replay of the
whole log from the start gives.

:func:`salvage` (``beamfilter state FILE --salvage NEW``) copies what can still be read of a
damaged file into a new one: its environment, settings and sources, and every event, rejected
input, gap and quarantined event whose rows can be read, in their order. The new file has no
checkpoint: its state is the replay of the salvaged events, computed when it is next opened.
Events on unreadable pages are lost — the salvage says how many ids it could not read.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from beamfilter.errors import BeamfilterError, StateFileError
from beamfilter.live.schema import EVENT_COLUMNS, LoggedEvent
from beamfilter.live.store import Store, damaged, fingerprint

__all__ = ["check", "salvage"]

_CHUNK = 512


def check(path: Path, replay: Callable[[Store], dict[str, Any]] | None = None) -> dict[str, Any]:
    """``{"ok", "problems", "checked"}`` for the state file at ``path``.

    ``replay(store)`` returns ``{"from_checkpoint", "from_start"}``: the possible regions and
    impossible count both ways (the caller builds the filter; this layer does not load
    environments).
    """
    problems: list[str] = []
    checked: list[str] = []
    try:
        store = Store(path, readonly=True)
    except StateFileError as exc:
        return {"ok": False, "problems": [str(exc)], "checked": ["opened"]}
    try:
        try:
            rows = [r[0] for r in store.db.execute("PRAGMA integrity_check")]
        except sqlite3.DatabaseError as exc:
            rows = [str(exc)]
        checked.append("SQLite integrity check")
        if rows != ["ok"]:
            problems.extend(f"SQLite: {r}" for r in rows[:20])
            return {"ok": False, "problems": problems, "checked": checked}
        try:
            _invariants(store, problems, checked, replay)
        except (sqlite3.DatabaseError, BeamfilterError) as exc:
            problems.append(str(exc))
    finally:
        store.close()
    return {"ok": not problems, "problems": problems, "checked": checked}


def _invariants(store: Store, problems: list[str], checked: list[str],
                replay: Callable[[Store], dict[str, Any]] | None) -> None:
    env = store.environment_text()
    if fingerprint(env) != store.meta("environment_fingerprint"):
        problems.append("the stored environment does not match its fingerprint")
    store.environment_data()
    store.settings()
    store.sources()
    checked.append("environment, settings and sources readable")
    cp = store.load_checkpoint()
    if cp is not None:
        applied, data = cp
        last = store.last_event_id()
        if applied > last:
            problems.append(f"the checkpoint covers events up to id {applied}, the log ends at "
                            f"id {last}")
        covered = store.db.execute("SELECT COUNT(*) FROM events WHERE id <= ?",
                                   (applied,)).fetchone()[0]
        if int(data.get("applied", -1)) != covered:
            problems.append(f"the checkpoint says {data.get('applied')} event(s) applied, the "
                            f"log holds {covered} up to id {applied} (two writers?)")
        flagged = store.db.execute("SELECT COUNT(*) FROM events WHERE id <= ? AND flag = "
                                   "'impossible'", (applied,)).fetchone()[0]
        if int(data.get("impossible", -1)) != flagged:
            problems.append(f"the checkpoint counts {data.get('impossible')} impossible "
                            f"event(s), the log flags {flagged} up to id {applied}")
        checked.append("checkpoint agrees with the log")
    if replay is not None:
        both = replay(store)
        if both["from_checkpoint"] != both["from_start"]:
            problems.append(f"the checkpoint gives {both['from_checkpoint']}, a replay of the "
                            f"whole log gives {both['from_start']}")
        checked.append("checkpoint agrees with a replay from the start")


def _rows(db: sqlite3.Connection, table: str, columns: str, lost: list[int]
          ) -> Iterator[tuple[Any, ...]]:
    """Every readable row of ``table`` by id, halving the id ranges that cannot be read down to
    single ids (which are then counted in ``lost``)."""
    try:
        top = db.execute(f"SELECT MAX(id) FROM {table}").fetchone()[0]
    except sqlite3.DatabaseError:
        top = None
    if top is None:
        with contextlib.suppress(sqlite3.DatabaseError):
            row = db.execute("SELECT seq FROM sqlite_sequence WHERE name = ?",
                             (table,)).fetchone()
            top = None if row is None else row[0]
    if top is None:
        return
    # highest range first on the stack, so the lowest is read first: ids come out in order
    stack = [(max(1, h - _CHUNK + 1), h) for h in range(int(top), 0, -_CHUNK)]
    while stack:
        lo, hi = stack.pop()
        try:
            rows = db.execute(f"SELECT {columns} FROM {table} WHERE id BETWEEN ? AND ? "
                              "ORDER BY id", (lo, hi)).fetchall()
        except sqlite3.DatabaseError:
            if lo == hi:
                lost.append(lo)
            else:
                mid = (lo + hi) // 2
                stack.extend([(mid + 1, hi), (lo, mid)])
            continue
        yield from rows


def salvage(path: Path, new: Path) -> dict[str, int]:
    """Copy the readable part of the state file ``path`` into the new state file ``new``;
    return counts of what was copied and of the event ids that could not be read.

    Raises
    ------
    StateFileError
        When ``new`` exists already, or even the environment of ``path`` cannot be read.
    """
    if new.exists():
        raise StateFileError(f"{new}: exists already; salvage writes a new state file")
    if not path.is_file():
        raise StateFileError(f"state file {str(path)!r} does not exist")
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        try:
            meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as exc:
            raise StateFileError(f"{path}: its meta table cannot be read ({exc}): without the "
                                 "environment nothing can be salvaged") from exc
        if "environment" not in meta:
            raise StateFileError(f"{path}: holds no environment: nothing to salvage")
        lost: list[int] = []
        events = [LoggedEvent(*r) for r in _rows(db, "events", EVENT_COLUMNS, lost)]
        ignored: list[int] = []
        rejected = list(_rows(db, "rejected", "source, position, raw, reason, received, count, "
                                               "replay_key", ignored))
        gaps = list(_rows(db, "gaps", "source, first, last, detected", ignored)) \
            if _has(db, "gaps") else []
        held = list(_rows(db, "quarantine", "source, seq, observation, label, dir, t, received, "
                                             "position, reason", ignored)) \
            if _has(db, "quarantine") else []
    finally:
        db.close()
    out = Store(new)
    try:
        settings = json.loads(meta.get("settings") or "{}")
        out.bind(meta["environment"], settings if isinstance(settings, dict) else {})
        c = out.db
        c.execute("BEGIN IMMEDIATE")
        try:
            if "sources" in meta:
                out.set_meta("sources", meta["sources"])
            c.executemany("INSERT OR IGNORE INTO events (source, seq, observation, label, dir, "
                          "t, received, position) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                          [(e.source, e.seq, e.observation, e.label, e.dir, e.t, e.received,
                            e.position) for e in events])
            c.executemany("INSERT OR IGNORE INTO rejected (source, position, raw, reason, "
                          "received, count, replay_key) VALUES (?, ?, ?, ?, ?, ?, ?)", rejected)
            c.executemany("INSERT OR IGNORE INTO gaps (source, first, last, detected) "
                          "VALUES (?, ?, ?, ?)", gaps)
            c.executemany("INSERT OR IGNORE INTO quarantine (source, seq, observation, label, "
                          "dir, t, received, position, reason) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                          held)
            c.execute("COMMIT")
        except sqlite3.Error as exc:
            c.execute("ROLLBACK")
            raise damaged(new, exc) from exc
    finally:
        out.close()
    return {"events": len(events), "rejected": len(rejected), "gaps": len(gaps),
            "quarantined": len(held), "unreadable_event_ids": len(lost)}


def _has(db: sqlite3.Connection, table: str) -> bool:
    try:
        return db.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?",
                          (table,)).fetchone() is not None
    except sqlite3.DatabaseError:
        return False
