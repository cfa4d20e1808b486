"""An exact planar arrangement of a plan: the tests' independent ground truth for the regions.

Nothing here comes from ``beamfilter.geometry``: every coordinate is a :class:`fractions.Fraction`
(a float is an exact rational, so a plan drawn in floats is read without rounding), segments are
noded by exact intersection, faces are found by walking half-edges around vertices sorted by exact
angle comparisons, and their number is checked against Euler's formula. Written by hand because
no library in the project's stack computes arrangements in exact arithmetic (GEOS, the library
under test, rounds to doubles), and small plans keep the quadratic noding cheap.

Terms: a *face* is a connected open 2-cell of the plane minus every segment (walls, obstacle
edges, beams); the faces that lie in the free space ``X`` are the plan's *regions*; a *piece* is
a maximal part of one beam between nodes, with the faces to its right and left.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction as Q

from truth.plan import ExactBeam, ExactPlan, P

__all__ = ["Arrangement", "InvalidPlan", "Location", "Piece", "TruthFace", "arrange"]


class InvalidPlan(ValueError):
    """The plan breaks a rule of the model (a beam through an obstacle, overlapping beams, …)."""


def _sub(a: P, b: P) -> P:
    return (a[0] - b[0], a[1] - b[1])


def _cross(a: P, b: P) -> Q:
    return a[0] * b[1] - a[1] * b[0]


def _dot(a: P, b: P) -> Q:
    return a[0] * b[0] + a[1] * b[1]


def on_segment(pt: P, a: P, b: P) -> bool:
    """Whether ``pt`` lies on the closed segment ``a b`` (exactly)."""
    if _cross(_sub(b, a), _sub(pt, a)) != 0:
        return False
    return (min(a[0], b[0]) <= pt[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= pt[1] <= max(a[1], b[1]))


def inside_ring(pt: P, ring: Sequence[P]) -> bool:
    """Crossing-number test for a point known not to lie on the ring (spikes count twice)."""
    inside = False
    n = len(ring)
    x, y = pt
    for i in range(n):
        (x0, y0), (x1, y1) = ring[i], ring[(i + 1) % n]
        if (y0 > y) != (y1 > y):
            # x of the edge at height y, compared without dividing
            lhs = (x - x0) * (y1 - y0)
            rhs = (x1 - x0) * (y - y0)
            if (lhs < rhs) == (y1 > y0):
                inside = not inside
    return inside


def _twice_area(ring: Sequence[P]) -> Q:
    n = len(ring)
    return sum((_cross(ring[i], ring[(i + 1) % n]) for i in range(n)), Q(0))


def _angle_cmp(a: P, b: P) -> int:
    """Order directions counterclockwise from the positive x axis, exactly."""
    def half(d: P) -> int:
        return 0 if d[1] > 0 or (d[1] == 0 and d[0] > 0) else 1
    ha, hb = half(a), half(b)
    if ha != hb:
        return ha - hb
    c = _cross(a, b)
    return -1 if c > 0 else (1 if c < 0 else 0)


@dataclass(frozen=True)
class Piece:
    """A maximal piece of a beam between two nodes, ``start → end`` along the beam's ``p → q``."""

    beam: str
    start: P
    end: P
    right: int  # face index (into Arrangement.faces)
    left: int


@dataclass(frozen=True)
class TruthFace:
    """A face of the arrangement that lies in the free space."""

    index: int
    ring: tuple[P, ...]  # the outer boundary, counterclockwise (spikes of dangling beams kept)
    unbounded: bool  # touches the far box of an unbounded plane
    encloses: tuple[str, ...]  # obstacles in holes of this face (not joined to its outer ring)
    twice_area: Q
    holes: int = 0  # components inside the face that bound an area (obstacles, beam loops)


@dataclass(frozen=True)
class Location:
    """Where a point is: in a face, on a beam, on a wall/obstacle edge, in an obstacle, outside."""

    kind: str  # "face", "beam", "edge", "obstacle", "outside"
    face: int = -1
    feature: str = ""


