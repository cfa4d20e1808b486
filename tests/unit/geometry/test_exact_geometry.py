"""Regression tests for issue 9: exact topology at vertices, shallow angles, near-coincident
features, sample-point clearance, id invariance and far points of the unbounded plane.

Expected region counts and areas come from the plans' own geometry (a cut of a rectangle by a
segment, an annulus cut once), never from the code under test.
"""

from __future__ import annotations

import math

import pytest

import beamfilter as bf
from beamfilter.environment import RESOLUTION, Beam, Environment, Obstacle, validate
from beamfilter.errors import InvalidEnvironmentError, LocationError
from beamfilter.geometry.decomposition import SAMPLE_CLEARANCE, decompose
from beamfilter.io.geojson import load_environment
from beamfilter.testing import random_environment, transformed

Point2 = tuple[float, float]


def box(w: float, h: float | None = None) -> tuple[Point2, ...]:
    h = w if h is None else h
    return ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))


SQUARE = Obstacle("o1", ((4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)))


def areas(env: Environment) -> list[float]:
    return sorted(round(r.area, 9) for r in decompose(env).regions)


# --- 1. a beam ending at a vertex is a node of the arrangement ----------------------------------

@pytest.mark.parametrize("y", [0.5, 2.5, 5.0, 6.0, 7.25, 9.9])
def test_beam_from_a_square_corner_to_the_wall_is_joined_at_the_corner(y: float) -> None:
    env = Environment(boundary=box(10), obstacles=(SQUARE,),
                      beams=(Beam("a", (6.0, 6.0), (10.0, y), label="a"),))
    d = decompose(env)
    # an annulus cut once: one simply connected region
    assert len(d.regions) == 1
    assert d.regions[0].simply_connected and d.sufficient
    assert math.isclose(d.regions[0].area, 96.0)


@pytest.mark.parametrize("y1,y2", [(1.0, 9.0), (4.0, 6.0), (8.5, 0.3)])
def test_two_corner_beams_make_a_perfect_collection(y1: float, y2: float) -> None:
    env = Environment(boundary=box(10), obstacles=(SQUARE,), beams=(
        Beam("a", (4.0, 4.0), (0.0, y1), label="a"), Beam("b", (6.0, 6.0), (10.0, y2), label="b")))
    d = decompose(env)
    assert len(d.regions) == 2
    assert d.sufficient and all(r.simply_connected for r in d.regions)
    assert math.isclose(sum(r.area for r in d.regions), 96.0)


def test_beams_from_a_triangle_apex_and_base_corner() -> None:
    tri = Obstacle("t", ((4.0, 4.0), (6.0, 4.0), (5.0, 6.0)))
    env = Environment(boundary=box(10), obstacles=(tri,), beams=(
        Beam("up", (5.0, 6.0), (3.0, 10.0), label="a"),
        Beam("down", (4.0, 4.0), (7.0, 0.0), label="b")))
    d = decompose(env)
    assert len(d.regions) == 2 and d.sufficient
    assert math.isclose(sum(r.area for r in d.regions), 98.0)


