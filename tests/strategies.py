"""Shared hypothesis strategies: random valid environments (see beamfilter.testing).

Import as ``from strategies import environments`` (tests/conftest.py puts this folder on the path).
Environments are drawn from a seed, so hypothesis shrinks towards small seeds rather than small
geometry; the seed is shown in every failure report and reproduces the case exactly.
"""

from __future__ import annotations

import math
from fractions import Fraction

from hypothesis import strategies as st

from beamfilter.environment import Environment
from beamfilter.testing import EnvironmentKind, random_environment
from truth.plan import ExactBeam, ExactPlan, Transform, first_hit

__all__ = [
    "TRANSFORMS",
    "ddd_environments",
    "environments",
    "near_pairs",
    "seeds",
    "shallow_plans",
    "sufficient_ddd_environments",
    "undirected_environments",
    "vertex_plans",
]

seeds = st.integers(min_value=0, max_value=2**31 - 1)


def environments(kind: EnvironmentKind = "general", bounded: bool | None = None,
                 max_obstacles: int = 4, max_beams: int = 7) -> st.SearchStrategy[Environment]:
    """Random valid environments of the given kind; bounded or not at random unless fixed."""
    bounds = st.booleans() if bounded is None else st.just(bounded)
    return st.builds(
        lambda seed, b: random_environment(seed, kind, bounded=b, max_obstacles=max_obstacles,
                                           max_beams=max_beams),
        seeds, bounds)


def ddd_environments(bounded: bool | None = None) -> st.SearchStrategy[Environment]:
    """Disjoint, distinguishable, directed beams (docs/environments.md: the paper's DDD case)."""
    return environments("ddd", bounded)


def sufficient_ddd_environments(bounded: bool | None = None) -> st.SearchStrategy[Environment]:
    """DDD beams with every region simply connected (the paper's sufficient collections)."""
    return environments("sufficient_ddd", bounded)


def undirected_environments(bounded: bool | None = None) -> st.SearchStrategy[Environment]:
    """Every beam undirected, labels shared at random (indistinguishable beams)."""
    return environments("undirected", bounded)


# --- exact plans for the geometry-truth families (issue 9): see tests/truth/ -----------------

Q2 = tuple[Fraction, Fraction]


def _q(x: float, y: float) -> Q2:
    return (Fraction(x), Fraction(y))


#: An L-shaped room (reflex corner at (6, 6)) and obstacles to choose from: a square, a triangle,
#: an L-shaped obstacle (reflex corner at (7, 2)) and a slanted quadrilateral.
L_ROOM = (_q(0, 0), _q(10, 0), _q(10, 6), _q(6, 6), _q(6, 10), _q(0, 10))
OBSTACLES = (
    ("sq", (_q(1.5, 1.5), _q(3, 1.5), _q(3, 3), _q(1.5, 3))),
    ("tri", (_q(2, 6), _q(4, 6.5), _q(2.5, 8.5))),
    ("ell", (_q(6, 1), _q(8.5, 1), _q(8.5, 4), _q(7.75, 4), _q(7.75, 2), _q(6, 2))),
    ("quad", (_q(3.5, 3.75), _q(5, 3.5), _q(5.25, 5), _q(3.75, 5.25))),
)


def _rings(wall: tuple[Q2, ...],
           obstacles: tuple[tuple[str, tuple[Q2, ...]], ...]) -> list[tuple[str, tuple[Q2, ...]]]:
    return [("boundary", wall), *obstacles]


def _on_ring(ring: tuple[Q2, ...], edge: int, t: Fraction) -> Q2:
    a, b = ring[edge % len(ring)], ring[(edge + 1) % len(ring)]
    return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))


