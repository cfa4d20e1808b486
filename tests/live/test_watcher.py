"""The watcher against the offline filter: same state, the truth inside, nothing lost or applied
twice across restarts, and a documented policy for impossible events."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from live_helpers import Batches, example

from beamfilter.environment import Beam, Environment
from beamfilter.errors import TrackerError
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.io.logs import Event, event_from_observation, format_event
from beamfilter.io.sources import Received, Source, open_source
from beamfilter.live.counts import count_digits, decimal_text, format_count
from beamfilter.live.emulator import emulation_path
from beamfilter.live.store import Store
from beamfilter.live.tracker import Tracker
from beamfilter.live.watcher import Watcher, WatcherSettings, offline_state
from beamfilter.observation import Observation
from beamfilter.plan import Plan
from beamfilter.simulate import simulate
from beamfilter.words import Alphabet
from strategies import environments


def _write_log(path: Path, word, alphabet: Alphabet, *, mode: str = "w") -> None:
    with path.open(mode) as fh:
        for o in word:
            fh.write(format_event(event_from_observation(o, alphabet)) + "\n")


def _watch(graph: RegionGraph, log: Path, state: Path | None, **kw) -> Watcher:
    alphabet = Alphabet.of(graph.decomposition.environment)
    w = Watcher(graph, open_source(f"file:{log}", alphabet=alphabet), Store(state), **kw)
    w.run()
    return w


@settings(max_examples=15)
@given(env=environments(), seed=st.integers(0, 10_000))
def test_watching_a_log_gives_the_offline_filter_and_contains_the_truth(
        tmp_path_factory: pytest.TempPathFactory, env, seed: int) -> None:
    plan = Plan(env)
    d, g = plan.decomposition, plan.graph
    sim = simulate(d, 25, seed=seed)
    folder = tmp_path_factory.mktemp("w")
    _write_log(folder / "log.jsonl", sim.word, Alphabet.of(env))
    w = _watch(g, folder / "log.jsonl", folder / "s.sqlite")
    snap = w.snapshot()
    offline = RegionFilter(g).run(sim.word)
    assert snap.possible == offline.final.ids
    assert sim.regions[-1] in snap.possible
    assert snap.events == len(sim.word) and snap.consistent
    assert snap.sequences == str(PossibleSequences(g, sim.word).count())


@settings(max_examples=15)
@given(env=environments(), seed=st.integers(0, 10_000), data=st.data())
def test_a_crash_anywhere_then_a_restart_loses_and_repeats_nothing(
        tmp_path_factory: pytest.TempPathFactory, env, seed: int, data: st.DataObject) -> None:
    plan = Plan(env)
    d, g = plan.decomposition, plan.graph
    alphabet = Alphabet.of(env)
    sim = simulate(d, 25, seed=seed)
    n = len(sim.word)
    cut = data.draw(st.integers(0, n), label="events before the crash")
    saved = data.draw(st.integers(0, cut), label="events covered by the last checkpoint")
    folder = tmp_path_factory.mktemp("c")
    log, state = folder / "log.jsonl", folder / "s.sqlite"
    _write_log(log, sim.word[:cut], alphabet)
    # the first run logs `cut` events but saves its state only after `saved` of them, then
    # dies without a word (no final checkpoint): what kill -9 leaves behind
    w = Watcher(g, open_source(f"file:{log}", alphabet=alphabet), Store(state),
                checkpoint_every=10**9)
    items = w.source.poll(0.0)
    w.process(items[:saved])
    if saved:
        w.checkpoint()
    w.process(items[saved:])
    w.store.close()  # no final checkpoint: what kill -9 leaves behind
    # the log grows, and a new watcher reads the whole file again
    _write_log(log, sim.word[cut:], alphabet, mode="a")
    again = _watch(g, log, state)
    assert again.replayed == cut - saved
    assert again.duplicates == cut
    offline = RegionFilter(g).run(sim.word)
    assert again.snapshot().possible == offline.final.ids
    assert again.tracker.applied == n == again.snapshot().events
    rows = again.store.db.execute("SELECT seq FROM events ORDER BY id").fetchall()
    assert [r[0] for r in rows] == list(range(n))
    assert again.snapshot().sequences == str(PossibleSequences(g, sim.word).count())
    ro = Store(state, readonly=True)
    assert offline_state(g, ro)["possible"] == list(offline.final.ids)


def _reference(g: RegionGraph, word, policy: str) -> tuple[set[int], int]:
    """The policies computed straight from G's edge list, without the filter's kernels."""
    everywhere = set(range(g.n_regions))
    state = set(everywhere)
    impossible = 0
    for o in word:
        nxt = {v for u in state for v in g.successors(u, o)}
        if not nxt:
            impossible += 1
            nxt = {v for u in everywhere for v in g.successors(u, o)} if policy == "reset" \
                else state
        state = nxt
    return state, impossible


@settings(max_examples=25)
@given(env=environments(), data=st.data(), policy=st.sampled_from(["reset", "skip"]))
def test_impossible_events_follow_the_policy(env, data: st.DataObject, policy: str) -> None:
    g = Plan(env).graph
    word = data.draw(st.lists(st.sampled_from(g.alphabet), max_size=30), label="word")
    t = Tracker(g, policy=policy)
    flagged = [t.apply(o).impossible for o in word]
    state, impossible = _reference(g, word, policy)
    assert set(t.state) == state and t.impossible == impossible == sum(flagged)
    assert t.consistent == (impossible == 0)
    if impossible and policy == "reset":
        # the count restarts at the last reset and covers the rest of the word
        last = max(i for i, f in enumerate(flagged) if f)
        restart = Tracker(g).anywhere.update(RegionFilter(g).initial, word[last])
        rest = PossibleSequences(g, word[last + 1:], restart.indices)
        assert t.sequences == rest.count() and t.segment_start == last + 1
    # a checkpoint resumes exactly
    copy = Tracker(g, policy=policy)
    copy.restore(json.loads(json.dumps(t.checkpoint())))
    assert (copy.state, copy.sequences, copy.impossible) == (t.state, t.sequences, t.impossible)


def test_bad_events_are_rejected_with_position_and_reason(tmp_path: Path) -> None:
    loaded = example("fig3b")  # a is directed, b is not
    log = tmp_path / "log.jsonl"
    log.write_text('{"label": "a", "dir": 1}\n{"label": "a"}\n{"label": "b", "dir": -1}\n'
                   '{"label": "zz"}\n{"label": "b"}\n{"label": "b", "seq": 4}\n'
                   '{"label": "b", "seq": 4}\n')
    w = _watch(loaded.graph, log, tmp_path / "s.sqlite")
    snap = w.snapshot()
    # line 4 (numbered) and "seq": 4 are two events (issue 6); the second "seq": 4 is a replay
    assert (snap.events, snap.rejected, snap.duplicates) == (3, 3, 1)
    reasons = {r.position: r.reason for r in snap.latest_rejected}
    assert "needs dir" in reasons["line 1"]
    assert "undirected" in reasons["line 2"]
    assert "unknown beam label" in reasons["line 3"]
    state = offline_state(loaded.graph, Store(tmp_path / "s.sqlite", readonly=True))
    assert state["rejected"] == 3 and state["events"] == 3


def test_debounce_in_the_watcher(tmp_path: Path) -> None:
    loaded = example("fig1")
    log = tmp_path / "log.jsonl"
    times = [0.0, 0.01, 0.2, 0.21, 0.5]
    log.write_text("".join(f'{{"label": "a", "t": {t}}}\n' for t in times))
    w = _watch(loaded.graph, log, None, debounce=0.05)
    assert w.snapshot().events == 3 and w.snapshot().rejected == 2
    assert all("debounced" in r.reason for r in w.snapshot().latest_rejected)


def test_settings_start_and_policy(tmp_path: Path) -> None:
    loaded = example("fig3b")
    g = loaded.graph
    log = tmp_path / "log.jsonl"
    _write_log(log, [Observation("e"), Observation("e")], loaded.alphabet)
    w = _watch(g, log, tmp_path / "s.sqlite", settings=WatcherSettings(("r1",), False, "skip"))
    assert w.snapshot().possible == ("r1",)
    w.store.close()
    with pytest.raises(Exception, match="other filter settings"):
        Watcher(g, open_source(f"file:{log}"), Store(tmp_path / "s.sqlite"))
    with pytest.raises(TrackerError, match="unknown policy"):
        Tracker(g, policy="panic")
    with pytest.raises(TrackerError, match="unreadable checkpoint"):
        Tracker(g).restore({"possible": ["r1"]})


def test_run_stops_on_idle_max_events_and_stop(tmp_path: Path) -> None:
    loaded = example("fig1")
    log = tmp_path / "log.jsonl"
    _write_log(log, [Observation("a")] * 10, loaded.alphabet)
    w = Watcher(loaded.graph, open_source(f"file:{log}?follow=1"), Store(None))
    w.run(until_idle=0.2)
    assert w.events == 10 and not w.source.finished
    w.stop()
    w.run()  # returns at once
    w2 = Watcher(loaded.graph, open_source(f"file:{log}"), Store(None))
    w2.run(max_events=3)
    assert w2.events == 10  # one batch holds the whole file


def test_format_count() -> None:
    assert format_count(10**29) == str(10**29)
    assert format_count(123 * 10**40).startswith("≈1.23e42")


_Batches = Batches


@settings(max_examples=25)
@given(data=st.data())
def test_reordering_restores_seq_order(data: st.DataObject) -> None:
    loaded = example("fig3b")
    word, _ = emulation_path(loaded.decomposition, seed=data.draw(st.integers(0, 50)),
                             events=30)
    items = [Received(event_from_observation(o, loaded.alphabet, seq=k, source="net"),
                      time.time(), f"message {k}") for k, o in enumerate(word)]
    shuffled = data.draw(st.permutations(items))
    cuts = sorted(data.draw(st.lists(st.integers(0, len(items)), max_size=5)))
    batches = [list(shuffled[a:b]) for a, b in zip([0, *cuts], [*cuts, len(items)],
                                                    strict=True)]
    w = Watcher(loaded.graph, _Batches(batches), Store(None), reorder=60.0)
    w.run()
    logged = [e.seq for e in w.store.events_after(0)]
    assert logged == list(range(len(word))) and w.reorderer.gaps == 0
    assert w.snapshot().possible == RegionFilter(loaded.graph).run(word).final.ids


def test_late_events_and_gaps() -> None:
    loaded = example("fig1")
    rx = [Received(event_from_observation(Observation("a"), loaded.alphabet, seq=k,
                                          source="net"), 0.0, f"message {k}")
          for k in range(6)]
    # 0 1, then 3 (2 never comes: released when the wait is over), then 2 late, 1 again
    w = Watcher(loaded.graph, _Batches([[rx[0], rx[1]], [rx[3]], [], [rx[2], rx[1]]]),
                Store(None), reorder=0.01)
    w.run()
    assert [e.seq for e in w.store.events_after(0)] == [0, 1, 3]
    assert w.reorderer.gaps == 1 and w.duplicates == 1
    assert [r.reason[:4] for r in w.snapshot().latest_rejected] == ["late"]


def test_huge_counts_survive_checkpoints_and_text() -> None:
    """Counts pass Python's 4300-digit limit on decimal text after a few thousand events."""
    # a corridor of three rooms split by two beams that share a label: every crossing is
    # ambiguous once the body is in the middle room, so the count doubles every two crossings
    env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
                      beams=(Beam("p", (2, 0), (2, 2), label="x"),
                             Beam("q", (4, 0), (4, 2), label="x")))
    g = Plan(env).graph
    t = Tracker(g)
    for _ in range(30_000):
        t.apply(Observation("x"))
    assert t.sequences is not None and count_digits(t.sequences) > 4300
    copy = Tracker(g)
    copy.restore(json.loads(json.dumps(t.checkpoint())))
    assert copy.sequences == t.sequences
    assert int(t.summary()["sequences"][:50]) == t.sequences // 10 ** (count_digits(
        t.sequences) - 50)
    assert decimal_text(t.sequences) == t.summary()["sequences"]
    assert format_count(t.sequences).endswith(f"({count_digits(t.sequences)} digits)")


