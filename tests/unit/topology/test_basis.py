"""The docs/homotopy-basis.md basis: anchors, the rays' crossing words, and the angle-sum winding
numbers."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import beamfilter as bf
from beamfilter.environment import Environment, Obstacle
from beamfilter.errors import InvalidEnvironmentError
from beamfilter.geometry.decomposition import decompose
from beamfilter.topology.basis import (
    HomotopyBasis,
    crossing_word,
    ray_crossings,
    true_class,
    winding_by_angles,
)
from beamfilter.topology.freegroup import FreeWord, abelianize

BOX = ((0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0))


def square(cx: float, cy: float, r: float = 1.0) -> tuple[tuple[float, float], ...]:
    return ((cx - r, cy - r), (cx + r, cy - r), (cx + r, cy + r), (cx - r, cy + r))


def W(text: str) -> FreeWord:
    return FreeWord.parse(text)


# --- anchors ------------------------------------------------------------------------------------


def test_anchor_is_topmost_vertex_with_ties_to_smallest_x() -> None:
    env = Environment(boundary=BOX, obstacles=(
        Obstacle("o1", ((2, 2), (6, 2), (6, 5), (3, 5))),    # top edge y=5: smallest x is 3
        Obstacle("o2", ((10, 2), (12, 2), (11, 7), (10.5, 3))),
    ))
    basis = HomotopyBasis.of(env)
    assert basis.generators == ("o1", "o2")
    assert basis.anchors == {"o1": (3.0, 5.0), "o2": (11.0, 7.0)}
    assert basis.to_json() == {"o1": [3.0, 5.0], "o2": [11.0, 7.0]}


def test_explicit_anchor_wins_and_file_order_is_kept() -> None:
    env = Environment(boundary=BOX, obstacles=(
        Obstacle("z", square(15, 5)),
        Obstacle("a", square(5, 5), anchor=(4.5, 5.2)),
    ))
    basis = HomotopyBasis.of(env)
    assert basis.generators == ("z", "a")
    assert basis.anchor("a") == (4.5, 5.2)
    assert list(basis.to_json()) == ["z", "a"]


def test_same_x_anchors_are_refused_with_a_hint() -> None:
    env = Environment(boundary=BOX, obstacles=(
        Obstacle("o1", square(5, 15)), Obstacle("o2", square(5, 5))))
    with pytest.raises(InvalidEnvironmentError) as err:
        HomotopyBasis.of(env)
    assert err.value.feature_id == "o2"
    assert "anchor" in str(err.value) and "same x" in str(err.value)
    fixed = replace(env, obstacles=(env.obstacles[0],
                                    replace(env.obstacles[1], anchor=(5.5, 5.0))))
    assert HomotopyBasis.of(fixed).anchor("o2") == (5.5, 5.0)


def test_of_accepts_decomposition_and_basis_is_a_value() -> None:
    env = bf.examples.plan("fig1").environment
    a, b = HomotopyBasis.of(env), HomotopyBasis.of(decompose(env))
    assert a == b and hash(a) == hash(b)
    assert a.anchors == {"o1": (3.0, 6.0), "o2": (9.0, 6.0)}


@pytest.mark.parametrize("name", bf.examples.names())
def test_every_example_has_a_basis_or_a_clear_error(name: str) -> None:
    env = bf.examples.plan(name).environment
    xs = [o.anchor_point[0] for o in env.obstacles]
    if len(set(xs)) == len(xs):
        assert HomotopyBasis.of(env).generators == tuple(o.id for o in env.obstacles)
    else:
        with pytest.raises(InvalidEnvironmentError, match="same x"):
            HomotopyBasis.of(env)


# --- crossing words -----------------------------------------------------------------------------

ONE = HomotopyBasis(("o",), {"o": (0.0, 0.0)})
TWO = HomotopyBasis(("o1", "o2"), {"o1": (0.0, 0.0), "o2": (4.0, 0.0)})


def test_orientation_counterclockwise_is_the_generator() -> None:
    ccw = [(1, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]
    assert crossing_word(ONE, ccw) == W("o")
    assert crossing_word(ONE, ccw[::-1]) == W("o^-1")
    # the part of the line below the anchor is not the ray
    assert crossing_word(ONE, [(1, -1), (-1, -1)]).is_identity


def test_order_along_the_path_within_one_segment() -> None:
    # a single westward segment above both anchors crosses o2's ray first
    assert crossing_word(TWO, [(5, 1), (-1, 1)]) == W("o2 o1")
    assert crossing_word(TWO, [(-1, 1), (5, 1)]) == W("o1^-1 o2^-1")


def test_commutator_of_fig19_shape() -> None:
    a = [(1, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]        # around o1
    b = [(5, -1), (5, 1), (3, 1), (3, -1), (5, -1)]          # around o2
    start = (2, -2)
    loop = [start, *a, start, *b, start, *a[::-1], start, *b[::-1], start]
    word = crossing_word(TWO, loop)
    assert word == W("o1 o2 o1^-1 o2^-1")
    assert abelianize(word, TWO.generators) == {"o1": 0, "o2": 0}
    assert winding_by_angles(TWO, loop) == {"o1": 0, "o2": 0}


@pytest.mark.parametrize("path, expected", [
    ([(-1, 1), (0, 1), (-1, 2)], ""),          # touch from the west and go back
    ([(1, 1), (0, 1), (1, 2)], ""),            # touch from the east and go back
    ([(1, 1), (0, 1), (-1, 2)], "o"),          # pass through a vertex on the ray, westwards
    ([(-1, 1), (0, 1), (1, 2)], "o^-1"),       # and eastwards
    ([(1, 1), (0, 1), (0, 3), (-1, 3)], "o"),  # run up the ray, then leave westwards
    ([(1, 1), (0, 1), (0, 3), (1, 3)], ""),    # run up the ray, then back east
    ([(0, 1), (0, 5)], ""),                    # along the ray
])
def test_vertices_on_a_ray_follow_the_half_open_convention(path: list, expected: str) -> None:
    assert crossing_word(ONE, path) == W(expected)


def test_ray_crossings_report_points_and_segments() -> None:
    crossings = ray_crossings(TWO, [(5, 1), (5, 3), (-1, 3)])
    assert [(c.generator, c.exponent, c.segment) for c in crossings] == [
        ("o2", 1, 1), ("o1", 1, 1)]
    assert crossings[0].point == (4.0, 3.0) and crossings[1].point == (0.0, 3.0)


def test_long_polylines_are_processed_in_blocks() -> None:
    # many turns around o1: more segments than one block holds
    turn = [(1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)]
    n = 9000
    loop = turn * n + [turn[0]]
    word = crossing_word(TWO, loop)
    assert word == W("o1") ** n
    assert winding_by_angles(TWO, loop) == {"o1": n, "o2": 0}


def test_true_class_closes_open_paths() -> None:
    assert true_class(ONE, [(1, -1), (1, 1), (-1, 1), (-1, -1)]) == W("o")
    assert true_class(ONE, [(1, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]) == W("o")


def test_winding_by_angles_refuses_a_loop_through_an_anchor() -> None:
    with pytest.raises(ValueError, match="anchor"):
        winding_by_angles(ONE, [(-1, 0), (1, 0), (1, 1)])
    with pytest.raises(ValueError, match="anchor"):
        winding_by_angles(ONE, [(0, 0), (1, 0), (1, 1)])


# --- properties ---------------------------------------------------------------------------------

coords = st.integers(-6, 6)
points = st.tuples(coords, coords)


def _avoids(loop: list[tuple[int, int]], anchors: list[tuple[float, float]]) -> bool:
    """No vertex or segment of ``loop`` passes through an anchor."""
    for (x0, y0), (x1, y1) in itertools.pairwise(loop):
        for ax, ay in anchors:
            cross = (x1 - x0) * (ay - y0) - (y1 - y0) * (ax - x0)
            if cross == 0 and min(x0, x1) <= ax <= max(x0, x1) \
                    and min(y0, y1) <= ay <= max(y0, y1):
                return False
    return True


@st.composite
def loops_and_bases(draw: st.DrawFn) -> tuple[HomotopyBasis, list[tuple[int, int]]]:
    xs = draw(st.lists(st.integers(-5, 5), min_size=1, max_size=4, unique=True))
    anchors = {f"o{k + 1}": (float(x), float(draw(st.integers(-5, 5))))
               for k, x in enumerate(xs)}
    basis = HomotopyBasis(tuple(anchors), anchors)
    loop = draw(st.lists(points, min_size=2, max_size=12))
    loop = [*loop, loop[0]]
    assume(_avoids(loop, list(anchors.values())))
    return basis, loop


@settings(max_examples=300, deadline=None)
@given(loops_and_bases())
def test_exponent_sums_are_the_angle_winding_numbers(case: tuple) -> None:
    # integer vertices land exactly on the rays often: this checks the half-open convention
    basis, loop = case
    word = crossing_word(basis, loop)
    assert abelianize(word, basis.generators) == winding_by_angles(basis, loop)


@settings(max_examples=200, deadline=None)
@given(loops_and_bases(), st.integers(0, 20), points)
def test_word_is_invariant_under_a_triangle_move(case: tuple, k: int,
                                                 apex: tuple[int, int]) -> None:
    """Replacing edge p→q by p→r→q sweeps the triangle pqr: if no anchor is in that closed
    triangle, the loop's class must not change (conjugation-exact, not just exponent sums)."""
    basis, loop = case
    i = k % (len(loop) - 1)
    p, q = loop[i], loop[i + 1]
    tri = [p, apex, q, p]

    def inside_or_on(a: tuple[float, float]) -> bool:
        def side(u: tuple, v: tuple) -> float:
            return (v[0] - u[0]) * (a[1] - u[1]) - (v[1] - u[1]) * (a[0] - u[0])
        s = [side(tri[j], tri[j + 1]) for j in range(3)]
        return all(v >= 0 for v in s) or all(v <= 0 for v in s)

    assume(not any(inside_or_on(a) for a in basis.anchors.values()))
    moved = [*loop[: i + 1], apex, *loop[i + 1:]]
    assert crossing_word(basis, moved) == crossing_word(basis, loop)


@settings(max_examples=100, deadline=None)
@given(loops_and_bases(), st.integers(0, 20))
def test_rotating_the_basepoint_conjugates(case: tuple, k: int) -> None:
    basis, loop = case
    i = k % (len(loop) - 1)
    rotated = [*loop[i:-1], *loop[: i + 1]]
    head = crossing_word(basis, loop[: i + 1])
    assert crossing_word(basis, rotated) == head.inverse() * crossing_word(basis, loop) * head


def test_winding_is_the_turning_count_of_a_circle() -> None:
    n = 7
    circle = [(4 + 3 * math.cos(2 * math.pi * t / 50), 0.5 + 3 * math.sin(2 * math.pi * t / 50))
              for t in range(50 * n + 1)]
    assert winding_by_angles(TWO, circle) == {"o1": 0, "o2": n}
    assert crossing_word(TWO, circle) == W("o2") ** n