@st.composite
def vertex_plans(draw: st.DrawFn) -> ExactPlan:
    """Beams from random wall and obstacle vertices (convex and reflex) to random points of the
    wall and of other obstacles, in the L-shaped room; invalid draws are left to the caller."""
    obstacles = tuple(draw(st.lists(st.sampled_from(OBSTACLES), min_size=1, max_size=3,
                                    unique_by=lambda o: o[0])))
    rings = _rings(L_ROOM, obstacles)
    beams = []
    for k in range(draw(st.integers(1, 3))):
        src = draw(st.sampled_from(rings))
        p = src[1][draw(st.integers(0, len(src[1]) - 1))]
        dst = draw(st.sampled_from([r for r in rings if r[0] != src[0]] or rings))
        edge = draw(st.integers(0, len(dst[1]) - 1))
        t = Fraction(draw(st.integers(1, 999)), 1000)
        beams.append(ExactBeam(f"b{k + 1}", p, _on_ring(dst[1], edge, t), f"l{k + 1}",
                               draw(st.booleans())))
    return ExactPlan(L_ROOM, obstacles, tuple(beams))


@st.composite
def shallow_plans(draw: st.DrawFn) -> ExactPlan:
    """A beam leaving a wall or obstacle edge at a random shallow angle (0.5° to 30°) and ending
    exactly where it first meets the wall or an obstacle; sometimes a second one crossing it."""
    obstacles = tuple(draw(st.lists(st.sampled_from(OBSTACLES), max_size=2,
                                    unique_by=lambda o: o[0])))
    rings = _rings(L_ROOM, obstacles)
    beams = []
    for k in range(draw(st.integers(1, 2))):
        _, ring = draw(st.sampled_from(rings))
        edge = draw(st.integers(0, len(ring) - 1))
        p = _on_ring(ring, edge, Fraction(draw(st.integers(50, 950)), 1000))
        a, b = ring[edge], ring[(edge + 1) % len(ring)]
        angle = math.radians(draw(st.floats(0.5, 30.0)))
        along = (float(b[0] - a[0]), float(b[1] - a[1]))
        n = math.hypot(*along)
        ux, uy = along[0] / n, along[1] / n
        # into the free space: left of the wall's (counterclockwise) edges, right of obstacles'
        side = 1.0 if ring is L_ROOM else -1.0
        if draw(st.booleans()):  # leave towards the edge's start instead of its end
            ux, uy, side = -ux, -uy, -side
        direction = (ux * math.cos(angle) - side * uy * math.sin(angle),
                     uy * math.cos(angle) + side * ux * math.sin(angle))
        q = first_hit(p, (Fraction(direction[0]), Fraction(direction[1])),
                      [r for _, r in rings])
        if q is None:
            continue
        beams.append(ExactBeam(f"s{k + 1}", p, q, f"l{k + 1}", draw(st.booleans())))
    return ExactPlan(L_ROOM, obstacles, tuple(beams))


@st.composite
def near_pairs(draw: st.DrawFn) -> tuple[ExactPlan, int]:
    """Two wall-to-wall beams in a 10 m room at a gap of 10^-k m (k = 1…12): parallel, crossing
    at a slope of 10^-k, or ending 10^-k apart on the same wall; returns the plan and k."""
    k = draw(st.integers(1, 12))
    gap = Fraction(1, 10**k)
    y = Fraction(draw(st.integers(2000, 8000)), 1000)
    room = (_q(0, 0), _q(10, 0), _q(10, 10), _q(0, 10))
    kind = draw(st.sampled_from(["parallel", "crossing", "fan"]))
    if kind == "parallel":
        x0, x1 = Fraction(0), Fraction(10)
        pair = ((x0, y), (x1, y)), ((x0, y + gap), (x1, y + gap))
    elif kind == "crossing":  # slope 10^-k: the two meet in the middle of the room
        pair = ((Fraction(0), y - 5 * gap), (Fraction(10), y + 5 * gap)), (
            (Fraction(0), y + 5 * gap), (Fraction(10), y - 5 * gap))
    else:  # from one wall point to two wall points 10^-k apart
        pair = ((Fraction(0), y), (Fraction(10), Fraction(5))), (
            (Fraction(0), y), (Fraction(10), Fraction(5) + gap))
    beams = tuple(ExactBeam(f"n{j + 1}", p, q, f"l{j + 1}", True) for j, (p, q) in
                  enumerate(pair))
    return ExactPlan(room, (), beams), k


#: The plan itself, and the same plan in millimetres, in kilometres and a thousand km away.
TRANSFORMS = (
    Transform(),
    Transform(scale=Fraction(1000)),
    Transform(scale=Fraction(1, 1000)),
    Transform(shift=(Fraction(10**6), Fraction(-(10**6)))),
)
