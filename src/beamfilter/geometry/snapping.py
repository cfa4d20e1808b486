"""Putting beam ends exactly on what they touch (validation, docs/environments.md).

A beam end within the snapping tolerance of a vertex, a ring edge or another beam is moved onto
it, and the point is then inserted as a vertex of the ring or beam it lies on, so that the noding
(:mod:`beamfilter.geometry.noding`) sees a shared coordinate rather than two nearly equal ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import shapely

from beamfilter.geometry.noding import close_pairs, unique_values

if TYPE_CHECKING:
    from beamfilter.environment import Beam

__all__ = ["Placed", "beam_polyline", "inserted_ring", "place_ends"]

Point2 = tuple[float, float]
#: Coordinates, ``(ring, index)`` rows and a spatial index over them (ring corners or edges).
Tree = tuple[np.ndarray, np.ndarray, shapely.STRtree]


@dataclass(frozen=True)
class Placed:
    """Beams with their ends put on what they touch, and where those contacts are."""

    beams: tuple[Beam, ...]
    #: ``(beam index, ring index) -> points`` where a beam end lies on a ring.
    contacts: dict[tuple[int, int], set[Point2]]
    #: ``ring index -> [(edge index, point)]`` to insert into the ring.
    on_rings: dict[int, list[tuple[int, Point2]]]
    #: ``beam index -> points`` (other beams' ends) to insert into the beam.
    on_beams: dict[int, set[Point2]]


def place_ends(beams: tuple[Beam, ...], corners: Tree, edges: Tree, tol: float) -> Placed:
    """Put every beam end that lies within ``tol`` of something exactly on it.

    Ends within ``tol`` of each other become one point first (so beams drawn to a common point
    meet there); such a point goes onto a ring vertex within ``tol``, else onto the nearest ring
    edge within ``tol``, else onto the nearest other beam within ``tol``. The ends near anything
    are found in bulk first, so a large plan costs only its few touching ends.
    """
    n = len(beams)
    contacts: dict[tuple[int, int], set[Point2]] = {}
    on_rings: dict[int, list[tuple[int, Point2]]] = {}
    on_beams: dict[int, set[Point2]] = {}
    if not n:
        return Placed(beams, contacts, on_rings, on_beams)
    ends = np.array([[b.p, b.q] for b in beams], dtype=float).reshape(-1, 2)
    e_xy, e_owner, e_tree = edges
    seg_a = np.concatenate([e_xy[:, 0], ends[0::2]])
    seg_b = np.concatenate([e_xy[:, 1], ends[1::2]])
    hit, seg, _ = close_pairs(ends, seg_a, seg_b, tol)
    own = seg - len(e_xy) == hit // 2
    near = unique_values(hit[~own])
    if not len(near):
        return Placed(beams, contacts, on_rings, on_beams)
    sub = ends[near]
    pts = shapely.points(sub)
    # root[k]: the end (an index into ends) whose point the k-th near end takes
    root = [int(near[r]) for r in _clusters(pts, tol)]
    placed: dict[int, Point2] = {}
    ring_of: dict[int, int] = {}
    # onto ring vertices, then ring edges
    c_xy, c_owner, c_tree = corners
    hit, corner = c_tree.query(pts, predicate="dwithin", distance=tol)
    for h, c in sorted(zip(hit.tolist(), corner.tolist(), strict=True),
                       key=lambda hc: (hc[0], math.dist(sub[hc[0]], c_xy[hc[1]]))):
        r = root[h]
        if r not in placed:
            placed[r] = (float(c_xy[c, 0]), float(c_xy[c, 1]))
            ring_of[r] = int(c_owner[c, 0])
    hit, edge = e_tree.query(pts, predicate="dwithin", distance=tol)
    for h, e in sorted(zip(hit.tolist(), edge.tolist(), strict=True),
                       key=lambda he: (he[0], _seg_dist(sub[he[0]], e_xy[he[1]]))):
        r = root[h]
        if r not in placed:
            placed[r] = _project(ends[r], e_xy[e])
            ring_of[r] = int(e_owner[e, 0])
            on_rings.setdefault(ring_of[r], []).append((int(e_owner[e, 1]), placed[r]))
    # onto other beams, as they are once their own ends are placed on rings
    fixed = ends.copy()
    members: dict[int, set[int]] = {}
    for h, r in zip(near.tolist(), root, strict=True):
        members.setdefault(r, set()).add(h // 2)
        if r in placed:
            fixed[h] = placed[r]
    segs = fixed.reshape(n, 2, 2)
    loose = [k for k, (h, r) in enumerate(zip(near.tolist(), root, strict=True))
             if r == h and r not in placed]
    if loose and n > 1:
        tree = shapely.STRtree(shapely.linestrings(segs))
        hit, other = tree.query(pts[loose], predicate="dwithin", distance=tol)
        for k, j in sorted(zip(hit.tolist(), other.tolist(), strict=True),
                           key=lambda kj: (kj[0], _seg_dist(sub[loose[kj[0]]], segs[kj[1]]))):
            r = root[loose[k]]
            if r in placed or j in members[r]:
                continue
            placed[r] = _project(ends[r], segs[j])
            on_beams.setdefault(j, set()).add(placed[r])
    moved = dict(zip(near.tolist(), root, strict=True))
    out = list(beams)
    for i in sorted({h // 2 for h in near.tolist()}):
        b = beams[i]
        new = []
        for h, given in ((2 * i, b.p), (2 * i + 1, b.q)):
            r = moved.get(h, h)
            pt = placed.get(r, (float(ends[r, 0]), float(ends[r, 1])) if r != h else given)
            if r in ring_of:
                contacts.setdefault((i, ring_of[r]), set()).add(pt)
            new.append(pt)
        p, q = new
        out[i] = b if (p, q) == (b.p, b.q) else replace(b, p=p, q=q)
    return Placed(tuple(out), contacts, on_rings, on_beams)


def _clusters(pts: np.ndarray, tol: float) -> list[int]:
    """For each point, the lowest-numbered point of its group of points within ``tol``."""
    root = list(range(len(pts)))
    left, right = shapely.STRtree(pts).query(pts, predicate="dwithin", distance=tol)
    pairs = left < right

    def find(i: int) -> int:
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    for i, j in zip(left[pairs].tolist(), right[pairs].tolist(), strict=True):
        a, b = find(i), find(j)
        if a != b:
            root[max(a, b)] = min(a, b)
    return [find(i) for i in range(len(pts))]


def _project(pt: np.ndarray, seg: np.ndarray) -> Point2:
    """The point of segment ``seg`` nearest to ``pt``."""
    a, b = seg[0], seg[1]
    d = b - a
    if (pt[0] - a[0]) * d[1] - (pt[1] - a[1]) * d[0] == 0 and (
            min(a[0], b[0]) <= pt[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= pt[1] <= max(a[1], b[1])):
        return (float(pt[0]), float(pt[1]))  # on it already: projecting would only round
    if d[1] == 0 and min(a[0], b[0]) <= pt[0] <= max(a[0], b[0]):
        return (float(pt[0]), float(a[1]))  # along an axis the projection is exact
    if d[0] == 0 and min(a[1], b[1]) <= pt[1] <= max(a[1], b[1]):
        return (float(a[0]), float(pt[1]))
    t = min(1.0, max(0.0, float(np.dot(pt - a, d) / np.dot(d, d))))
    if t == 0.0:
        return (float(a[0]), float(a[1]))
    if t == 1.0:
        return (float(b[0]), float(b[1]))
    return (float(a[0] + t * d[0]), float(a[1] + t * d[1]))


def _seg_dist(pt: np.ndarray, seg: np.ndarray) -> float:
    x, y = _project(pt, seg)
    return math.dist((float(pt[0]), float(pt[1])), (x, y))


def inserted_ring(ring: np.ndarray, points: list[tuple[int, Point2]]) -> np.ndarray:
    """The closed ring with each contact point inserted into its edge, in order along it."""
    if not points:
        return ring
    by_edge: dict[int, set[Point2]] = {}
    for e, pt in points:
        by_edge.setdefault(e, set()).add(pt)
    out: list[Point2] = []
    for e in range(len(ring) - 1):
        a = (float(ring[e, 0]), float(ring[e, 1]))
        out.append(a)
        extra = by_edge.get(e, set()) - {a, (float(ring[e + 1, 0]), float(ring[e + 1, 1]))}
        out += sorted(extra, key=lambda pt: math.dist(a, pt))
    out.append(out[0])
    return np.array(out, dtype=float)


def beam_polyline(b: Beam, points: set[Point2] | tuple[Point2, ...]) -> np.ndarray:
    """``p``, the other beams' ends lying on this beam in order, ``q``."""
    if not points:  # most beams: nothing ends on them
        return np.array((b.p, b.q), dtype=float)
    inner = sorted(set(points) - {b.p, b.q}, key=lambda pt: math.dist(b.p, pt))
    return np.array([b.p, *inner, b.q], dtype=float)