@pytest.mark.parametrize("end", [(0.0, 2.0), (7.0, 0.0), (0.0, 10.0), (10.0, 0.0)])
def test_beam_from_the_reflex_corner_of_an_l_shaped_room(end: Point2) -> None:
    room = ((0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (4.0, 4.0), (4.0, 10.0), (0.0, 10.0))
    env = Environment(boundary=room, beams=(Beam("a", (4.0, 4.0), end, label="a"),))
    d = decompose(env)
    assert len(d.regions) == 2
    # the cut is a segment from (4, 4): each side's area by the shoelace formula of its polygon
    assert math.isclose(sum(r.area for r in d.regions), 64.0)
    assert min(r.area for r in d.regions) > 1.0


def test_beam_to_a_wall_corner_leaves_no_sliver() -> None:
    env = Environment(boundary=box(10), beams=(Beam("a", (5.0, 0.0), (10.0, 10.0), label="a"),))
    assert areas(env) == [25.0, 75.0]


def test_beam_between_two_wall_corners_splits_the_room_in_halves() -> None:
    env = Environment(boundary=box(10), beams=(Beam("a", (0.0, 0.0), (10.0, 10.0), label="a"),))
    assert areas(env) == [50.0, 50.0]


# --- 2. shallow angles ---------------------------------------------------------------------------

@pytest.mark.parametrize("degrees", [0.5, 1.0, 5.0, 20.0])
def test_beam_from_a_room_corner_at_a_shallow_angle(degrees: float) -> None:
    rise = 10.0 * math.tan(math.radians(degrees))
    env = Environment(boundary=box(10), beams=(Beam("a", (0.0, 0.0), (10.0, rise), label="a"),))
    small = 0.5 * 10.0 * rise
    assert areas(env) == [round(small, 9), round(100.0 - small, 9)]


def test_diagonal_beam_along_a_corridor() -> None:
    env = Environment(boundary=box(20, 1), beams=(Beam("a", (0.0, 0.0), (20.0, 1.0), label="a"),))
    assert areas(env) == [10.0, 10.0]


@pytest.mark.parametrize("degrees", [0.5, 2.0, 20.0])
def test_beam_leaving_an_obstacle_edge_at_a_shallow_angle(degrees: float) -> None:
    rise = 5.0 * math.tan(math.radians(degrees))
    env = Environment(boundary=box(10), obstacles=(SQUARE,),
                      beams=(Beam("a", (5.0, 6.0), (10.0, 6.0 + rise), label="a"),))
    d = decompose(env)
    assert len(d.regions) == 1 and d.sufficient


def test_beam_meeting_a_wall_at_a_shallow_angle_far_from_corners() -> None:
    rise = 6.0 * math.tan(math.radians(0.5))
    env = Environment(boundary=box(10), beams=(Beam("a", (2.0, 0.0), (8.0, rise), label="a"),
                                               Beam("b", (8.0, rise), (8.0, 10.0), label="b")))
    # right of b and under a: the strip x > 8 and the thin triangle under a
    right = 2.0 * 10.0 + 0.5 * 6.0 * rise
    assert areas(env) == [round(right, 9), round(100.0 - right, 9)]


# --- 3. near-coincident features are refused, never swapped --------------------------------------

def _refused_naming_both(env: Environment, a: str, b: str) -> None:
    with pytest.raises(InvalidEnvironmentError) as info:
        validate(env)
    text = str(info.value)
    assert repr(a) in text and repr(b) in text, text


def test_parallel_beams_closer_than_the_snapping_tolerance_are_refused() -> None:
    env = Environment(boundary=box(10), beams=(
        Beam("a", (0.0, 5.0), (10.0, 5.0), label="a"),
        Beam("b", (0.0, 5.0 + 1e-7), (10.0, 5.0 + 1e-7), label="b")))
    _refused_naming_both(env, "a", "b")


def test_beams_crossing_at_a_tiny_slope_are_refused() -> None:
    env = Environment(boundary=box(10), beams=(
        Beam("a", (0.0, 5.0), (10.0, 5.0), label="a"),
        Beam("b", (0.0, 5.0 - 5e-6), (10.0, 5.0 + 5e-6), label="b")))
    _refused_naming_both(env, "a", "b")


def test_parallel_beams_well_apart_keep_their_own_coordinates() -> None:
    env = Environment(boundary=box(10), beams=(
        Beam("a", (0.0, 5.0), (10.0, 5.0), label="a"),
        Beam("b", (0.0, 5.001), (10.0, 5.001), label="b")))
    resolved = validate(env)
    assert [(b.id, b.p, b.q) for b in resolved.beams] == [(b.id, b.p, b.q) for b in env.beams]
    assert areas(env) == [0.01, 49.99, 50.0]


def test_a_crossing_closer_than_the_resolution_to_a_third_beam_is_refused() -> None:
    off = 1e-11
    env = Environment(boundary=box(10), beams=(
        Beam("a", (0.0, 5.0), (10.0, 5.0), label="a"),
        Beam("b", (5.0, 0.0), (5.0, 10.0), label="b"),
        Beam("c", (1.0, 1.0 + off), (9.0, 9.0 + off), label="c")))
    with pytest.raises(InvalidEnvironmentError, match="'c'"):
        validate(env)


def test_three_beams_through_one_point_are_one_node() -> None:
    env = Environment(boundary=box(10), beams=(
        Beam("a", (0.0, 5.0), (10.0, 5.0), label="a"),
        Beam("b", (5.0, 0.0), (5.0, 10.0), label="b"),
        Beam("c", (0.0, 0.0), (10.0, 10.0), label="c")))
    d = decompose(env)
    assert len(d.regions) == 6
    assert min(r.area for r in d.regions) == pytest.approx(12.5)


def test_resolution_is_relative_to_the_plan() -> None:
    env = validate(Environment(boundary=box(10)))
    assert env.resolution == pytest.approx(RESOLUTION * math.hypot(10, 10))


# --- 4. sample points keep clear of every beam ----------------------------------------------------

def _beam_distance(env: Environment, pt: Point2) -> float:
    from shapely.geometry import LineString, Point
    return min(LineString([b.p, b.q]).distance(Point(pt)) for b in env.beams)


def _largest_disc(polygon: object) -> float:
    import shapely
    return float(shapely.length(shapely.maximum_inscribed_circle(polygon, 1e-9)))


def test_sample_points_keep_clear_of_beams_on_the_reported_plan() -> None:
    env = random_environment(205667, "general", bounded=False, max_obstacles=4, max_beams=7)
    d = decompose(env)
    want = SAMPLE_CLEARANCE * env.diameter
    for r in d.regions:
        assert d.locate(*r.sample).index == r.index
        # this plan has a genuine triangle region a few resolutions wide (three beams crossing
        # nearly at one point): there the promise is half the largest disc's radius
        room = want if not r.bounded else min(want, 0.5 * _largest_disc(r.polygon))
        assert _beam_distance(d.environment, r.sample) >= room, r.id
        assert r.clearance >= room and r.clearance == pytest.approx(
            _beam_distance(d.environment, r.sample)), r.id


def test_sample_point_of_a_corner_region_is_not_the_vertex() -> None:
    env = Environment(boundary=box(10), obstacles=(SQUARE,),
                      beams=(Beam("a", (6.0, 6.0), (10.0, 2.5), label="a"),))
    d = decompose(env)
    for r in d.regions:
        assert r.clearance >= SAMPLE_CLEARANCE * env.diameter
        assert d.locate(*r.sample).index == r.index


# --- 5. ids invariant under scaling and translation -----------------------------------------

@pytest.mark.parametrize("scale,shift", [(1e-3, (0.0, 0.0)), (1e3, (0.0, 0.0)),
                                         (1.0, (1e6, 1e6)), (1.0, (-1e6, 3e5))])
@pytest.mark.parametrize("name", ["fig3b", "fig1", "ambiguous_grid", "sufficient_tree"])
def test_region_ids_survive_scaling_and_translation(name: str, scale: float,
                                                    shift: tuple[float, float]) -> None:
    env = load_environment(bf.examples.path(name))
    d = decompose(env)
    moved = decompose(transformed(env, scale=scale, shift=shift))
    assert len(moved.regions) == len(d.regions)
    for r in d.regions:
        x, y = r.sample
        assert moved.locate(x * scale + shift[0], y * scale + shift[1]).id == r.id


# --- 7. far points of the unbounded plane --------------------------------------------------------

def test_far_points_of_an_unbounded_plane_are_located() -> None:
    d = bf.examples.plan("unbounded_rays").decomposition
    near = {d.locate(*r.sample).id for r in d.regions}
    assert near == {r.id for r in d.regions}
    for x, y in [(1e6, 1e6), (-1e9, 3.0), (0.5, -1e7), (1e12, -1e12)]:
        assert d.locate(x, y).id in near


def test_far_point_lies_between_the_rays_that_bound_it() -> None:
    # three rays from the origin at 90°, 210° and 330°: far out along each bisector (30°, 150°,
    # 270°), the region is the one containing the bisector's near point too
    rays = tuple(Beam(f"r{k}", (0.0, 0.0), (math.cos(math.radians(a)), math.sin(math.radians(a))),
                      label=f"r{k}", ray=True) for k, a in enumerate((90, 210, 330)))
    env = Environment(obstacles=(Obstacle("o", ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5),
                                                (-0.5, 0.5))),),
                      beams=tuple(Beam(b.id, (0.5 * b.q[0] / max(abs(b.q[0]), abs(b.q[1])),
                                               0.5 * b.q[1] / max(abs(b.q[0]), abs(b.q[1]))),
                                       (2 * b.q[0], 2 * b.q[1]), label=b.label, ray=True)
                                  for b in rays))
    d = decompose(env)
    assert len(d.regions) == 3
    for a in (30, 150, 270):
        ux, uy = math.cos(math.radians(a)), math.sin(math.radians(a))
        here = d.locate(2 * ux, 2 * uy).id
        for far in (1e3, 1e6, 1e10):
            assert d.locate(far * ux, far * uy).id == here
    with pytest.raises(LocationError, match="on beam 'r0'"):
        d.locate(0.0, 1e7)