def test_terminal_view_shows_state_counters_and_rejections(tmp_path: Path) -> None:
    from rich.console import Console

    from beamfilter.live.view import render

    loaded = example("fig3b")
    log = tmp_path / "log.jsonl"
    log.write_text('{"label": "e"}\n{"label": "b"}\nnonsense\n{"label": "e"}\n')
    w = _watch(loaded.graph, log, None)
    console = Console(record=True, width=140)
    console.print(render(w.snapshot()))
    text = console.export_text()
    assert "3 accepted · 1 rejected" in text and "INCONSISTENT" in text
    assert "not valid JSON" in text and "line 2" in text
    for rid in loaded.graph.region_ids:
        assert rid in text


def test_live_view_runs_the_watcher(tmp_path: Path) -> None:
    from rich.console import Console

    from beamfilter.live.view import run_with_view

    loaded = example("fig1")
    log = tmp_path / "log.jsonl"
    _write_log(log, [Observation("a"), Observation("b")], loaded.alphabet)
    w = Watcher(loaded.graph, open_source(f"file:{log}"), Store(None))
    console = Console(record=True, force_terminal=True, width=120)
    run_with_view(w, console, live=True)
    assert w.events == 2 and "2 accepted" in console.export_text()


def test_a_line_without_seq_and_an_explicit_seq_0_are_two_events(tmp_path: Path) -> None:
    g = example("fig3b").graph
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    log.write_text('{"label":"a","dir":1}\n{"label":"a","dir":-1,"seq":0}\n')
    w = _watch(g, log, state)
    assert w.events == 2 and w.duplicates == 0
    w.store.close()
    again = _watch(g, log, state)  # reading the same file again applies nothing twice
    assert again.events == 2 and again.store.counts() == {"events": 2, "rejected": 0,
                                                          "duplicates": 2}
    offline = RegionFilter(g).run([Observation("a"), Observation("a", True)])
    assert again.snapshot().possible == offline.final.ids
    again.store.close()


