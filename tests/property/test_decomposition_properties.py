"""Property tests of the decomposition and the region graph on random environments
(docs/environments.md, docs/simulate.md).
"""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from beamfilter.environment import Environment
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.simulate import polyline_crossings, simulate
from strategies import environments
from truth.compare import truth_regions


@given(environments(bounded=True))
def test_region_areas_sum_to_free_area(env: Environment) -> None:
    d = decompose(env)
    assert math.isclose(sum(r.area for r in d.regions), env.free_area, rel_tol=1e-9)


@given(environments())
def test_every_sample_point_locates_to_its_own_region(env: Environment) -> None:
    d = decompose(env)
    for r in d.regions:
        assert d.locate(*r.sample).index == r.index


@given(environments())
def test_each_interval_sides_locate_to_its_two_regions(env: Environment) -> None:
    d = decompose(env)
    for iv in d.intervals:
        (x0, y0), (x1, y1) = iv.start, iv.end
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        length = math.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        eps = min(1e-3, length / 10)
        assert d.locate(mx + eps * uy, my - eps * ux).index == iv.right
        assert d.locate(mx - eps * uy, my + eps * ux).index == iv.left


@given(environments(), st.integers(0, 10_000), st.booleans())
def test_simulated_region_sequence_is_a_walk_of_G_spelling_the_word(
        env: Environment, seed: int, closed: bool) -> None:
    d = decompose(env)
    g = region_graph(d)
    sim = simulate(d, 12, seed=seed, closed=closed, truth=truth_regions(d))
    assert len(sim.regions) == len(sim.word) + 1
    assert g.is_walk(sim.region_indices, sim.word)
    if closed:
        assert sim.path[0] == sim.path[-1]


@given(environments())
def test_graph_has_two_edges_per_interval_with_matching_observations(env: Environment) -> None:
    d = decompose(env)
    g = region_graph(d)
    assert len(g.edges) == 2 * len(d.intervals)
    for iv in d.intervals:
        fwd, back = [e for e in g.edges if e.interval == iv.id]
        assert (fwd.source, fwd.target) == (iv.right, iv.left)
        assert (back.source, back.target) == (iv.left, iv.right)
        assert fwd.observation.label == back.observation.label == iv.label
        assert back.observation.negative == iv.directed
        assert not fwd.observation.negative


@given(environments(), st.integers(0, 1000))
def test_simulation_is_reproducible(env: Environment, seed: int) -> None:
    d = decompose(env)
    assert simulate(d, 6, seed=seed) == simulate(d, 6, seed=seed)


@given(environments(), st.integers(0, 10_000))
def test_the_bulk_walk_reads_the_same_crossings_as_the_exact_reader(env: Environment,
                                                                   seed: int) -> None:
    d = decompose(env)
    sim = simulate(d, 40, seed=seed)
    # the one-segment-at-a-time reader refuses paths that leave X or touch a beam node
    exact = polyline_crossings(d, sim.path)
    assert [(c.interval, c.forward, c.observation) for c in exact] == [
        (c.interval, c.forward, c.observation) for c in sim.crossings]
