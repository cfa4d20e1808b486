"""The tables of a state file (:class:`~beamfilter.live.store.Store`), and the row of an event.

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
``gaps``
    Every run of ``seq`` numbers a source skipped (``source``, ``first``, ``last``, ``detected``):
    events the watcher never received — a broker that lost its queue, a device that dropped
    messages. A file with gaps is "consistent, with N gaps", never just consistent.
``quarantine``
    Events whose ``seq`` jumped implausibly far ahead of their source and that nothing
    confirmed: stored with the reason, never applied, never moving the source on (see
    docs/live.md, "Late events, gaps and quarantine"); ``beamfilter state FILE --quarantine``
    lists them, ``--clear-quarantine`` drops them.
``positions``
    Where a source may resume reading (a followed file: the byte offset after the last logged
    line of each incarnation), written in the same transaction as the events it covers.

The ``sources`` meta key lists the sources the file has watched: a run on another source is
refused unless it asks to append (``--append``), so that two unrelated streams are not mixed by
accident.

Tables added after the first release (``gaps``, ``quarantine``, ``positions``) are created when
an older file is opened for writing, and read as empty from an older file opened read-only.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EVENT_COLUMNS", "POSITIONS_KEPT", "REQUIRED_TABLES", "SCHEMA", "SCHEMA_VERSION",
           "LoggedEvent"]

SCHEMA_VERSION = 1

SCHEMA = """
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
CREATE TABLE IF NOT EXISTS gaps (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    source TEXT NOT NULL,
    first INTEGER NOT NULL,
    last INTEGER NOT NULL,
    detected REAL NOT NULL,
    UNIQUE (source, first)
);
CREATE TABLE IF NOT EXISTS quarantine (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    source TEXT NOT NULL,
    seq INTEGER NOT NULL,
    observation TEXT NOT NULL,
    label TEXT NOT NULL,
    dir INTEGER,
    t REAL,
    received REAL NOT NULL,
    position TEXT NOT NULL,
    reason TEXT NOT NULL,
    UNIQUE (source, seq)
);
CREATE TABLE IF NOT EXISTS positions (
    source TEXT NOT NULL,
    key TEXT NOT NULL,
    value TEXT NOT NULL,
    saved REAL NOT NULL,
    PRIMARY KEY (source, key)
);
"""

REQUIRED_TABLES = {"meta", "events", "rejected", "checkpoint", "counters"}
#: Positions kept per source (a followed file's last incarnations).
POSITIONS_KEPT = 8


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


EVENT_COLUMNS = "id, source, seq, observation, label, dir, t, received, position, flag"