def test_rejections_of_the_watcher_are_not_counted_again_on_a_restart(tmp_path: Path) -> None:
    g = example("fig3b").graph  # a is directed, b is not
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    log.write_text('{"label": "zz"}\n{"label": "a"}\n{"label": "b", "dir": 1, "t": 0}\n'
                   '{"label": "b", "dir": 1, "t": 0.01}\n{"label": "zz", "seq": 7}\n')
    for run in range(3):
        w = _watch(g, log, state, debounce=0.05)
        counts = w.store.counts()
        assert counts["rejected"] == 4, run  # unknown, no dir, debounced, unknown with a seq
        assert w.rejected == 4  # the running count, read back from the file on a restart
        w.store.close()


def test_debounce_keeps_timeless_file_and_stdin_lines(tmp_path: Path) -> None:
    import io

    from beamfilter.io.sources.files import StdinSource

    loaded = example("fig3b")  # a is directed
    word = [Observation("a"), Observation("a", True), Observation("a")]
    log = tmp_path / "log.jsonl"
    _write_log(log, word, loaded.alphabet)  # no t: one read gives all lines one arrival time
    w = _watch(loaded.graph, log, None, debounce=0.05)
    offline = RegionFilter(loaded.graph).run(word)
    assert (w.events, w.rejected) == (3, 0)
    assert w.snapshot().possible == offline.final.ids
    stream = io.BytesIO(log.read_bytes())
    w = Watcher(loaded.graph, StdinSource(stream, alphabet=loaded.alphabet), Store(None),
                debounce=0.05)
    w.run()
    assert (w.events, w.rejected) == (3, 0)


