"""A followed log that is rotated: renamed and created again, or truncated in place.

Lines without a ``seq`` are keyed by their line number in *their* file (its incarnation), so the
file that replaces a log at the same path is read from its first line, and a restart that reads
the current file again applies none of it twice.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

from live_helpers import example

from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.logs import event_from_observation, format_event
from beamfilter.io.sources.base import Received
from beamfilter.io.sources.files import FileSource
from beamfilter.live.emulator import emulation_path
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher
from beamfilter.observation import Observation


def _lines(word: tuple[Observation, ...], alphabet, t0: float | None = None) -> str:  # type: ignore[no-untyped-def]
    # no seq: only the line number and the file tell two lines apart (and no t either, unless
    # t0 is given)
    return "".join(format_event(event_from_observation(
        o, alphabet, t=None if t0 is None else t0 + k)) + "\n" for k, o in enumerate(word))


def _drain(watcher: Watcher, until: int, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while watcher.events < until and time.monotonic() < deadline:
        watcher.process(watcher.source.poll(0.05))
    # and nothing more than that arrives
    watcher.process(watcher.source.poll(0.1))


def test_a_renamed_log_is_finished_and_the_new_one_read_from_its_start(tmp_path: Path) -> None:
    loaded = example("fig3b")
    word, regions = emulation_path(loaded.decomposition, seed=21, events=120)
    log, state = tmp_path / "beams.jsonl", tmp_path / "s.sqlite"
    log.write_text(_lines(word[:50], loaded.alphabet))
    src = FileSource(log, follow=True)
    watcher = Watcher(loaded.graph, src, Store(state))
    _drain(watcher, 50)
    # logrotate's default: the log is renamed; the writer finishes a line in the old file (its
    # last one without a newline) before it opens the new log
    log.rename(tmp_path / "beams.jsonl.1")
    with (tmp_path / "beams.jsonl.1").open("a") as old:
        old.write(_lines(word[50:60], loaded.alphabet).rstrip("\n"))
    log.write_text(_lines(word[60:], loaded.alphabet))
    _drain(watcher, len(word))
    assert watcher.events == len(word) and watcher.duplicates == 0
    assert src.rotations == 1
    expected = RegionFilter(loaded.graph).run(word).final
    assert watcher.snapshot().possible == expected.ids
    assert regions[-1] in expected.ids
    watcher.checkpoint()
    watcher.store.close()
    src.close()

    # a restart goes on in the current log from the offset stored with its last lines: it
    # reads none of them again
    again = Watcher(loaded.graph, FileSource(log, follow=True), Store(state))
    _drain(again, len(word) + 1, timeout=0.5)
    assert again.events == len(word) and again.duplicates == 0
    assert again.source.resumed_at == log.stat().st_size
    assert again.snapshot().possible == expected.ids
    again.store.close()


def test_a_truncated_log_is_read_again_from_its_first_line(tmp_path: Path) -> None:
    loaded = example("fig3b")
    word, _ = emulation_path(loaded.decomposition, seed=22, events=70)
    log, state = tmp_path / "beams.jsonl", tmp_path / "s.sqlite"
    # lines with their time, as a real log has: truncated in place, the file keeps its inode,
    # and the new first line is what tells it from the old file
    log.write_text(_lines(word[:40], loaded.alphabet, t0=1000.0))
    src = FileSource(log, follow=True)
    watcher = Watcher(loaded.graph, src, Store(state))
    _drain(watcher, 40)
    # copytruncate: the content is copied away and the log emptied in place (same file)
    shutil.copy(log, tmp_path / "beams.jsonl.1")
    log.open("w").close()
    watcher.process(src.poll(0.1))
    with log.open("a") as f:
        f.write(_lines(word[40:], loaded.alphabet, t0=1040.0))
    _drain(watcher, len(word))
    assert watcher.events == len(word) and watcher.duplicates == 0
    assert src.rotations == 1
    assert watcher.snapshot().possible == RegionFilter(loaded.graph).run(word).final.ids
    watcher.store.close()


def test_a_log_truncated_to_the_same_first_line_shows_as_lines_reused(tmp_path: Path) -> None:
    # the documented limit: same inode, same first line (no seq, no t) is the same incarnation;
    # the lines that differ from the old ones must show, not vanish as duplicates
    loaded = example("fig3b")
    log, state = tmp_path / "beams.jsonl", tmp_path / "s.sqlite"
    a, b = '{"label": "a", "dir": 1}\n', '{"label": "b"}\n'
    log.write_text(a + b + a)
    src = FileSource(log, follow=True)
    watcher = Watcher(loaded.graph, src, Store(state))
    _drain(watcher, 3)
    log.open("w").close()
    watcher.process(src.poll(0.1))
    log.write_text(a + '{"label": "c"}\n')
    _drain(watcher, 4, timeout=0.5)
    snap = watcher.snapshot()
    assert (snap.events, snap.duplicates, snap.rejected) == (3, 1, 1)
    assert watcher.store.rejected_by_reason() == {"line reused": 1}
    watcher.store.close()


def _keys(path: Path) -> set[tuple[str, int | None]]:
    items = FileSource(path, name="file:beams").poll(0.1)
    return {(i.store_source, i.event.seq) for i in items if isinstance(i, Received)}


def test_what_tells_two_incarnations_apart(tmp_path: Path) -> None:
    log = tmp_path / "beams.jsonl"
    log.write_text('{"label": "a", "dir": 1}\n{"label": "b", "dir": 1}\n')
    first = _keys(log)
    assert len(first) == 2 and _keys(log) == first  # the same file read again
    # rewritten in place (same inode) with another first line: the same line numbers, new keys
    with log.open("r+") as f:
        f.write('{"label": "a", "dir": -1}\n{"label": "b", "dir": 1}\n')
    assert not _keys(log) & first
    # the same text in another file (another inode): new keys too
    other = tmp_path / "copy.jsonl"
    shutil.copy(log, other)
    assert not _keys(other) & _keys(log)
