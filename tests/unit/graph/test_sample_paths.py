"""Sample paths: every edge of G embedded as a path crossing only its own beam (paper Sec. 5.3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import LineString

import beamfilter as bf
from beamfilter.environment import Beam, Environment, Obstacle
from beamfilter.errors import LocationError, PathError
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.geometry.region_paths import crossing_stub, region_path
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.graph.sample_paths import edge_paths, walk_path
from beamfilter.simulate import polyline_crossings, random_free_point
from strategies import environments, seeds

NAMES = sorted(bf.examples.names())


def _graph(env: Environment) -> tuple[Decomposition, RegionGraph]:
    d = decompose(env)
    return d, region_graph(d)


def _plan_graph(name: str) -> tuple[Decomposition, RegionGraph]:
    plan = bf.examples.plan(name)
    return plan.decomposition, plan.graph


def _regions_visited(d: Decomposition, path: tuple) -> set[int]:
    """Regions of every vertex and of two inner points of every segment (a crossing stub is
    crossed at its midpoint, so not the midpoints)."""
    pts = np.asarray(path, dtype=float)
    inner = [pts[:-1] + t * (pts[1:] - pts[:-1]) for t in (0.3, 0.7)]
    return set(d.locate_many(np.vstack([pts, *inner])).tolist())


def check_edge_paths(d: Decomposition, g: RegionGraph) -> None:
    paths = edge_paths(g)
    assert len(paths) == len(g.edges)
    for e, path in zip(g.edges, paths, strict=True):
        assert path[0] == d.regions[e.source].sample
        assert path[-1] == d.regions[e.target].sample
        crossings = polyline_crossings(d, path)  # also checks the path stays in X
        assert [(c.interval, c.forward, c.observation) for c in crossings] == [
            (e.interval, e.forward, e.observation)]
        iv = next(iv for iv in d.intervals if iv.id == e.interval)
        assert LineString([iv.start, iv.end]).distance(
            LineString([crossings[0].point, iv.midpoint])) < 1e-9
        assert _regions_visited(d, path) <= {e.source, e.target}


@pytest.mark.parametrize("name", NAMES)
def test_edge_paths_on_examples(name: str) -> None:
    d, g = _plan_graph(name)
    check_edge_paths(d, g)


@given(environments())
def test_edge_paths_on_random_environments(env: Environment) -> None:
    d, g = _graph(env)
    check_edge_paths(d, g)


@given(environments("sufficient_ddd"))
def test_edge_paths_on_random_sufficient_environments(env: Environment) -> None:
    d, g = _graph(env)
    check_edge_paths(d, g)


def test_edge_paths_are_cached_and_reverse_edges_reverse() -> None:
    _, g = _plan_graph("fig3b")
    paths = edge_paths(g)
    assert edge_paths(g) is paths
    for k in range(0, len(g.edges), 2):
        assert g.edges[k].interval == g.edges[k + 1].interval
        assert paths[k + 1] == paths[k][::-1]


def test_dangling_and_cut_beams_inside_a_region_are_avoided() -> None:
    # fig3b's beam e dangles inside r1; insufficient's beam a has r1 on both sides
    for name, beam in (("fig3b", "e"), ("insufficient", "a")):
        d = bf.examples.plan(name).decomposition
        iv = next(iv for iv in d.intervals if iv.beam == beam)
        assert iv.right == iv.left
        r = iv.right
        right, left = crossing_stub(d, iv)
        # from one side of the piece to the other without crossing it: around its free end
        path = region_path(d, r, right, left)
        assert polyline_crossings(d, path) == ()
        assert len(path) > 2


def check_region_paths(d: Decomposition, rng: np.random.Generator, n: int) -> None:
    for _ in range(n):
        a = random_free_point(d, rng)
        r = d.locate(*a).index
        for _ in range(50):
            b = random_free_point(d, rng)
            if d.locate(*b).index == r:
                break
        else:  # pragma: no cover - a tiny region
            continue
        path = region_path(d, r, a, b)
        assert path[0] == a and path[-1] == b
        assert polyline_crossings(d, path) == ()
        assert _regions_visited(d, path) == {r}


@pytest.mark.parametrize("name", NAMES)
def test_region_paths_on_examples(name: str) -> None:
    d = bf.examples.plan(name).decomposition
    check_region_paths(d, np.random.default_rng(len(name)), 15)


@given(environments(), seeds)
def test_region_paths_on_random_environments(env: Environment, seed: int) -> None:
    check_region_paths(decompose(env), np.random.default_rng(seed), 4)


def test_region_path_goes_around_an_obstacle_and_through_a_narrow_gap() -> None:
    # the obstacle leaves gaps 0.002 wide on the left and right only: the path must use one
    box = ((0, 0), (10, 0), (10, 10), (0, 10))
    env = Environment(boundary=box,
                      obstacles=(Obstacle("o1", ((0.002, 2), (9.998, 2), (9.998, 8),
                                                 (0.002, 8))),))
    d = decompose(env)
    path = region_path(d, 0, (5, 1), (5, 9))
    assert env.free_space.covers(LineString(path))
    xs = [p[0] for p in path]
    assert min(xs) < 0.002 or max(xs) > 9.998


def test_region_path_rejects_points_outside_the_region() -> None:
    d = bf.examples.plan("fig7").decomposition
    with pytest.raises(LocationError, match="r1"):
        region_path(d, 0, (1.5, 1.5), (4.5, 4.5))
    with pytest.raises(LocationError):
        region_path(d, 0, (1.5, 1.5), (3.0, 1.0))  # on beam b


@st.composite
def walks(draw: st.DrawFn) -> tuple[Decomposition, RegionGraph, list[int]]:
    env = draw(environments())
    d, g = _graph(env)
    if not g.edges:
        return d, g, []
    k = draw(st.integers(0, len(g.edges) - 1))
    walk = [k]
    for _ in range(draw(st.integers(0, 8))):
        out = [i for i, e in enumerate(g.edges) if e.source == g.edges[walk[-1]].target]
        walk.append(out[draw(st.integers(0, len(out) - 1))])
    return d, g, walk


@given(walks(), seeds)
def test_walk_path_spells_the_walk(case: tuple, seed: int) -> None:
    d, g, walk = case
    rng = np.random.default_rng(seed)
    if walk:
        first, last = g.edges[walk[0]].source, g.edges[walk[-1]].target
        start = _point_in(d, first, rng)
        end = _point_in(d, last, rng)
    else:
        start = random_free_point(d, rng)
        end = start
    path = walk_path(g, walk, start, end)
    assert path[0] == start and path[-1] == end
    crossings = polyline_crossings(d, path)
    assert [c.interval for c in crossings] == [g.edges[k].interval for k in walk]
    assert [c.observation for c in crossings] == [g.edges[k].observation for k in walk]
    assert walk_path(g, walk)[0] == d.regions[g.edges[walk[0]].source].sample if walk else True


def _point_in(d: Decomposition, region: int, rng: np.random.Generator) -> tuple[float, float]:
    for _ in range(200):
        p = random_free_point(d, rng)
        if d.locate(*p).index == region:
            return p
    return d.regions[region].sample


def test_walk_path_checks_that_edges_meet() -> None:
    _, g = _plan_graph("fig7")
    bad = next(k for k, e in enumerate(g.edges) if e.source != g.edges[0].target)
    with pytest.raises(PathError, match="starts in"):
        walk_path(g, [0, bad])
    assert walk_path(g, []) == ()
    with pytest.raises(PathError, match="different regions"):
        walk_path(g, [], (1.5, 1.5), (4.5, 4.5))


def test_unbounded_regions_get_paths_too() -> None:
    env = Environment(beams=(Beam("a", (0, 0), (0, 1), label="a", directed=True, ray=True),),
                      obstacles=(Obstacle("o1", ((-1, -2), (1, -2), (0, 0))),))
    d, g = _graph(env)
    check_edge_paths(d, g)
