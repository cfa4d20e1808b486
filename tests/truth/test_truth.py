"""The oracle itself: known arrangements, Euler's formula, and agreement with a raster flood fill.

Expected counts come from the plans' construction (k vertical and m horizontal wall-to-wall
beams cut a room into (k+1)(m+1) cells), never from the code under test.
"""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from truth.arrangement import InvalidPlan, arrange
from truth.plan import ExactBeam, ExactPlan
from truth.raster import raster_regions

Q = Fraction
ROOM = ((Q(0), Q(0)), (Q(10), Q(0)), (Q(10), Q(10)), (Q(0), Q(10)))
SQUARE = ("o1", ((Q(4), Q(4)), (Q(6), Q(4)), (Q(6), Q(6)), (Q(4), Q(6))))


def beam(name: str, p: tuple[float, float], q: tuple[float, float]) -> ExactBeam:
    return ExactBeam(name, (Q(p[0]), Q(p[1])), (Q(q[0]), Q(q[1])), name)


def test_an_annulus_cut_once_is_one_simply_connected_region() -> None:
    a = arrange(ExactPlan(ROOM, (SQUARE,), (beam("a", (6, 6), (10, 2.5)),)))
    assert a.n_regions == 1 and a.faces[0].encloses == () and a.faces[0].holes == 0
    assert a.faces[0].twice_area == 2 * 96


def test_an_uncut_annulus_encloses_its_obstacle() -> None:
    a = arrange(ExactPlan(ROOM, (SQUARE,), (beam("a", (1, 1), (2, 2)),)))
    assert a.n_regions == 1 and a.faces[0].encloses == ("o1",)
    pieces = a.pieces["a"]
    assert len(pieces) == 1 and pieces[0].left == pieces[0].right == 0


def test_crossing_beams_and_a_t_junction() -> None:
    a = arrange(ExactPlan(ROOM, (), (beam("h", (0, 5), (10, 5)), beam("v", (5, 0), (5, 10)),
                                     beam("t", (0, 2), (5, 2)))))
    assert a.n_regions == 5
    assert [len(a.pieces[b]) for b in "hvt"] == [2, 3, 1]
    loc = a.locate((Q(1), Q(1)))
    assert loc.kind == "face" and a.locate((Q(5), Q(7))).kind == "beam"
    assert a.locate((Q(11), Q(1))).kind == "outside"


@pytest.mark.parametrize("beams,why", [
    ((beam("a", (1, 2), (8, 2)), beam("b", (4, 2), (9, 2))), "overlaps"),
    ((beam("a", (1, 5), (9, 5)),), "crosses"),
    ((beam("a", (5, 5), (5.5, 5.5)),), "inside"),
])
def test_invalid_plans_are_refused(beams: tuple[ExactBeam, ...], why: str) -> None:
    with pytest.raises(InvalidPlan, match=why):
        arrange(ExactPlan(ROOM, (SQUARE,), beams))


@st.composite
def grid_plans(draw: st.DrawFn) -> tuple[ExactPlan, int]:
    """k vertical and m horizontal wall-to-wall beams at least 1.5 apart, obstacles in some
    cells: a plan well separated at the raster's resolution, with (k+1)(m+1) regions."""
    xs = sorted(draw(st.sets(st.sampled_from([Q(v, 2) for v in range(3, 18, 3)]), max_size=3)))
    ys = sorted(draw(st.sets(st.sampled_from([Q(v, 2) for v in range(3, 18, 3)]), max_size=3)))
    beams = [ExactBeam(f"v{i}", (x, Q(0)), (x, Q(10)), f"v{i}") for i, x in enumerate(xs)]
    beams += [ExactBeam(f"h{i}", (Q(0), y), (Q(10), y), f"h{i}") for i, y in enumerate(ys)]
    obstacles = []
    for i, (cx, cy) in enumerate(draw(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)),
                                               max_size=3, unique=True))):
        x, y = Q(cx * 3) + Q(1, 4), Q(cy * 3) + Q(1, 4)  # a small square in a corner cell
        if any(abs(x - v) < 1 or abs(x + Q(1, 2) - v) < 1 for v in xs) or any(
                abs(y - v) < 1 or abs(y + Q(1, 2) - v) < 1 for v in ys):
            continue
        obstacles.append((f"o{i}", ((x, y), (x + Q(1, 2), y), (x + Q(1, 2), y + Q(1, 2)),
                                    (x, y + Q(1, 2)))))
    return ExactPlan(ROOM, tuple(obstacles), tuple(beams)), (len(xs) + 1) * (len(ys) + 1)


@settings(max_examples=15)
@given(grid_plans())
def test_the_arrangement_agrees_with_a_raster_flood_fill(case: tuple[ExactPlan, int]) -> None:
    plan, expected = case
    truth = arrange(plan)
    labels, centres, count = raster_regions(plan, cells=100)
    assert truth.n_regions == count == expected
    faces: dict[int, int] = {}
    for label in range(1, count + 1):
        cells = centres[labels == label]
        picks = cells[:: max(1, len(cells) // 12)]
        found = {truth.locate((Q(x), Q(y))).face for x, y in picks.tolist()}
        assert len(found) == 1 and -1 not in found  # one component, one true region
        faces[label] = found.pop()
    assert len(set(faces.values())) == count  # and different components, different regions