# --- holes joined at a node ---------------------------------------------------------------

def test_a_hole_touching_the_outer_ring_at_a_node_is_not_enclosed() -> None:
    # found by the independent arrangement of tests/truth: o3 is joined by the inner piece b2.2
    # to a small triangle of beams whose corner touches r1's outer ring at a crossing, so no loop
    # in r1 goes around o3
    env = random_environment(180262, "general", bounded=True)
    r1 = decompose(env).regions[0]
    assert r1.encloses == ("o1", "o2")


def test_two_beams_from_one_point_of_an_obstacle_edge_leave_nothing_enclosed() -> None:
    # found by the independent arrangement: the wedge between the beams and the obstacle touch
    # at the beams' common end, so the rest of the room is simply connected
    room = ((0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (6.0, 6.0), (6.0, 10.0), (0.0, 10.0))
    sq = Obstacle("sq", ((1.5, 1.5), (3.0, 1.5), (3.0, 3.0), (1.5, 3.0)))
    env = Environment(boundary=room, obstacles=(sq,), beams=(
        Beam("s1", (1.575, 1.5), (10.0, 1.3529), label="a"),
        Beam("s2", (1.575, 1.5), (10.0, 1.2058), label="b")))
    d = decompose(env)
    assert len(d.regions) == 2 and d.sufficient
    assert all(r.hole_count == 0 for r in d.regions)
    wedge = 0.5 * abs((10.0 - 1.575) * (1.2058 - 1.5) - (1.3529 - 1.5) * (10.0 - 1.575))
    assert min(r.area for r in d.regions) == pytest.approx(wedge)
