"""The SQLite state file: idempotent logging, persistent seq numbers, checkpoints, binding."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamfilter.errors import StateFileError
from beamfilter.io.logs import Event
from beamfilter.io.sources import Received, Rejected
from beamfilter.live.store import Store


def _rx(label: str, seq: int | None = None, source: str = "s") -> tuple[Received, str]:
    return Received(Event(label, seq=seq, source=source), 1.0, "here"), label


def test_wal_mode_and_schema(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    assert store.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert store.meta("schema") == "1"
    store.close()


def test_same_source_and_seq_is_logged_once(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    store.bind("{}", {})
    first = store.write([_rx("a", 5), _rx("b", 6), _rx("a", 5)], [])
    assert first[0] is not None and first[1] is not None and first[2] is None
    again = store.write([_rx("a", 5), _rx("a", 5, source="other")], [])
    assert again[0] is None and again[1] is not None
    assert store.counts() == {"events": 3, "rejected": 0, "duplicates": 2}
    rows = store.db.execute("SELECT source, seq, observation FROM events ORDER BY id").fetchall()
    assert rows == [("s", 5, "a"), ("s", 6, "b"), ("other", 5, "a")]


def test_a_seq_used_again_for_another_event_is_a_rejected_input(tmp_path: Path) -> None:
    # a device that reboots and counts from 0 again: its new events are not replays, and must
    # not vanish as duplicates without a word
    store = Store(tmp_path / "s.sqlite")
    store.bind("{}", {})

    def rx(label: str, d: int, t: float) -> tuple[Received, str]:
        return Received(Event(label, d, t, 0, "door"), t, "message 9"), label

    assert store.write([rx("a", 1, 10.0)], [])[0] is not None
    assert store.write([rx("a", 1, 10.0)], []) == [None]  # the same event again: a replay
    assert (store.last_duplicates, store.last_rejected) == (1, [])
    assert store.write([rx("b", -1, 99.5)], []) == [None]
    assert store.last_duplicates == 0 and len(store.last_rejected) == 1
    reason = store.last_rejected[0].reason
    assert reason.startswith("seq reused: seq 0 of 'door'") and "a +1 at t=10.0" in reason
    assert store.last_rejected[0].raw == "b -1 at t=99.5"
    store.write([rx("b", -1, 99.5)], [])  # the same clash again (redelivered): logged once
    assert store.counts() == {"events": 1, "rejected": 1, "duplicates": 1}
    assert store.rejected_by_reason() == {"seq reused": 1}


def test_assigned_seqs_continue_after_reopening(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    store = Store(path)
    store.write([_rx("a"), _rx("b"), _rx("a", 10), _rx("c")], [])
    store.close()
    store = Store(path)
    store.write([_rx("d")], [])
    seqs = [r[0] for r in store.db.execute("SELECT seq FROM events ORDER BY id")]
    assert seqs == [0, 1, 10, 11, 12]


def test_rejected_inputs_with_a_replay_key_are_logged_once(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    bad = Rejected("f", "line 3", "xx", "not JSON", 0.0, replay_key="line 3")
    noise = Rejected("serial", "byte 9", "ff ff", "garbage", 0.0, count=2)
    store.write([], [bad, noise])
    assert [r.position for r in store.last_rejected] == ["line 3", "byte 9"]
    store.write([], [bad, noise])
    assert [r.position for r in store.last_rejected] == ["byte 9"]
    assert store.counts()["rejected"] == 1 + 2 + 2
    assert store.rejected_by_reason() == {"not JSON": 1, "garbage": 4}


def test_checkpoint_and_replay_tail(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    ids = store.write([_rx("a", k) for k in range(5)], [])
    assert store.load_checkpoint() is None
    store.save_checkpoint(ids[2], {"x": 1}, flags=[(ids[1], "impossible")])
    assert store.load_checkpoint() == (ids[2], {"x": 1})
    assert [e.seq for e in store.events_after(ids[2])] == [3, 4]
    assert [e.flag for e in store.events_after(0)] == [None, "impossible", None, None, None]
    assert [e.seq for e in store.events_after(0, batch=2)] == [0, 1, 2, 3, 4]
    assert [e.seq for e in store.latest_events(2)] == [3, 4]


def test_binding_to_another_environment_or_settings_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    store = Store(path)
    store.bind('{"env": 1}', {"policy": "reset"})
    store.bind('{"env": 1}', {"policy": "reset"})  # the same: fine
    with pytest.raises(StateFileError, match="another environment"):
        store.bind('{"env": 2}', {"policy": "reset"})
    with pytest.raises(StateFileError, match="policy"):
        store.bind('{"env": 1}', {"policy": "skip"})
    assert store.environment_text() == '{"env": 1}'


def test_readonly_and_foreign_files(tmp_path: Path) -> None:
    with pytest.raises(StateFileError, match="does not exist"):
        Store(tmp_path / "missing.sqlite", readonly=True)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not sqlite at all" * 100)
    with pytest.raises(StateFileError, match="not a beamfilter state file"):
        Store(junk)
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.commit()
    with pytest.raises(StateFileError, match="tables missing"):
        Store(other, readonly=True)
    path = tmp_path / "s.sqlite"
    Store(path).write([_rx("a", 1)], [])
    ro = Store(path, readonly=True)
    assert ro.counts()["events"] == 1
    with pytest.raises(StateFileError, match="readonly"):
        ro.write([_rx("b", 2)], [])
    with pytest.raises(StateFileError, match="synchronous"):
        Store(None, synchronous="OFF")


def test_a_failed_batch_leaves_nothing_behind(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    store.write([_rx("a")], [])
    store.db.execute("CREATE TRIGGER no_c BEFORE INSERT ON events WHEN NEW.label = 'c' "
                     "BEGIN SELECT RAISE(ABORT, 'refused'); END")
    with pytest.raises(StateFileError, match="cannot log the batch"):
        store.write([_rx("b"), _rx("c")], [])
    assert store.counts()["events"] == 1
    store.write([_rx("d")], [])
    assert [r[0] for r in store.db.execute("SELECT seq FROM events ORDER BY id")] == [0, 1]


def test_one_writer_per_state_file(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    first = Store(path)
    with pytest.raises(StateFileError, match=f"in use by pid {os.getpid()}"):
        Store(path)
    reader = Store(path, readonly=True)  # readers are welcome
    reader.close()
    first.close()
    Store(path).close()  # free again


def test_seqs_beyond_sqlite_integers_are_rejected_not_fatal(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.sqlite")
    store.bind("{}", {})
    ids = store.write([_rx("a", 2**63), _rx("b", 2**63 - 1), _rx("c")], [])
    assert ids[0] is None and ids[1] is not None and ids[2] is None
    assert [r.reason for r in store.last_rejected] == [
        "'seq' 9223372036854775808 is outside 0 .. 2**63 - 1",
        "no sequence number left for source 's'"]
    assert store.counts() == {"events": 1, "rejected": 2, "duplicates": 0}
    store.close()


def test_an_explicit_seq_after_a_restart_keeps_implicit_ones_above_the_stored_maximum(
        tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    store = Store(path)
    store.bind("{}", {})
    store.write([_rx("a", 10)], [])
    store.close()
    store = Store(path)
    store.write([_rx("b", 3)], [])  # an older explicit seq, new to the file
    ids = store.write([_rx("c") for _ in range(8)], [])
    assert None not in ids  # none of them collides with seq 10
    seqs = [r[0] for r in store.db.execute("SELECT seq FROM events WHERE label = 'c' ORDER BY id")]
    assert seqs == list(range(11, 19))
    assert store.counts()["duplicates"] == 0
    store.close()


def test_an_unrelated_sqlite_database_is_refused_untouched(tmp_path: Path) -> None:
    path = tmp_path / "other.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE meta (key TEXT, value TEXT)")  # even a table of the same name
    db.execute("CREATE TABLE photos (id INTEGER, name TEXT)")
    db.commit()
    db.close()
    before = path.read_bytes()
    with pytest.raises(StateFileError, match=r"not a beamfilter state file.*meta, photos"):
        Store(path)
    assert path.read_bytes() == before
    db = sqlite3.connect(path)
    assert {r[0] for r in db.execute("SELECT name FROM sqlite_master")} == {"meta", "photos"}
    assert db.execute("PRAGMA journal_mode").fetchone()[0] != "wal"
    db.close()
    # an empty database file, and our own file, are fine
    sqlite3.connect(tmp_path / "empty.sqlite").close()
    Store(tmp_path / "empty.sqlite").close()
    Store(tmp_path / "empty.sqlite").close()


@settings(max_examples=40, deadline=None)
@given(batches=st.lists(st.lists(st.tuples(st.sampled_from(["s", "t"]),
                                            st.integers(0, 12)), max_size=6), max_size=5),
       reopen=st.booleans())
def test_last_seq_and_has_event_answer_from_the_log(tmp_path_factory: pytest.TempPathFactory,
                                                    batches: list[list[tuple[str, int]]],
                                                    reopen: bool) -> None:
    # the model: a (source, seq) is logged the first time it comes (same label, so later copies
    # are duplicates); the last seq of a source is that of its event logged last
    path = tmp_path_factory.mktemp("q") / "s.sqlite"
    store = Store(path)
    store.bind("{}", {})
    logged: set[tuple[str, int]] = set()
    last: dict[str, int] = {}
    for batch in batches:
        store.write([_rx("a", seq, source) for source, seq in batch], [])
        for source, seq in batch:
            if (source, seq) not in logged:
                logged.add((source, seq))
                last[source] = seq
    if reopen:  # what a restart reads
        store.close()
        store = Store(path, readonly=True)
    for source in ("s", "t", "never"):
        assert store.last_seq(source) == last.get(source)
        for seq in range(13):
            assert store.has_event(source, seq) == ((source, seq) in logged)
    store.close()
