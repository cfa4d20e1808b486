"""The spirit of the paper's Figs. 9 and 10: four landmarks, a robot, the possible regions after
each crossing, with directed distinguishable beams (Fig. 9) and with pair-only labels (Fig. 10)."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from shapely.geometry import Point

from beamfilter import examples
from beamfilter.environment import Environment
from beamfilter.filters import PossibleSequences, RegionFilter
from beamfilter.landmarks import landmark_environment, landmark_word, simulate_robot
from beamfilter.observation import Word
from beamfilter.plan import Plan


def shipped(name: str) -> tuple[Environment, Plan, Word, list[dict[str, Any]]]:
    plan = examples.plan(name)
    log = examples.path(f"{name}_robot.jsonl")
    word = plan.raw_word_from_log(log)
    extras = [json.loads(line) for line in log.read_text().splitlines()
              if line.strip() and not line.startswith("#")]
    return plan.environment, plan, word, extras


def test_shipped_environments_are_what_the_generator_makes() -> None:
    points = examples.plan("landmarks4").environment
    for name, mode in (("fig9", "left-right"), ("fig10", "pairs")):
        made = landmark_environment(points, mode)  # type: ignore[arg-type]
        ship = examples.plan(name).environment
        assert [(b.id, b.label, b.directed) for b in made.beams] == [
            (b.id, b.label, b.directed) for b in ship.beams]
        for a, b in zip(made.beams, ship.beams, strict=True):
            assert math.dist(a.p, b.p) < 1e-6 and math.dist(a.q, b.q) < 1e-6


def test_shipped_logs_cross_the_beams_they_name() -> None:
    for name in ("fig9", "fig10"):
        env, _, word, extras = shipped(name)
        assert len(word) == len(extras) >= 5
        for obs, ev in zip(word, extras, strict=True):
            pt = Point(ev["x"], ev["y"])
            near = [b for b in env.beams if b.segment.distance(pt) < 1e-3]
            assert near and all(b.label == obs.label for b in near)


def test_fig9_directed_distinguishable_beams_localise_the_robot() -> None:
    _, plan, word, extras = shipped("fig9")
    truth = [ev["region"] for ev in extras]
    d, g = plan.decomposition, plan.graph
    run = RegionFilter(g).run(word)
    assert run.consistent and len(run.states[0]) == len(d.regions) == 11
    for state, region in zip(run.states[1:], truth, strict=True):
        assert region in state.ids
    # after two crossings the robot's region is known, and stays known
    assert all(state.ids == (region,) for state, region in
               zip(run.states[2:], truth[1:], strict=True))
    h = PossibleSequences(g, word)
    assert h.count() >= 1 and all(len(layer) <= 2 for layer in h.layers[1:])


def test_fig10_pair_labels_keep_more_regions_but_contain_fig9() -> None:
    _, plan9, word9, _ = shipped("fig9")
    _, plan10, word10, extras = shipped("fig10")
    d9, d10 = plan9.decomposition, plan10.decomposition
    # same rays, so the same regions; only what the camera reports differs
    assert [r.polygon.equals_exact(s.polygon, 1e-9) for r, s in
            zip(d9.regions, d10.regions, strict=True)] == [True] * len(d9.regions)
    assert [o.label for o in word10] == ["".join(sorted(o.label)) for o in word9]
    run9 = RegionFilter(plan9.graph).run(word9)
    run10 = RegionFilter(plan10.graph).run(word10)
    truth = [ev["region"] for ev in extras]
    for state, region in zip(run10.states[1:], truth, strict=True):
        assert region in state.ids
    assert all(a <= b for a, b in zip(run9.states, run10.states, strict=True))
    assert any(len(b) > len(a) for a, b in zip(run9.states, run10.states, strict=True))
    assert len(run10.final) > 1 and len(run9.final) == 1


@pytest.mark.parametrize("seed", range(6))
def test_random_robots_directed_state_inside_undirected_state(seed: int) -> None:
    points = examples.plan("landmarks4").environment
    e9 = landmark_environment(points, "left-right")
    plan10 = Plan(landmark_environment(points, "pairs"))
    d10 = plan10.decomposition
    robot = simulate_robot(e9, "left-right", steps=6, seed=seed)
    word10 = [e.observation for e in landmark_word(d10.environment, robot.path, "pairs")]
    run9 = RegionFilter(Plan(e9).graph).run(robot.word)
    run10 = RegionFilter(plan10.graph).run(word10)
    for s9, s10, region in zip(run9.states, run10.states, robot.regions, strict=True):
        assert region in s9.ids and s9 <= s10
