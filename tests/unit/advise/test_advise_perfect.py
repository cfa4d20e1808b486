"""goal perfect: one disjoint directed outer beam per obstacle, least total length."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from shapely.geometry import LineString

from beamfilter import examples
from beamfilter.advise import GoalImpossibleError, advise
from beamfilter.advise.perfect import _search
from beamfilter.environment import Environment, Obstacle
from beamfilter.geometry.decomposition import decompose
from beamfilter.plan import Plan
from beamfilter.simulate import simulate
from beamfilter.topology import HomotopyBasis, homotopy_classes, is_perfect, true_class


def test_fig1_gets_a_perfect_collection_of_least_length() -> None:
    env = examples.plan("fig1").environment
    advice = advise(env, "perfect")
    # o1 = [3, 5] x [2, 6] and o2 = [9, 11] x [2, 6] in a 14 x 8 room: 2 is the least distance
    # from either to the wall
    assert [a.length for a in advice.added] == pytest.approx([2.0, 2.0])
    assert advice.removed == ("a", "b", "c", "d", "e", "f")
    assert advice.achieved == "perfect" and advice.exact
    assert is_perfect(advice.environment)
    for a in advice.added:  # p on the obstacle, q on the wall
        assert a.joins[1] == "wall" and a.beam.directed


def test_fig3b_gets_one_beam_and_loops_read_right() -> None:
    advice = advise(examples.plan("fig3b"), "perfect")
    assert len(advice.added) == 1 and advice.added[0].length == pytest.approx(1.0)
    g = Plan(advice.environment).graph
    basis = HomotopyBasis.of(g.decomposition.environment)
    for seed in range(5):
        sim = simulate(g.decomposition, 12, seed=seed, closed=True)
        result = homotopy_classes(g, sim.word, sim.path[0], method="perfect")
        assert list(result.classes) == [true_class(basis, sim.path)]


def test_already_perfect_plan_adds_nothing() -> None:
    advice = advise(examples.plan("perfect"), "perfect")
    assert advice.already_met and not advice.added and not advice.removed


def test_keep_keeps_the_existing_beams_and_says_sufficient() -> None:
    env = examples.plan("fig1").environment
    advice = advise(env, "perfect", keep=True)
    assert advice.removed == ()
    assert {b.id for b in advice.environment.beams} >= {"a", "b", "c", "d", "e", "f"}
    assert advice.achieved.startswith("sufficient") and "not perfect" in advice.achieved


def test_unbounded_plan_gets_rays() -> None:
    advice = advise(examples.plan("unbounded_rays"), "perfect")
    assert all(a.beam.ray for a in advice.added) and len(advice.added) == 2
    assert is_perfect(advice.environment)


def test_obstacle_that_cannot_see_the_wall_is_named() -> None:
    # o2 sits in the pocket of a U; a bar above the opening stops every straight way out
    u = Obstacle("o1", ((5, 5), (25, 5), (25, 20), (22, 20), (22, 8), (8, 8), (8, 20), (5, 20)))
    small = Obstacle("o2", ((14, 10), (16, 10), (16, 12), (14, 12)))
    bar = Obstacle("o3", ((2, 21), (28, 21), (28, 23), (2, 23)))
    env = Environment(boundary=((0, 0), (30, 0), (30, 30), (0, 30)), obstacles=(u, small, bar))
    with pytest.raises(GoalImpossibleError) as info:
        advise(env, "perfect")
    assert info.value.obstacle == "o2" and "outer wall" in str(info.value)
    # sufficiency needs no outer beam: o2 joins the U or the bar
    assert decompose(advise(env, "sufficient").environment).sufficient


@pytest.mark.parametrize("seed", range(6))
def test_search_matches_brute_force_over_the_candidates(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cands = []
    for _ in range(3):
        cs = []
        for _ in range(int(rng.integers(1, 4))):
            a = tuple(rng.uniform(0, 10, 2).tolist())
            b = tuple(rng.uniform(0, 10, 2).tolist())
            cs.append((a, b))
        cands.append(cs)
    choice, proved = _search(cands, set(), 1e-6)
    best = None
    for combo in itertools.product(*(range(len(c)) for c in cands)):
        segs = [LineString(cands[k][c]) for k, c in enumerate(combo)]
        if any(s.distance(t) <= 1e-6 for s, t in itertools.combinations(segs, 2)):
            continue
        total = sum(math.dist(*cands[k][c]) for k, c in enumerate(combo))
        if best is None or total < best:
            best = total
    if best is None:
        assert choice is None
    else:
        assert choice is not None and proved
        assert sum(math.dist(*cands[k][c]) for k, c in enumerate(choice)) == pytest.approx(best)


def test_counterclockwise_loop_crosses_each_new_beam_positively() -> None:
    from beamfilter.simulate import polyline_crossings

    advice = advise(examples.plan("fig1"), "perfect")
    d = decompose(advice.environment)
    # counterclockwise around o1 = [3, 5] x [2, 6], then around o2 = [9, 11] x [2, 6]
    for loop in ([(2, 1), (6, 1), (6, 7), (2, 7), (2, 1)],
                 [(8, 1), (12, 1), (12, 7), (8, 7), (8, 1)]):
        crossings = polyline_crossings(d, loop)
        assert len(crossings) == 1 and not crossings[0].observation.negative