def test_the_reorderer_is_not_quadratic_while_events_are_held() -> None:
    from dataclasses import dataclass

    from beamfilter.io.logs import Event
    from beamfilter.live.watcher import Reorderer

    reads = [0]

    @dataclass(frozen=True)
    class Counted(Received):  # counts how often the reorderer looks at a receipt time
        __slots__ = ("_at",)

        @property
        def received(self) -> float:  # type: ignore[override]
            reads[0] += 1
            return self._at

        @received.setter
        def received(self, value: float) -> None:
            object.__setattr__(self, "_at", value)

    n = 3000
    r = Reorderer(60.0, lambda source: None)
    held = [Counted(Event("a", seq=k, source="s"), float(k) / n, f"#{k}") for k in range(1, n)]
    for k in range(0, n - 1, 100):  # seq 0 is missing: everything is held, batch by batch
        assert r.order(held[k:k + 100], now=1.0) == []
    assert r.held == n - 1 and reads[0] <= 4 * n  # a scan per event would be ~n * n / 2
    released = r.order([], now=61.0)  # the wait is over: all of them, in order
    # (a source never logged before may start anywhere: where it starts is no gap)
    assert [i.event.seq for i in released] == list(range(1, n)) and r.gaps == 0
    assert r.held == 0 and reads[0] <= 8 * n


def test_an_unstorable_seq_is_a_rejection_in_the_watcher_not_a_duplicate() -> None:
    g = example("fig3b").graph
    items = [Received(Event("a", 1, seq=2**63, source="s"), 0.0, "message 0"),
             Received(Event("a", -1, seq=0, source="s"), 0.0, "message 1"),
             Received(Event("a", -1, seq=0, source="s"), 0.0, "message 2")]

    class Once(Source):
        def poll(self, timeout: float) -> list:
            got, self.finished = ([] if self.finished else items), True
            return got

    w = Watcher(g, Once(), Store(None))
    w.run()
    assert (w.events, w.rejected, w.duplicates) == (1, 1, 1)
    assert w.snapshot().duplicates == w.store.counts()["duplicates"] == 1
