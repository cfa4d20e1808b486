"""Properties of the placement advisor on random plans, against oracles of their own.

- sufficient: every obstacle ends up joined to the wall (an oracle from buffered shapely unions,
  not the advisor's components), one beam per enclosed component, and on small plans no longer in
  total than the best spanning tree over brute-force candidate segments;
- perfect: the plan passes the perfect method and the simulator's true class equals the word's;
- tight: the ambiguity curve never goes up, and matches a recount with the simulator's crossings.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point
from shapely.ops import substring

from beamfilter.advise import GoalImpossibleError, advise
from beamfilter.environment import Environment, validate
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.plan import Plan
from beamfilter.simulate import polyline_crossings, simulate
from beamfilter.topology import HomotopyBasis, homotopy_classes, is_perfect, true_class
from strategies import environments

FEW = max(settings.default.max_examples // 3, 5)


def oracle_groups(env: Environment) -> tuple[list[set[str]], set[str]]:
    """Obstacle groups not joined to the wall, and the obstacles that are: from the connected
    parts of the union of everything thickened by a hair."""
    env = validate(env)
    eps = 20 * env.tolerance
    wall = env.wall.exterior.buffer(eps)
    parts = shapely.get_parts(shapely.unary_union(
        [o.shape.buffer(eps) for o in env.obstacles] + [b.segment.buffer(eps) for b in env.beams]
        + [wall]))
    groups: list[set[str]] = []
    joined: set[str] = set()
    for part in parts:
        members = {o.id for o in env.obstacles if part.contains(o.shape.representative_point())}
        if part.intersects(env.wall.exterior):
            joined |= members
        elif members:
            groups.append(members)
    return groups, joined


@settings(max_examples=FEW)
@given(environments("ddd", max_obstacles=4, max_beams=4))
def test_sufficient_joins_every_obstacle_with_one_beam_per_component(env: Environment) -> None:
    groups, _ = oracle_groups(env)
    advice = advise(env, "sufficient")
    assert advice.achieved == "sufficient"
    after_groups, after_joined = oracle_groups(advice.environment)
    assert after_groups == [] and after_joined == {o.id for o in env.obstacles}
    assert all(r.simply_connected for r in decompose(advice.environment).regions)
    # one beam per enclosed component; fewer when a new beam crosses a beam of another one
    # (that crossing joins it too)
    crosses = any(a.beam.segment.crosses(b.segment) for a in advice.added
                  for b in validate(env).beams)
    assert len(advice.added) == len(groups) or (crosses and len(advice.added) < len(groups))
    assert advice.already_met == (not groups)


@settings(max_examples=FEW)
@given(environments("general", max_obstacles=4, max_beams=6))
def test_sufficient_never_claims_what_the_decomposition_denies(env: Environment) -> None:
    advice = advise(env, "sufficient")
    regions = decompose(advice.environment).regions
    assert (advice.achieved == "sufficient") == all(r.simply_connected for r in regions)


def _free(free: shapely.Geometry, obstacles: list[shapely.Geometry], p: tuple[float, float],
          q: tuple[float, float]) -> bool:
    seg = LineString([p, q])
    if seg.length < 1e-3 or not free.covers(seg):
        return False
    core = substring(seg, 0.03, 0.97, normalized=True)
    return all(core.distance(o) > 1e-4 for o in obstacles)


def _brute_weight(env: Environment, a: set[str], b: set[str]) -> float:
    """Shortest free segment between two groups ('wall' a member), from sampled boundary points
    to the nearest point of the other ring, and vertex to vertex."""
    rings = {o.id: o.shape.exterior for o in env.obstacles} | {"wall": env.wall.exterior}
    free = env.free_space.buffer(1e-7)
    shapes = [o.shape for o in env.obstacles]
    best = math.inf
    for ma, mb in itertools.product(a, b):
        ra, rb = rings[ma], rings[mb]
        for src, dst in ((ra, rb), (rb, ra)):
            coords = list(src.coords)
            pts = []
            for (x0, y0), (x1, y1) in itertools.pairwise(coords):
                pts += [(x0 + t * (x1 - x0), y0 + t * (y1 - y0)) for t in np.linspace(0, 1, 12)]
            for pt in pts:
                near = dst.interpolate(dst.project(Point(pt)))
                if _free(free, shapes, pt, (near.x, near.y)):
                    best = min(best, math.dist(pt, (near.x, near.y)))
            for v in list(dst.coords):
                for pt in coords:
                    if _free(free, shapes, pt, v):
                        best = min(best, math.dist(pt, v))
    return best


def _trees(n: int) -> list[list[tuple[int, int]]]:
    """Every spanning tree of the complete graph on ``n`` nodes (Prüfer sequences)."""
    if n == 1:
        return [[]]
    if n == 2:
        return [[(0, 1)]]
    out = []
    for seq in itertools.product(range(n), repeat=n - 2):
        degree = [1] * n
        for x in seq:
            degree[x] += 1
        edges = []
        for x in seq:
            leaf = min(i for i in range(n) if degree[i] == 1)
            edges.append((leaf, x))
            degree[leaf] -= 1
            degree[x] -= 1
        u, v = [i for i in range(n) if degree[i] == 1]
        edges.append((u, v))
        out.append(edges)
    return out


@settings(max_examples=FEW)
@given(environments("ddd", bounded=True, max_obstacles=4, max_beams=3))
def test_sufficient_is_no_longer_than_brute_force(env: Environment) -> None:
    env = validate(env)
    groups, joined = oracle_groups(env)
    assume(groups)
    nodes = [joined | {"wall"}, *groups]
    weight = {(i, j): _brute_weight(env, nodes[i], nodes[j])
              for i, j in itertools.combinations(range(len(nodes)), 2)}
    brute = min(sum(weight[min(e), max(e)] for e in tree) for tree in _trees(len(nodes)))
    advice = advise(env, "sufficient")
    assert len(advice.added) <= len(groups)
    # ends moved off a vertex add at most 2% of an edge each
    slack = 1e-6 if not advice.notes else 0.05 * env.diameter * len(advice.added)
    assert advice.total_length <= brute + slack


@settings(max_examples=FEW)
@given(environments("general", max_obstacles=3, max_beams=3), st.integers(0, 2**16))
def test_perfect_plans_read_the_true_class(env: Environment, seed: int) -> None:
    try:
        advice = advise(env, "perfect")
    except GoalImpossibleError:
        assume(False)
        return
    plan = validate(advice.environment)
    assert is_perfect(plan)
    beams = [b.segment for b in plan.beams]
    assert all(s.distance(t) > 0 for s, t in itertools.combinations(beams, 2))
    added = {a.beam.id for a in advice.added}
    for b in plan.beams:  # one end on an obstacle, the other on the wall
        ends = [b.p, b.q] if b.id in added else sorted(  # an existing beam may point inwards
            [b.p, b.q], key=lambda e: plan.wall.exterior.distance(Point(e)))[::-1]
        assert sum(o.shape.exterior.distance(Point(ends[0])) < 1e-6 for o in plan.obstacles) == 1
        assert plan.wall.exterior.distance(Point(ends[1])) < 1e-6
    g = Plan(plan).graph
    basis = HomotopyBasis.of(plan)
    sim = simulate(g.decomposition, 10, seed=seed, closed=True)
    result = homotopy_classes(g, sim.word, sim.path[0], method="perfect")
    assert list(result.classes) == [true_class(basis, sim.path)]


def _share_by_simulator(env: Environment, paths: list[tuple[tuple[float, float], ...]]) -> float:
    """Mean possible share on the walks, recounted with the simulator's crossings."""
    d = decompose(validate(env))
    f = RegionFilter(region_graph(d))
    box = d.environment.wall
    if not d.environment.bounded:
        geoms = [o.shape for o in d.environment.obstacles] + [
            LineString([iv.start, iv.end]) for iv in d.intervals]
        xmin, ymin, xmax, ymax = shapely.GeometryCollection(geoms).bounds
        pad = 0.25 * max(xmax - xmin, ymax - ymin, 1.0)
        box = shapely.box(xmin - pad, ymin - pad, xmax + pad, ymax + pad)
    areas = [r.polygon.intersection(box).area for r in d.regions]
    total = sum(areas)
    means = []
    for path in paths:
        shares, word = [], []
        for a, b in itertools.pairwise(path):
            word += [c.observation for c in polyline_crossings(d, [a, b])]
            state = f.run(word).states[-1]
            shares.append(sum(areas[i] for i in state.indices) / total)
        means.append(sum(shares) / len(shares))
    return sum(means) / len(means)


@settings(max_examples=max(FEW // 2, 3))
@given(environments("general", max_obstacles=2, max_beams=3), st.integers(0, 1000))
def test_tight_never_increases_ambiguity_as_k_grows(env: Environment, seed: int) -> None:
    env = validate(env)
    advice = advise(env, "tight", budget=2, walks=3, steps=8, seed=seed, candidates=12)
    shares = [row["share"] for row in advice.curve]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(shares))
    paths = [simulate(decompose(env), 8, seed=seed + k).path for k in range(3)]
    base = env.original if env.original is not None else env
    for k, row in enumerate(advice.curve):
        prefix = [a.beam for a in advice.added[:k]]
        plan = replace(base, beams=base.beams + tuple(prefix))
        assert _share_by_simulator(plan, paths) == pytest.approx(row["share"])
