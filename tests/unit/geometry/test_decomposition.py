"""Regions, intervals and point location on the shipped examples (docs/environments.md)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
import shapely

import beamfilter as bf
from beamfilter.environment import Beam, Environment
from beamfilter.errors import LocationError
from beamfilter.geometry.decomposition import SAMPLE_CLEARANCE, Decomposition, decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph


def load(name: str) -> tuple[Decomposition, RegionGraph]:
    plan = bf.examples.plan(name)
    return plan.decomposition, plan.graph


def edges_between(g: RegionGraph, a: str, b: str) -> list[str]:
    ia, ib = g.decomposition.index_of(a), g.decomposition.index_of(b)
    return sorted(str(e.observation) for e in g.edges if e.source == ia and e.target == ib)


def test_fig7_two_crossing_beams_give_four_quadrants() -> None:
    d, g = load("fig7")
    assert len(d.regions) == 4
    quadrant = {(x, y): d.locate(x, y).id for x in (1, 5) for y in (1, 5)}
    # a is directed left to right along y = 3: crossing upwards is positive
    assert edges_between(g, quadrant[(1, 1)], quadrant[(1, 5)]) == ["a"]
    assert edges_between(g, quadrant[(1, 5)], quadrant[(1, 1)]) == ["a'"]
    # b is undirected: both ways observe b
    assert edges_between(g, quadrant[(1, 1)], quadrant[(5, 1)]) == ["b"]
    assert edges_between(g, quadrant[(5, 1)], quadrant[(1, 1)]) == ["b"]
    assert edges_between(g, quadrant[(1, 1)], quadrant[(5, 5)]) == []
    assert len(g.edges) == 8


def test_fig11_ring_has_three_regions_in_a_cycle() -> None:
    d, g = load("fig11")
    assert len(d.regions) == 3
    labels = Counter(str(e.observation) for e in g.edges)
    assert labels == {"a": 2, "b": 2, "c": 2}
    for r in range(3):
        assert len({e.target for e in g.edges if e.source == r}) == 2  # both other regions


def test_fig3b_has_eight_regions_with_a_dangling_self_loop() -> None:
    d, g = load("fig3b")
    assert len(d.regions) == 8
    loops = [e for e in g.edges if e.source == e.target]
    assert {str(e.observation) for e in loops} == {"e"}
    assert len(loops) == 2  # one per direction of the single interval of e
    # indistinguishable beams: two beams labelled b give b-edges between different pairs
    b_pairs = {frozenset((e.source, e.target)) for e in g.edges if e.observation.label == "b"}
    assert len(b_pairs) == 4
    # a1 is cut into five intervals by b1, d, b2 and c2
    a1 = [iv for iv in d.intervals if iv.beam == "a1"]
    assert len(a1) == 5


def test_fig1_six_undirected_beams_five_regions() -> None:
    d, g = load("fig1")
    assert len(d.regions) == 5
    assert {b.label for b in d.environment.beams} == set("abcdef")
    assert all(not e.observation.negative for e in g.edges)
    assert len(g.edges) == 12


def test_perfect_collection_is_one_simply_connected_region() -> None:
    d, g = load("perfect")
    assert len(d.regions) == 1
    assert d.regions[0].simply_connected and d.sufficient
    # every beam is a cut with the same region on both sides: self-loops a and a'
    assert all(e.source == e.target == 0 for e in g.edges)
    assert len(g.edges) == 2 * len(d.environment.beams)


def test_sufficient_tree_regions_are_simply_connected() -> None:
    d, _ = load("sufficient_tree")
    env = d.environment
    assert d.sufficient
    assert len(d.regions) == 1 + len(env.beams) - len(env.obstacles)


def test_insufficient_region_reports_the_enclosed_obstacle() -> None:
    d, _ = load("insufficient")
    enclosing = [r for r in d.regions if r.encloses]
    assert len(enclosing) == 1 and enclosing[0].encloses == ("o2",)
    assert not enclosing[0].simply_connected
    assert not d.sufficient
    # o1 also appears as a hole of its face polygon, but beam a cuts it open: not enclosed
    other = next(r for r in d.regions if not r.encloses)
    assert other.simply_connected


def test_unbounded_rays_regions_are_unbounded_and_ordered() -> None:
    d, _ = load("unbounded_rays")
    assert len(d.regions) == 3
    assert all(not r.bounded for r in d.regions)
    assert all(r.area == float("inf") for r in d.regions)
    assert [r.id for r in d.regions] == ["r1", "r2", "r3"]


def test_point_location_errors() -> None:
    d, _ = load("insufficient")
    with pytest.raises(LocationError, match="outside"):
        d.locate(20, 20)
    with pytest.raises(LocationError, match="obstacle 'o1'"):
        d.locate(3, 4)
    with pytest.raises(LocationError, match="on beam 'b'"):
        d.locate(6, 4)
    assert d.locate(1, 1).id == "r1"


def test_region_ids_follow_the_documented_order() -> None:
    d, _ = load("fig7")
    # lowest-leftmost vertex first: (0, 0) quadrant, then (0, 3), then (3, 0), then (3, 3)
    assert [d.locate(x, y).id for x, y in [(1, 1), (1, 5), (5, 1), (5, 5)]] == [
        "r1", "r2", "r3", "r4"]


def test_index_of_rejects_unknown_ids() -> None:
    d, _ = load("fig7")
    with pytest.raises(KeyError, match="r9"):
        d.index_of("r9")


def _box(side: float) -> tuple[tuple[float, float], ...]:
    return ((0.0, 0.0), (side, 0.0), (side, side), (0.0, side))


def test_beam_ending_just_short_of_another_keeps_its_interval() -> None:
    from beamfilter.environment import Beam, Environment, validate

    tol = validate(Environment(boundary=_box(4))).tolerance
    for gap in (0.5 * tol, 1.5 * tol, 3 * tol):  # snapped, and two dangling ends
        env = Environment(boundary=_box(4), beams=(
            Beam("a", (2, 0), (2, 2 - gap), label="a"), Beam("b", (0, 2), (4, 2), label="b")))
        d = decompose(env)
        g = region_graph(d)
        assert [iv.beam for iv in d.intervals].count("a") == 1, gap
        assert any(e.observation.label == "a" for e in g.edges), gap


def test_collinear_beams_meeting_end_to_end_leave_no_gap() -> None:
    from beamfilter.environment import Beam, Environment, Obstacle

    env = Environment(boundary=_box(10),
                      obstacles=(Obstacle("o", ((4, 4), (6, 4), (6, 6), (4, 6))),),
                      beams=(Beam("x", (6, 5), (8, 5), label="x"),
                             Beam("y", (8, 5), (10, 5), label="y")))
    d = decompose(env)
    assert [(r.simply_connected, r.encloses) for r in d.regions] == [(True, ())]
    assert {(iv.start, iv.end) for iv in d.intervals} == {((6, 5), (8, 5)), ((8, 5), (10, 5))}


def test_far_point_of_an_unbounded_plane_is_located() -> None:
    # issue 9: every point of the plane off the beams is in some region (no "too far out")
    d, _ = load("unbounded_rays")
    far = d.locate(1e6, 1e6)
    # going out diagonally from the plan's upper right crosses no ray of this plan
    xmin, ymin, xmax, ymax = d.environment.wall.bounds
    assert far.id == d.locate(xmax - 1e-3 * (xmax - xmin), ymax - 1e-3 * (ymax - ymin)).id


def _dense_plan(seed: int, n_beams: int = 120) -> Environment:
    """Random chords of a 10 x 10 room, crossing each other a lot: many thin triangles."""
    rng = np.random.default_rng(seed)
    beams = []
    for k in range(n_beams):
        p, q = rng.uniform(0.5, 9.5, size=(2, 2))
        beams.append(Beam(f"b{k}", (float(p[0]), float(p[1])), (float(q[0]), float(q[1])),
                          label=f"l{k % 7}", directed=k % 7 < 3))
    return Environment(boundary=_box(10), beams=tuple(beams))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sample_points_of_crowded_regions_keep_half_the_largest_disc(seed: int) -> None:
    # issue 11: the sample search is cheaper (centroid, triangle incentre, then a fitted largest
    # disc search); the promise is unchanged: at least the clearance, or half the radius of the
    # largest disc in the region where that is thinner — measured here against the beams
    # themselves and a fine largest-disc search of the region minus its beams
    env = _dense_plan(seed)
    d = decompose(env)
    want = SAMPLE_CLEARANCE * d.environment.diameter
    beams = shapely.linestrings([[b.p, b.q] for b in d.environment.beams])
    cuts = shapely.union_all(shapely.buffer(beams, want * 1e-4))
    walls = shapely.union_all([*beams, d.environment.wall.exterior])
    crowded = 0
    for r in d.regions:
        room = float(shapely.distance(shapely.points(r.sample), walls))
        assert room == pytest.approx(r.clearance, rel=1e-9), r.id
        assert d.locate(*r.sample).index == r.index
        if room >= want:
            continue
        crowded += 1
        free = r.polygon.difference(cuts)
        disc = max(float(shapely.length(shapely.maximum_inscribed_circle(part, want * 1e-4)))
                   for part in shapely.get_parts(free))
        assert room >= 0.5 * disc, (r.id, room, disc)
    assert crowded > 10  # the plan does test crowded regions


def test_interval_and_edge_arrays_agree_with_their_objects() -> None:
    d = decompose(_dense_plan(4, n_beams=25))
    g = region_graph(d)
    ivs = d.intervals
    assert len(ivs) == len(list(ivs)) and len(g.edges) == 2 * len(ivs)
    beams = d.environment.beams
    for k, iv in enumerate(ivs):
        assert ivs[k] == iv and ivs[k - len(ivs)] == iv
        assert (beams[int(ivs.beam_index[k])].id, tuple(ivs.start[k]), tuple(ivs.end[k]),
                int(ivs.right[k]), int(ivs.left[k])) == (iv.beam, iv.start, iv.end, iv.right,
                                                         iv.left)
        assert iv.id == f"{iv.beam}.{int(ivs.rank[k])}"
    assert ivs[2:5] == tuple(ivs)[2:5]
    with pytest.raises(IndexError):
        ivs[len(ivs)]
    for k, e in enumerate(g.edges):
        assert (int(g.src[k]), int(g.dst[k]), g.alphabet[int(g.obs[k])]) == (
            e.source, e.target, e.observation)
        iv = ivs[k // 2]
        assert e.interval == iv.id and e.forward == (k % 2 == 0)
        assert (e.source, e.target) == ((iv.right, iv.left) if e.forward else (iv.left, iv.right))
        assert e.observation.negative == (iv.directed and not e.forward)