@dataclass
class Arrangement:
    """The exact arrangement of one plan; build it with :func:`arrange`."""

    plan: ExactPlan
    faces: list[TruthFace] = field(default_factory=list)
    pieces: dict[str, list[Piece]] = field(default_factory=dict)
    segments: list[tuple[P, P, str, str]] = field(default_factory=list)  # a, b, kind, owner
    _cycles: list[tuple[tuple[P, ...], Q, tuple[Q, Q, Q, Q]]] = field(default_factory=list)
    _cycle_face: list[int] = field(default_factory=list)  # -1: not a region of X
    _cycle_obstacle: list[str] = field(default_factory=list)

    @property
    def n_regions(self) -> int:
        return len(self.faces)

    def locate(self, pt: P) -> Location:
        """The face containing ``pt``, or what it lies on or in."""
        for a, b, kind, owner in self.segments:
            if on_segment(pt, a, b):
                return Location("beam" if kind == "beam" else "edge", feature=owner)
        best = -1
        for k, (ring, area, box) in enumerate(self._cycles):
            if area <= 0 or not (box[0] < pt[0] < box[2] and box[1] < pt[1] < box[3]):
                continue
            if (best < 0 or area < self._cycles[best][1]) and inside_ring(pt, ring):
                best = k
        if best < 0:
            return Location("outside")
        if self._cycle_obstacle[best]:
            return Location("obstacle", feature=self._cycle_obstacle[best])
        face = self._cycle_face[best]
        if face < 0:
            return Location("outside")
        return Location("face", face=face)

    def on_far_box(self, pt: P) -> bool:
        """Whether ``pt`` lies on the far box standing in for infinity (unbounded plans)."""
        if self.plan.wall is not None:
            return False
        box = self.plan.far_box()
        return any(on_segment(pt, box[i], box[(i + 1) % 4]) for i in range(4))

    def piece_at(self, beam: str, pt: P) -> Piece | None:
        """The piece of ``beam`` whose closed extent contains ``pt`` (None if off the beam)."""
        for piece in self.pieces.get(beam, []):
            if on_segment(pt, piece.start, piece.end):
                return piece
        return None


def _intersections(a: P, b: P, c: P, d: P) -> tuple[list[tuple[Q, Q]], bool]:
    """Parameters ``(t, u)`` of the common points of ``a b`` and ``c d`` (ends and, for collinear
    overlaps, the overlap's ends), and whether they overlap along a piece of line."""
    r, s = _sub(b, a), _sub(d, c)
    den = _cross(r, s)
    ca = _sub(c, a)
    if den != 0:
        t = _cross(ca, s) / den
        u = _cross(ca, r) / den
        if 0 <= t <= 1 and 0 <= u <= 1:
            return [(t, u)], False
        return [], False
    if _cross(ca, r) != 0:
        return [], False
    rr, ss = _dot(r, r), _dot(s, s)
    t0, t1 = _dot(ca, r) / rr, _dot(_sub(d, a), r) / rr
    lo, hi = max(Q(0), min(t0, t1)), min(Q(1), max(t0, t1))
    if lo > hi:
        return [], False
    out = []
    for t in {lo, hi}:
        pt = (a[0] + t * r[0], a[1] + t * r[1])
        out.append((t, _dot(_sub(pt, c), s) / ss))
    return out, hi > lo


def _segments(plan: ExactPlan) -> list[tuple[P, P, str, str]]:
    out: list[tuple[P, P, str, str]] = []
    rings: list[tuple[str, str, Sequence[P]]] = []
    if plan.wall is not None:
        rings.append(("wall", "boundary", plan.wall))
    else:
        rings.append(("box", "box", plan.far_box()))
    rings += [("obstacle", oid, ring) for oid, ring in plan.obstacles]
    for kind, owner, ring in rings:
        for i in range(len(ring)):
            out.append((ring[i], ring[(i + 1) % len(ring)], kind, owner))
    out += [(b.p, b.q, "beam", b.id) for b in plan.beams]
    return out


def _check_beam(plan: ExactPlan, b: ExactBeam, segments: list[tuple[P, P, str, str]]) -> None:
    if b.p == b.q:
        raise InvalidPlan(f"beam {b.id!r} has zero length")
    for a, c, kind, owner in segments:
        if kind == "beam":
            continue
        hits, overlap = _intersections(b.p, b.q, a, c)
        if overlap:
            raise InvalidPlan(f"beam {b.id!r} runs along {owner!r}")
        if any(0 < t < 1 for t, _ in hits):
            raise InvalidPlan(f"beam {b.id!r} touches or crosses {owner!r} between its ends")
    mid = ((b.p[0] + b.q[0]) / 2, (b.p[1] + b.q[1]) / 2)
    if plan.wall is not None and not inside_ring(mid, plan.wall):
        raise InvalidPlan(f"beam {b.id!r} lies outside the wall")
    for oid, ring in plan.obstacles:
        if inside_ring(mid, ring):
            raise InvalidPlan(f"beam {b.id!r} lies inside obstacle {oid!r}")


