"""The watcher, the state of a state file and the report start from a Plan and answer in its graph:
for a plan with paired beams, the paired environment's regions, as ``filter`` does."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from live_helpers import Batches

import beamfilter as bf
from beamfilter.errors import PairingError
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.logs import event_from_observation, format_event
from beamfilter.io.sources import Received
from beamfilter.live.report import ReportData, build_report, log_input, word_input
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher, offline_state
from beamfilter.simulate import simulate
from beamfilter.words import Alphabet


def _events(plan: bf.Plan, word: tuple) -> list[Received]:
    """The word as a source delivers it over the plan's graph (a pair's crossings made one)."""
    alphabet = Alphabet.of(plan.decomposition.environment)
    return [Received(event_from_observation(o, alphabet, seq=i, source="s"), 0.0, f"#{i}")
            for i, o in enumerate(word)]


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), name=st.sampled_from(["fig4", "fig3b"]))
def test_watcher_state_and_report_answer_in_the_plans_regions(
        tmp_path_factory: pytest.TempPathFactory, seed: int, name: str) -> None:
    plan = bf.examples.plan(name)
    # a body among the beams as they are (both members of a pair), its word paired by the plan
    sim = simulate(plan.beams_decomposition, 15, seed=seed)
    try:
        word = plan.word(sim.word, bounce=True)  # a body may turn back between a pair's beams
    except PairingError:  # a path through a pair's thin strip onto another beam's end
        assume(False)
    expected = RegionFilter(plan.graph).run(word).final.ids
    if not plan.paired:
        assert sim.regions[-1] in expected  # the truth
    state = tmp_path_factory.mktemp("p") / "s.sqlite"
    watcher = Watcher(plan, Batches([_events(plan, word)]), Store(state))
    watcher.run(poll=0.0)
    assert watcher.snapshot().possible == expected
    assert set(watcher.snapshot().regions) == set(plan.region_ids)
    watcher.store.close()
    store = Store(state, readonly=True)
    try:
        assert offline_state(plan, store)["possible"] == list(expected)
    finally:
        store.close()
    rep = build_report(plan, ReportData(word))
    assert rep["summary"]["final"] == list(expected)
    assert rep["regions"] == list(plan.region_ids)


def test_a_paired_plan_watches_in_the_paired_regions(tmp_path: Path) -> None:
    plan = bf.examples.plan("fig4")
    word = plan.word("d a b")  # a then b: one positive crossing of the pair
    assert [str(o) for o in word] == ["d", "a"]
    watcher = Watcher(plan, Batches([_events(plan, word)]), Store(None))
    watcher.run(poll=0.0)
    assert watcher.snapshot().possible == RegionFilter(plan.graph).run(word).final.ids
    assert len(watcher.snapshot().regions) == len(plan.decomposition.regions) == 3


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_report_inputs_of_a_paired_plan_are_paired_as_the_plan_pairs(
        tmp_path_factory: pytest.TempPathFactory, seed: int) -> None:
    plan = bf.examples.plan("fig4")
    raw = simulate(plan.beams_decomposition, 12, seed=seed).word
    try:
        word = plan.word(raw, bounce=True)
    except PairingError:  # a path through a pair's thin strip onto another beam's end
        assume(False)
    folder = tmp_path_factory.mktemp("r")
    log = folder / "log.jsonl"
    log.write_text("".join(format_event(event_from_observation(o, plan.alphabet)) + "\n"
                           for o in raw))
    data = log_input(log, plan, bounce=True)
    assert data.word == word == plan.word_from_log(log, bounce=True)
    assert [e["observation"] for e in data.events] == [str(o) for o in word]
    text = " ".join(str(o) for o in raw)
    assert word_input(text, plan, bounce=True).word == word
    # a state file holds the watcher's events, over the plan's graph already: read as it is
    state = folder / "s.sqlite"
    watcher = Watcher(plan, Batches([_events(plan, word)]), Store(state))
    watcher.run(poll=0.0)
    watcher.store.close()
    assert log_input(state, plan).word == word
    assert build_report(plan, log_input(log, plan, bounce=True))["summary"]["final"] == list(
        RegionFilter(plan.graph).run(word).final.ids)


def test_a_half_crossing_is_refused_unless_bounce() -> None:
    plan = bf.examples.plan("fig4")
    with pytest.raises(PairingError, match="half crossing"):
        word_input("a a", plan)
    assert word_input("a a", plan, bounce=True).word == ()
