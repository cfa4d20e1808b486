"""The ground-truth simulator: its crossing reader on user polylines, its bulk walks, and its
pluggable region truth."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from beamfilter.errors import BeamfilterError, PathError
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.io.geojson import load_environment
from beamfilter.simulate import DecompositionRegions, polyline_crossings, simulate
from beamfilter.simulate_bodies import simulate_bodies
from truth.compare import truth_regions

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_vertex_on_a_beam_is_rejected_not_counted_twice() -> None:
    d = decompose(load_environment(EXAMPLES / "fig7.geojson"))  # b runs along x = 3
    with pytest.raises(PathError, match="vertex"):
        polyline_crossings(d, [(1, 1), (3, 1), (4, 1.5)])
    with pytest.raises(PathError, match="vertex"):
        polyline_crossings(d, [(1, 1), (3, 1), (1, 2)])


def test_crossings_are_read_in_order_with_their_direction() -> None:
    d = decompose(load_environment(EXAMPLES / "fig7.geojson"))
    # up across a (directed, positive upwards), right across b, down across a
    crossings = polyline_crossings(d, [(1, 1), (1, 5), (5, 5), (5, 1)])
    assert [str(c.observation) for c in crossings] == ["a", "b", "a'"]


# --- the bulk simulator (issue 11) and its pluggable region truth (issue 9) -------------------


class _Relabelled:
    """A region truth that renames the decomposition's regions by a permutation."""

    def __init__(self, d: Decomposition, perm: list[int]) -> None:
        self.inner = DecompositionRegions(d)
        self.perm = np.array(perm)

    def region_at(self, x: float, y: float) -> int:
        return int(self.perm[self.inner.region_at(x, y)])

    def sides(self, beams: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        right, left = self.inner.sides(beams, points)
        return self.perm[right], self.perm[left]


@pytest.fixture(scope="module")
def fig1() -> Decomposition:
    return decompose(load_environment(EXAMPLES / "fig1.geojson"))


def test_the_regions_come_from_the_truth_given(fig1: Decomposition) -> None:
    perm = list(range(len(fig1.regions)))[::-1]
    plain = simulate(fig1, 40, seed=3)
    renamed = simulate(fig1, 40, seed=3, truth=_Relabelled(fig1, perm))
    assert plain.path == renamed.path and plain.word == renamed.word
    assert renamed.region_indices == tuple(perm[r] for r in plain.region_indices)


def test_a_truth_that_contradicts_the_crossings_is_an_error(fig1: Decomposition) -> None:
    class Swapped(_Relabelled):
        def sides(self, beams: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            right, left = self.inner.sides(beams, points)
            return left, right

    with pytest.raises(BeamfilterError, match="inconsistent regions"):
        simulate(fig1, 40, seed=3, truth=Swapped(fig1, list(range(len(fig1.regions)))))


def test_the_exact_truth_gives_the_same_regions_on_a_long_walk(fig1: Decomposition) -> None:
    sim = simulate(fig1, 400, seed=11, truth=truth_regions(fig1))
    assert sim.regions == simulate(fig1, 400, seed=11).regions


@pytest.mark.parametrize("name,steps", [("fig1", 3000), ("fig3b", 2000), ("unbounded_rays", 1500),
                                        ("ambiguous_grid", 1500)])
def test_bulk_crossings_equal_the_exact_reader_on_long_walks(name: str, steps: int) -> None:
    d = decompose(load_environment(EXAMPLES / f"{name}.geojson"))
    sim = simulate(d, steps, seed=5)
    assert len(sim.path) == steps + 1
    # the exact one-segment-at-a-time reader refuses any path that leaves X or touches a node
    exact = polyline_crossings(d, sim.path)
    assert [(c.beam, c.interval, c.forward, c.observation) for c in exact] == [
        (c.beam, c.interval, c.forward, c.observation) for c in sim.crossings]
    assert tuple(c.observation for c in exact) == sim.word
    # every crossing goes between the two regions of its interval
    g = region_graph(d)
    assert g.is_walk(sim.region_indices, sim.word)


def test_walks_are_reproducible_and_closed_walks_come_home(fig1: Decomposition) -> None:
    assert simulate(fig1, 500, seed=2) == simulate(fig1, 500, seed=2)
    assert simulate(fig1, 500, seed=2).path != simulate(fig1, 500, seed=4).path
    loop = simulate(fig1, 300, seed=8, closed=True)
    assert loop.path[0] == loop.path[-1] and loop.regions[0] == loop.regions[-1]
    assert simulate(fig1, 0, seed=1).word == () and len(simulate(fig1, 1, seed=1).path) == 2


def test_a_plan_without_beams_gives_an_empty_word() -> None:
    d = decompose(load_environment(EXAMPLES / "landmarks4.geojson"))
    sim = simulate(d, 50, seed=1)
    assert sim.word == () and set(sim.regions) == {"r1"} and len(sim.path) == 51


def test_bodies_interleave_every_crossing_of_every_body_once(fig1: Decomposition) -> None:
    sim = simulate_bodies(fig1, 4, 200, seed=9)
    assert sorted(Counter(sim.movers).items()) == [
        (i, len(b.word)) for i, b in enumerate(sim.bodies) if b.word]
    position = [0] * 4
    for k, i in enumerate(sim.movers):
        body = sim.bodies[i]
        assert sim.word[k] == body.word[position[i]]
        position[i] += 1
        assert sim.assignments[k + 1][i] == body.regions[position[i]]