def arrange(plan: ExactPlan) -> Arrangement:
    """Node every segment of the plan exactly and find its faces.

    Raises
    ------
    InvalidPlan
        For a beam that touches or crosses a wall or an obstacle between its ends, lies outside
        ``X``, overlaps another beam along a piece of line, or has zero length; for obstacles
        that touch each other or the wall.
    """
    segs = _segments(plan)
    for b in plan.beams:
        _check_beam(plan, b, segs)
    params: list[dict[P, Q]] = [{a: Q(0), b: Q(1)} for a, b, _, _ in segs]
    boxes = [(min(a[0], b[0]), min(a[1], b[1]), max(a[0], b[0]), max(a[1], b[1]))
             for a, b, _, _ in segs]
    for i in range(len(segs)):
        for j in range(i + 1, len(segs)):
            bi, bj = boxes[i], boxes[j]
            if bi[0] > bj[2] or bj[0] > bi[2] or bi[1] > bj[3] or bj[1] > bi[3]:
                continue
            (a, b, ki, oi), (c, d, kj, oj) = segs[i], segs[j]
            hits, overlap = _intersections(a, b, c, d)
            if not hits:
                continue
            if ki != "beam" and kj != "beam" and oi != oj:
                raise InvalidPlan(f"{oj!r} touches {oi!r}")
            if overlap:
                raise InvalidPlan(f"{oj!r} overlaps {oi!r} along a piece of line")
            for t, u in hits:
                pt = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
                params[i][pt] = t
                params[j][pt] = u
    edges: dict[frozenset[P], tuple[P, P, int]] = {}
    for k, ps in enumerate(params):
        along = sorted(ps, key=ps.__getitem__)
        for u, v in itertools.pairwise(along):
            edges.setdefault(frozenset((u, v)), (u, v, k))
    return _faces(plan, segs, list(edges.values()))


def _faces(plan: ExactPlan, segs: list[tuple[P, P, str, str]],
           edges: list[tuple[P, P, int]]) -> Arrangement:
    # half-edge 2e runs u -> v, 2e + 1 runs v -> u
    tail = [p for u, v, _ in edges for p in (u, v)]
    head = [p for u, v, _ in edges for p in (v, u)]
    out: dict[P, list[int]] = {}
    for h in range(len(tail)):
        out.setdefault(tail[h], []).append(h)
    position: dict[int, int] = {}
    for ps in out.values():
        ps.sort(key=functools.cmp_to_key(
            lambda g, h: _angle_cmp(_sub(head[g], tail[g]), _sub(head[h], tail[h]))))
        for i, h in enumerate(ps):
            position[h] = i
    cycle_of = [-1] * len(tail)
    cycles: list[list[int]] = []
    for h0 in range(len(tail)):
        if cycle_of[h0] >= 0:
            continue
        cyc, h = [], h0
        while cycle_of[h] < 0:
            cycle_of[h] = len(cycles)
            cyc.append(h)
            around = out[head[h]]
            # the next half-edge leaves the head clockwise-next to the twin: the face stays left
            h = around[(position[h ^ 1] - 1) % len(around)]
        cycles.append(cyc)
    rings = [tuple(tail[h] for h in cyc) for cyc in cycles]
    areas = [_twice_area(r) for r in rings]
    # connected components of the graph, for Euler's formula and for the holes
    parent = {p: p for p in out}

    def find(p: P) -> P:
        while parent[p] != p:
            parent[p] = parent[parent[p]]
            p = parent[p]
        return p

    for u, v, _ in edges:
        parent[find(u)] = find(v)
    n_components = len({find(p) for p in out})
    n_bounded = sum(1 for a in areas if a > 0)
    if n_bounded != len(edges) - len(out) + n_components:  # V - E + F = 1 + C
        raise AssertionError(f"Euler's formula fails: V={len(out)} E={len(edges)} "
                             f"C={n_components} bounded faces={n_bounded}")
    arr = Arrangement(plan, segments=segs)
    for ring, area in zip(rings, areas, strict=True):
        xs, ys = [p[0] for p in ring], [p[1] for p in ring]
        arr._cycles.append((ring, area, (min(xs), min(ys), max(xs), max(ys))))
    _classify(arr, cycles, segs, edges)
    pieces: dict[str, list[tuple[Q, Piece]]] = {}
    for e, (u, v, k) in enumerate(edges):
        a, b, kind, owner = segs[k]
        if kind != "beam":
            continue
        forward = _dot(_sub(v, u), _sub(b, a)) > 0
        h = 2 * e if forward else 2 * e + 1
        start, end = (u, v) if forward else (v, u)
        left, right = arr._cycle_face[cycle_of[h]], arr._cycle_face[cycle_of[h ^ 1]]
        t = _dot(_sub(start, a), _sub(b, a))
        pieces.setdefault(owner, []).append((t, Piece(owner, start, end, right, left)))
    arr.pieces = {bid: [p for _, p in sorted(ps, key=lambda x: x[0])]
                  for bid, ps in pieces.items()}
    return arr


