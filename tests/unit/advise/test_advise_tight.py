"""goal tight: greedy choice of K beams that cut the mean possible share of the floor."""

from __future__ import annotations

import numpy as np
import pytest

from beamfilter import examples
from beamfilter.advise import advise
from beamfilter.advise.tight import (
    _interval_array,
    _Scorer,
    ambiguity,
    candidates,
    crossing_codes,
    exhaustive,
    walks,
)
from beamfilter.environment import Environment
from beamfilter.geometry.decomposition import decompose
from beamfilter.simulate import polyline_crossings, simulate
from beamfilter.testing import random_environment


@pytest.mark.parametrize("seed", range(8))
def test_crossings_agree_with_the_simulator(seed: int) -> None:
    d = decompose(random_environment(seed, bounded=seed % 2 == 0))
    sim = simulate(d, 25, seed=seed)
    seg, forward, iv = crossing_codes(_interval_array(d), sim.path)
    truth = polyline_crossings(d, sim.path)
    assert [d.intervals[k].id for k in iv.tolist()] == [c.interval for c in truth]
    assert forward.tolist() == [c.forward for c in truth]
    assert np.all(np.diff(seg) >= 0)


def test_a_room_without_beams_is_all_possible() -> None:
    env = Environment(boundary=((0, 0), (4, 0), (4, 4), (0, 4)))
    paths = walks(decompose(env), 3, 6, 0)
    a = ambiguity(env, paths)
    assert a.share == pytest.approx(1.0) and a.n_regions == 1


def test_curve_goes_down_and_matches_the_plan_it_writes() -> None:
    env = examples.plan("insufficient").environment
    advice = advise(env, "tight", budget=2, walks=4, steps=10, candidates=30)
    shares = [row["share"] for row in advice.curve]
    assert len(advice.added) == 2 and len(shares) == 3
    assert shares[0] > shares[1] > shares[2]
    # scoring the written plan from scratch on the same walks gives the curve's last value
    paths = walks(decompose(env), 4, 10, 0)
    assert ambiguity(advice.environment, paths).share == pytest.approx(shares[-1])
    assert [b.id for b in advice.environment.beams][:2] == ["a", "b"]


def test_budget_zero_adds_nothing() -> None:
    advice = advise(examples.plan("fig1"), "tight", budget=0, walks=2,
                    steps=5, candidates=5)
    assert advice.added == () and len(advice.curve) == 1


def test_greedy_is_no_better_than_the_exhaustive_optimum() -> None:
    env = examples.plan("insufficient").environment
    paths = walks(decompose(env), 3, 8, 1)
    cands = candidates(env, limit=10, seed=1)
    scorer = _Scorer(env, cands, paths, ["x1", "x2"])
    combo, best = exhaustive(scorer, 2)
    advice = advise(env, "tight", budget=2, walks=3, steps=8, seed=1, candidates=10)
    assert len(combo) == 2
    assert best <= advice.curve[-1]["share"] + 1e-12


def test_candidates_are_free_and_mounted() -> None:
    env = examples.plan("fig1").environment
    cands = candidates(env, limit=None)
    free = env.free_space.buffer(1e-9)
    for c in cands[:80]:
        from shapely.geometry import LineString

        assert free.covers(LineString([c.p, c.q]))
        assert c.joins[0] != c.joins[1] or c.joins == ("wall", "wall")
