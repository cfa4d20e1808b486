"""Exact plans: walls, obstacles and beams with rational coordinates, and their float renderings.

A test family draws an :class:`ExactPlan` whose incidences are exact by construction (a beam end
at ``p + t (q - p)`` of an obstacle edge lies on it in rationals), then hands the library its
float rendering, optionally scaled and translated. :func:`plan_from_environment` reads a float
environment drawn elsewhere (``beamfilter.testing``) and snaps each beam end that lies within a
tiny distance of a wall, an obstacle or another beam exactly onto it, as its author meant.
Only the model's data classes are used from the library, never its geometry.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from fractions import Fraction as Q

from beamfilter.environment import Beam, Environment, Obstacle

P = tuple[Q, Q]

__all__ = ["ExactBeam", "ExactPlan", "P", "Transform", "first_hit", "plan_from_environment"]


@dataclass(frozen=True)
class ExactBeam:
    id: str
    p: P
    q: P
    label: str
    directed: bool = False


@dataclass(frozen=True)
class Transform:
    """``x -> scale * x + shift``, applied exactly to rationals and then rounded to floats."""

    scale: Q = Q(1)
    shift: P = (Q(0), Q(0))

    def forward(self, pt: P) -> tuple[float, float]:
        return (float(self.scale * pt[0] + self.shift[0]),
                float(self.scale * pt[1] + self.shift[1]))

    def back(self, x: float, y: float) -> P:
        """The exact preimage of a float point of the transformed plan."""
        return ((Q(x) - self.shift[0]) / self.scale, (Q(y) - self.shift[1]) / self.scale)


IDENTITY = Transform()


@dataclass(frozen=True)
class ExactPlan:
    """A plan in rationals: ``wall`` is ``None`` for the unbounded plane."""

    wall: tuple[P, ...] | None
    obstacles: tuple[tuple[str, tuple[P, ...]], ...]
    beams: tuple[ExactBeam, ...]
    #: the far box of an unbounded plane, when fixed (rays end on it); default around everything
    box: tuple[P, ...] | None = None

    def points(self) -> list[P]:
        pts = list(self.wall or ())
        for _, ring in self.obstacles:
            pts += ring
        for b in self.beams:
            pts += [b.p, b.q]
        return pts or [(Q(0), Q(0))]

    def diameter(self) -> float:
        pts = self.points()
        xs, ys = [float(p[0]) for p in pts], [float(p[1]) for p in pts]
        return math.hypot(max(xs) - min(xs), max(ys) - min(ys)) or 1.0

    def far_box(self) -> tuple[P, ...]:
        """For the unbounded plane: a box far around everything (its faces reach infinity)."""
        if self.box is not None:
            return self.box
        pts = self.points()
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        m = Q(4) * max(max(xs) - min(xs), max(ys) - min(ys), Q(1))
        x0, y0, x1, y1 = min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m
        return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))

    def environment(self, transform: Transform = IDENTITY) -> Environment:
        """The float environment the library is given (not validated)."""
        f = transform.forward
        wall = None if self.wall is None else tuple(f(p) for p in self.wall)
        obstacles = tuple(Obstacle(oid, tuple(f(p) for p in ring)) for oid, ring in self.obstacles)
        beams = tuple(Beam(b.id, f(b.p), f(b.q), label=b.label, directed=b.directed)
                      for b in self.beams)
        return Environment(boundary=wall, obstacles=obstacles, beams=beams)


def _q(pt: Sequence[float]) -> P:
    return (Q(pt[0]), Q(pt[1]))


def _nearest_on(pt: P, a: P, b: P) -> P:
    dx, dy = b[0] - a[0], b[1] - a[1]
    t = ((pt[0] - a[0]) * dx + (pt[1] - a[1]) * dy) / (dx * dx + dy * dy)
    t = min(Q(1), max(Q(0), t))
    return (a[0] + t * dx, a[1] + t * dy)


def _snap(pt: P, segments: list[tuple[P, P]], limit: Q) -> P:
    best, best_d = pt, limit
    for a, b in segments:
        near = _nearest_on(pt, a, b)
        d = (near[0] - pt[0]) ** 2 + (near[1] - pt[1]) ** 2
        if d <= best_d:
            best, best_d = near, d
    return best


def _ray_end(p: P, through: P, segments: list[tuple[P, P]]) -> P | None:
    """Where the ray from ``p`` through ``through`` first meets a segment beyond ``p``."""
    r = (through[0] - p[0], through[1] - p[1])
    best: Q | None = None
    for a, b in segments:
        s = (b[0] - a[0], b[1] - a[1])
        den = r[0] * s[1] - r[1] * s[0]
        if den == 0:
            continue
        ca = (a[0] - p[0], a[1] - p[1])
        t = (ca[0] * s[1] - ca[1] * s[0]) / den
        u = (ca[0] * r[1] - ca[1] * r[0]) / den
        if t > 0 and 0 <= u <= 1 and (best is None or t < best):
            best = t
    if best is None:
        return None
    return (p[0] + best * r[0], p[1] + best * r[1])


def plan_from_environment(env: Environment, snap: float = 1e-7) -> ExactPlan:
    """The exact plan an environment's author meant (as given, before the library's validation).

    Beam ends within ``snap`` times the plan's diameter of a wall or obstacle edge, then of an
    earlier beam, are moved exactly onto the nearest point of it; rays are cut exactly where
    they first meet a wall or an obstacle (or the far box of an unbounded plane).
    """
    env = env.original if env.original is not None else env
    wall = None if env.boundary is None else tuple(_q(p) for p in env.boundary)
    obstacles = tuple((o.id, tuple(_q(p) for p in o.polygon)) for o in env.obstacles)
    rough = ExactPlan(wall, obstacles, tuple(
        ExactBeam(b.id, _q(b.p), _q(b.q), b.label, b.directed) for b in env.beams if not b.ray))
    limit = Q(snap * rough.diameter()) ** 2
    edges: list[tuple[P, P]] = []
    for ring in ([wall] if wall else []) + [r for _, r in obstacles]:
        edges += [(ring[i], ring[(i + 1) % len(ring)]) for i in range(len(ring))]
    stops = edges if wall else edges + [
        (box[i], box[(i + 1) % 4]) for box in [rough.far_box()] for i in range(4)]
    beams: list[ExactBeam] = []
    for b in env.beams:
        p = _snap(_q(b.p), edges, limit)
        q = _snap(_q(b.q), edges, limit)
        if b.ray:
            end = _ray_end(p, _q(b.q), stops)
            q = end if end is not None else q
        beams.append(ExactBeam(b.id, p, q, b.label, b.directed))
    for k, b in enumerate(beams):
        others = [(c.p, c.q) for j, c in enumerate(beams) if j != k]
        p = b.p if _snap(b.p, edges, limit) == b.p and _touches(b.p, edges) else _snap(
            b.p, others, limit)
        q = b.q if _snap(b.q, edges, limit) == b.q and _touches(b.q, edges) else _snap(
            b.q, others, limit)
        beams[k] = replace(b, p=p, q=q)
    return ExactPlan(wall, obstacles, tuple(beams), None if wall else rough.far_box())


def _touches(pt: P, edges: list[tuple[P, P]]) -> bool:
    return any(_nearest_on(pt, a, b) == pt for a, b in edges)


def first_hit(p: P, direction: P, rings: Sequence[Sequence[P]]) -> P | None:
    """Where the ray from ``p`` along ``direction`` first meets a ring's edge (beyond ``p``)."""
    edges = [(ring[i], ring[(i + 1) % len(ring)]) for ring in rings for i in range(len(ring))]
    return _ray_end(p, (p[0] + direction[0], p[1] + direction[1]), edges)