def _classify(arr: Arrangement, cycles: list[list[int]], segs: list[tuple[P, P, str, str]],
              edges: list[tuple[P, P, int]]) -> None:
    """Which cycles bound regions of X, the holes of each, and the obstacles they enclose."""
    n = len(cycles)
    arr._cycle_obstacle = [""] * n
    owners = [{segs[edges[h // 2][2]][3] for h in cyc} for cyc in cycles]  # on each cycle
    seg_kinds = [{segs[edges[h // 2][2]][2] for h in cyc} for cyc in cycles]
    obstacle_ids = {oid for oid, _ in arr.plan.obstacles}
    for k in range(n):
        area = arr._cycles[k][1]
        if area > 0 and len(owners[k]) == 1 and next(iter(owners[k])) in obstacle_ids:
            arr._cycle_obstacle[k] = next(iter(owners[k]))
    # every non-positive cycle is the outer side of one component: it lies in the innermost
    # positive cycle (of another component) around the component's lowest-leftmost vertex
    container = [-1] * n
    for k in range(n):
        if arr._cycles[k][1] > 0:
            continue
        v = min(arr._cycles[k][0])
        best = -1
        for j, (ring, area, box) in enumerate(arr._cycles):
            if area <= 0 or j == k or not (box[0] < v[0] < box[2] and box[1] < v[1] < box[3]):
                continue
            if v in ring:
                continue
            if (best < 0 or area < arr._cycles[best][1]) and inside_ring(v, ring):
                best = j
        container[k] = best
    face_of_cycle = [-1] * n
    order = sorted((k for k in range(n) if arr._cycles[k][1] > 0 and not arr._cycle_obstacle[k]),
                   key=lambda k: arr._cycles[k][0])
    for k in order:
        face_of_cycle[k] = len(arr.faces)
        arr.faces.append(TruthFace(len(arr.faces), arr._cycles[k][0], "box" in seg_kinds[k], (),
                                   arr._cycles[k][1]))
    encloses: dict[int, set[str]] = {}
    holes: dict[int, int] = {}
    for k in range(n):
        if arr._cycles[k][1] <= 0:
            outer = container[k]
            face_of_cycle[k] = face_of_cycle[outer] if outer >= 0 else -1
            if outer >= 0 and face_of_cycle[outer] >= 0:
                if arr._cycles[k][1] < 0:
                    holes[face_of_cycle[outer]] = holes.get(face_of_cycle[outer], 0) + 1
                # a loop in the face around this hole goes around every obstacle within it:
                # those on the hole's boundary and those nested deeper inside
                ring = arr._cycles[k][0]
                found = {oid for oid, poly in arr.plan.obstacles
                         if any(on_segment(poly[0], ring[i], ring[(i + 1) % len(ring)])
                                for i in range(len(ring))) or inside_ring(poly[0], ring)}
                if found:
                    encloses.setdefault(face_of_cycle[outer], set()).update(found)
                    if "box" in seg_kinds[k] or "wall" in seg_kinds[k]:
                        raise AssertionError("the wall's component inside a face")
    for f, old in enumerate(arr.faces):
        arr.faces[f] = TruthFace(f, old.ring, old.unbounded, tuple(sorted(encloses.get(f, ()))),
                                 old.twice_area, holes.get(f, 0))
    arr._cycle_face = face_of_cycle
