"""Cutting the free space into regions and beams into intervals (SPEC §5).

The obstacles' rings, the wall and the beams are noded together by GEOS (``unary_union``) and
polygonized; the faces inside ``X`` are the regions and the noded beam pieces inside ``X`` are the
intervals. Beam ends that were snapped onto a wall, an obstacle or another beam are first pushed a
little past it, so that GEOS nodes them for certain; the pushed-out stubs are dangles, which
polygonize drops, and lie outside the beam's own extent, so they never become intervals.

Region ids ``r1, r2, …`` follow a deterministic rule: regions are ordered by the lowest-leftmost
vertex of their outer ring (smallest ``x``, then smallest ``y``), then by area.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from beamfilter.environment import (
    UNBOUNDED_MARGIN,
    Environment,
    Point2,
    beam_segments,
    validate,
)
from beamfilter.errors import LocationError

__all__ = ["Decomposition", "Interval", "Region", "decompose"]

#: Snapped beam ends are pushed this many tolerances past what they touch before noding.
_PUSH = 8.0
#: Sample points keep this many tolerances away from beams inside their region.
_SAMPLE_CLEARANCE = 200.0


@dataclass(frozen=True, eq=False)
class Region:
    """A region: a connected open 2-cell of ``X`` minus the beams."""

    id: str
    index: int
    polygon: Polygon
    sample: Point2
    bounded: bool
    encloses: tuple[str, ...]
    hole_count: int = 0

    @property
    def area(self) -> float:
        """Area of the region (``inf`` for a region reaching infinity)."""
        return float(self.polygon.area) if self.bounded else math.inf

    @property
    def simply_connected(self) -> bool:
        """Whether every loop in the region can be shrunk to a point within it."""
        return self.hole_count == 0


@dataclass(frozen=True, slots=True)
class Interval:
    """A 1-cell: a maximal piece of one beam between crossing points and ends.

    ``start → end`` runs the same way as the beam's ``p → q``; ``right`` and ``left`` are the
    indices of the regions on either side.
    """

    id: str
    beam: str
    label: str
    directed: bool
    start: Point2
    end: Point2
    right: int
    left: int

    @property
    def midpoint(self) -> Point2:
        return ((self.start[0] + self.end[0]) / 2, (self.start[1] + self.end[1]) / 2)


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Regions and intervals of an environment, with point location."""

    environment: Environment
    regions: tuple[Region, ...]
    intervals: tuple[Interval, ...]

    @cached_property
    def _region_tree(self) -> shapely.STRtree:
        return shapely.STRtree([r.polygon for r in self.regions])

    @cached_property
    def _interval_lines(self) -> np.ndarray:
        return np.array([LineString([iv.start, iv.end]) for iv in self.intervals], dtype=object)

    @cached_property
    def interval_tree(self) -> shapely.STRtree:
        """Spatial index over the intervals' segments (indices into :attr:`intervals`)."""
        return shapely.STRtree(self._interval_lines)

    @cached_property
    def vertices(self) -> np.ndarray:
        """All beam crossing points and beam ends, as an ``(k, 2)`` array."""
        pts = {iv.start for iv in self.intervals} | {iv.end for iv in self.intervals}
        return np.array(sorted(pts), dtype=float).reshape(-1, 2)

    def region(self, region_id: str) -> Region:
        """The region with the given id (``r1`` …)."""
        idx = self.index_of(region_id)
        return self.regions[idx]

    def index_of(self, region_id: str) -> int:
        if region_id.startswith("r") and region_id[1:].isdigit():
            idx = int(region_id[1:]) - 1
            if 0 <= idx < len(self.regions):
                return idx
        raise KeyError(f"unknown region {region_id!r} (regions are r1..r{len(self.regions)})")

    def locate(self, x: float, y: float) -> Region:
        """The region containing ``(x, y)``.

        Raises
        ------
        LocationError
            If the point is outside ``W``, inside an obstacle or on a beam.
        """
        env = self.environment
        pt = Point(x, y)
        tol = env.tolerance
        if not env.wall.covers(pt) or (env.bounded and env.wall.exterior.distance(pt) <= tol):
            if env.bounded:
                raise LocationError((x, y), "is outside the workspace W")
            reach = UNBOUNDED_MARGIN * env.diameter
            raise LocationError((x, y), f"is too far out: points of an unbounded plane are "
                                        f"located up to {reach:g} from everything it contains")
        for o in env.obstacles:
            if o.shape.buffer(tol).covers(pt):
                raise LocationError((x, y), f"is inside or on obstacle {o.id!r}")
        if self.intervals:
            near = self.interval_tree.query(pt, predicate="dwithin", distance=tol)
            if len(near):
                iv = self.intervals[int(near[0])]
                raise LocationError((x, y), f"is on beam {iv.beam!r}")
        hits = self._region_tree.query(pt, predicate="intersects")
        if len(hits) == 0:  # pragma: no cover - only with GEOS precision trouble
            raise LocationError((x, y), "is in no region")
        return self.regions[int(hits[0])]

    def locate_many(self, points: np.ndarray) -> np.ndarray:
        """Region indices of many points (``-1`` where a point is in no region), vectorised."""
        pts = shapely.points(np.asarray(points, dtype=float).reshape(-1, 2))
        out = np.full(len(pts), -1, dtype=np.int64)
        polys = np.array([r.polygon for r in self.regions], dtype=object)
        p_idx, r_idx = _points_in(self._region_tree, polys, pts)
        out[p_idx] = r_idx
        return out

    @property
    def sufficient(self) -> bool:
        """True when no region encloses an obstacle, so words determine homotopy (SPEC §8)."""
        return all(not r.encloses for r in self.regions)


def decompose(env: Environment) -> Decomposition:
    """Compute the regions and intervals of ``env`` (validated first if it is not yet).

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),))
    >>> d = decompose(env)
    >>> [r.id for r in d.regions], [round(r.area, 6) for r in d.regions]
    (['r1', 'r2'], [4.0, 4.0])
    >>> iv = d.intervals[0]
    >>> d.regions[iv.right].id, d.regions[iv.left].id
    ('r2', 'r1')
    """
    env = validate(env)
    tol = env.tolerance
    wall = env.wall
    obstacles = [o.shape for o in env.obstacles]
    rings = [wall.exterior] + [s.exterior for s in obstacles]
    beam_lines = _pushed_beams(env, rings, tol)
    noded = shapely.unary_union(np.array(rings + beam_lines, dtype=object))
    pieces = shapely.get_parts(noded)
    faces = shapely.get_parts(shapely.polygonize(pieces))
    faces, samples = _faces_in_free_space(env, faces, obstacles)
    regions, samples = _ordered_regions(env, faces, samples)
    intervals = _intervals(env, pieces, regions, tol)
    regions = _finish_regions(env, regions, intervals, obstacles, samples)
    return Decomposition(env, regions, intervals)


def _pushed_beams(env: Environment, rings: list, tol: float) -> list[LineString]:
    """Beam segments with each end that touches something pushed ``_PUSH * tol`` past it.

    "Touches" is what validation snapped: a wall, an obstacle or another beam's interior within
    ``tol``. Two beams that merely share an end point are noded exactly as they are, and pushing
    one along the other would lay a stub over it.
    """
    if not env.beams:
        return []
    n_rings = len(rings)
    touching = shapely.STRtree(np.concatenate([np.array(rings, dtype=object),
                                               beam_segments(env.beams)]))
    p = np.array([b.p for b in env.beams], dtype=float)
    q = np.array([b.q for b in env.beams], dtype=float)
    u = (q - p) / np.hypot(*(q - p).T)[:, None]
    n = len(env.beams)
    ends = np.concatenate([p, q])
    hit, geom = touching.query(shapely.points(ends), predicate="dwithin", distance=tol)
    owner = hit % n
    other = geom - n_rings
    is_beam = other >= 0
    shares_end = is_beam & (np.all(ends[hit] == p[np.maximum(other, 0)], axis=1)
                            | np.all(ends[hit] == q[np.maximum(other, 0)], axis=1))
    touches = ~is_beam | ((other != owner) & ~shares_end)
    pushed = np.zeros(2 * n, dtype=bool)
    pushed[hit[touches]] = True
    push = _PUSH * tol
    a = p - u * (push * pushed[:n])[:, None]
    b = q + u * (push * pushed[n:])[:, None]
    return list(shapely.linestrings(np.stack([a, b], axis=1)))


def _faces_in_free_space(env: Environment, faces: np.ndarray,
                         obstacles: list[Polygon]) -> tuple[np.ndarray, np.ndarray]:
    """The faces inside ``X`` (not in an obstacle), with a GEOS interior point of each."""
    if len(faces) == 0:
        return np.array([], dtype=object), np.array([], dtype=object)
    samples = shapely.point_on_surface(faces)
    keep = shapely.within(samples, env.wall)
    if obstacles:
        tree = shapely.STRtree(obstacles)
        inside, _ = tree.query(samples, predicate="within")
        keep[inside] = False
    return faces[keep], samples[keep]


def _ordered_regions(env: Environment, faces: np.ndarray,
                     samples: np.ndarray) -> tuple[tuple[Region, ...], np.ndarray]:
    """Regions in the documented order, with their faces oriented (outer ring counterclockwise)
    and their GEOS interior points in the same order."""
    if len(faces) == 0:
        return (), samples
    coords, owner = shapely.get_coordinates(shapely.get_exterior_ring(faces), return_index=True)
    by_vertex = np.lexsort((coords[:, 1], coords[:, 0], owner))
    first = by_vertex[np.unique(owner[by_vertex], return_index=True)[1]]
    areas = shapely.area(faces)
    order = np.lexsort((areas, coords[first, 1], coords[first, 0]))
    faces = shapely.orient_polygons(faces[order], exterior_cw=False)
    samples = samples[order]
    if env.bounded:
        bounded = np.ones(len(faces), dtype=bool)
    else:
        bounded = shapely.distance(shapely.get_exterior_ring(faces),
                                   env.wall.exterior) > env.tolerance
    regions = tuple(Region(id=f"r{k + 1}", index=k, polygon=f, sample=(0.0, 0.0),
                           bounded=bool(b), encloses=())
                    for k, (f, b) in enumerate(zip(faces, bounded.tolist(), strict=True)))
    return regions, samples


def _finish_regions(env: Environment, regions: tuple[Region, ...],
                    intervals: tuple[Interval, ...], obstacles: list[Polygon],
                    quick: np.ndarray) -> tuple[Region, ...]:
    """Sample points off every beam, and the obstacles each region really encloses.

    GEOS polygonize drops "cut edges" (beam pieces with the same region on both sides), so a face
    polygon can show an obstacle as a hole although a beam cuts the region from that obstacle to
    the outside, which makes the region simply connected after all. Those pieces are collected
    here per region and taken into account.
    """
    inner: dict[int, list[Interval]] = {}
    for iv in intervals:
        if iv.right == iv.left:
            inner.setdefault(iv.right, []).append(iv)
    view = _content_box(env)
    crowded = _near_inner_beams(regions, inner, quick, _SAMPLE_CLEARANCE * env.tolerance)
    quick_xy = shapely.get_coordinates(quick).tolist()
    out = []
    for r in regions:
        cuts = inner.get(r.index, [])
        if r.bounded and r.index not in crowded:
            x, y = quick_xy[r.index]
            sample = (x, y)
        elif r.bounded:
            sample = _sample_point(r.polygon, cuts, env.tolerance, quick[r.index])
        else:
            near = r.polygon.intersection(view)
            sample = _sample_point(r.polygon if near.is_empty else near, cuts, env.tolerance)
        holes = _enclosing_holes(r.polygon, cuts, env.tolerance)
        encloses = _obstacles_in(env, holes, obstacles)
        out.append(Region(id=r.id, index=r.index, polygon=r.polygon, sample=sample,
                          bounded=r.bounded, encloses=encloses,
                          hole_count=len(holes)))
    return tuple(out)


def _content_box(env: Environment) -> Polygon:
    """Around what the user drew: for unbounded environments, where sample points belong."""
    xmin, ymin, xmax, ymax = env.wall.bounds
    if env.bounded:
        return env.wall
    shrink = UNBOUNDED_MARGIN * env.diameter - 0.5 * env.diameter
    return shapely.box(xmin + shrink, ymin + shrink, xmax - shrink, ymax - shrink)


def _near_inner_beams(regions: Sequence[Region], inner: dict[int, list[Interval]],
                      quick: np.ndarray, clearance: float) -> set[int]:
    """Regions whose GEOS interior point lies within ``clearance`` of a beam inside them."""
    rows = [(r, iv) for r, ivs in inner.items() for iv in ivs]
    if not rows:
        return set()
    owner = np.array([r for r, _ in rows])
    a = np.array([iv.start for _, iv in rows], dtype=float)
    b = np.array([iv.end for _, iv in rows], dtype=float)
    pts = shapely.get_coordinates(quick[owner])
    d = b - a
    t = np.clip(((pts - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0, 1)
    dist = np.hypot(*(a + t[:, None] * d - pts).T)
    return set(owner[dist <= clearance].tolist())


def _sample_point(face: Polygon, cuts: list[Interval], tol: float,
                  pt: Point | None = None) -> Point2:
    """A point strictly inside the region: inside the face and away from its inner beams.

    ``pt`` is the face's GEOS interior point when already computed.
    """
    if face.geom_type != "Polygon":  # a clipped unbounded region: use its largest piece
        face = max(shapely.get_parts(face), key=lambda g: g.area)
    if pt is None:
        pt = shapely.point_on_surface(face)
    if not cuts:
        return (pt.x, pt.y)
    clearance = _SAMPLE_CLEARANCE * tol
    ends = np.array([[iv.start, iv.end] for iv in cuts], dtype=float)
    if _distance_to_segments(pt.x, pt.y, ends) > clearance:
        return (pt.x, pt.y)
    # like GEOS's interior point, the middle of the widest horizontal chord, but with the chord
    # also cut where inner beam pieces cross it; a few heights are tried, the widest piece wins
    xmin, ymin, xmax, ymax = face.bounds
    best: tuple[float, Point2] | None = None
    for frac in (0.5, 0.3, 0.7, 0.15, 0.85, 0.41, 0.59):
        y = ymin + frac * (ymax - ymin)
        chord = face.intersection(LineString([(xmin - 1, y), (xmax + 1, y)]))
        cuts_x = _crossings_at(ends, y)
        for part in shapely.get_parts(chord):
            if part.geom_type != "LineString":
                continue
            x0, x1 = sorted(c[0] for c in part.coords)
            xs = [x0, *sorted(x for x in cuts_x if x0 < x < x1), x1]
            for a, b in itertools.pairwise(xs):
                cand = ((a + b) / 2, y)
                if b - a > 2 * clearance and (best is None or b - a > best[0]) and (
                        _distance_to_segments(cand[0], cand[1], ends) > clearance):
                    best = (b - a, cand)
        if best is not None and frac == 0.5:
            break
    return best[1] if best is not None else (pt.x, pt.y)


def _distance_to_segments(x: float, y: float, ends: np.ndarray) -> float:
    a, b = ends[:, 0], ends[:, 1]
    d = b - a
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1])
                / np.maximum((d * d).sum(axis=1), 1e-300), 0.0, 1.0)
    return float(np.hypot(a[:, 0] + t * d[:, 0] - x, a[:, 1] + t * d[:, 1] - y).min())


def _crossings_at(ends: np.ndarray, y: float) -> list[float]:
    """x where the segments cross the horizontal line at ``y`` (segments along it: both ends)."""
    (x0, y0), (x1, y1) = ends[:, 0].T, ends[:, 1].T
    out: list[float] = []
    flat = y0 == y1
    out += [float(v) for v in np.concatenate([x0[flat & (y0 == y)], x1[flat & (y0 == y)]])]
    span = ~flat & (np.minimum(y0, y1) <= y) & (y <= np.maximum(y0, y1))
    t = (y - y0[span]) / (y1[span] - y0[span])
    out += (x0[span] + t * (x1[span] - x0[span])).tolist()
    return out


def _sides(regions: Sequence[Region], a0: np.ndarray, a1: np.ndarray, u: np.ndarray,
           tiny: float) -> tuple[np.ndarray, np.ndarray]:
    """The regions right and left of each interval ``a0 → a1``.

    Region polygons are oriented so that their interior lies left of every ring segment, and
    noding gives ring segments the very coordinates of the beam pieces; so a piece found as a ring
    segment ``a0 → a1`` has that ring's region on its left, found as ``a1 → a0`` on its right.
    Pieces in no ring (a dangling beam, or a cut with one region on both sides) are located by a
    probe point beside them.
    """
    n = len(a0)
    polys = np.array([r.polygon for r in regions], dtype=object)
    rings, owner = shapely.get_rings(polys, return_index=True)
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    same = ring_of[:-1] == ring_of[1:]
    seg_a, seg_b = coords[:-1][same], coords[1:][same]
    seg_face = owner[ring_of[:-1][same]]
    points = np.ascontiguousarray(np.concatenate([a0, a1, seg_a, seg_b]), dtype=np.float64)
    # one complex number per point: a 1-d unique is much faster than unique(axis=0)
    _, vid = np.unique(points.view(np.complex128).ravel(), return_inverse=True)
    vid = vid.ravel().astype(np.int64)
    big = int(vid.max()) + 1
    ia, ib = vid[:n], vid[n:2 * n]
    sa, sb = vid[2 * n:2 * n + len(seg_a)], vid[2 * n + len(seg_a):]
    keys = sa * big + sb
    order = np.argsort(keys)
    keys, faces = keys[order], seg_face[order]

    def face_of(k: np.ndarray) -> np.ndarray:
        pos = np.clip(np.searchsorted(keys, k), 0, max(len(keys) - 1, 0))
        found = (keys[pos] == k) if len(keys) else np.zeros(len(k), dtype=bool)
        return np.where(found, faces[pos] if len(keys) else -1, -1)

    left = face_of(ia * big + ib)
    right = face_of(ib * big + ia)
    lost = np.flatnonzero((left < 0) | (right < 0))
    if len(lost):
        mid = (a0[lost] + a1[lost]) / 2
        eps = np.minimum(100 * tiny, np.hypot(*(a1[lost] - a0[lost]).T) * 0.05)
        normal = np.column_stack([u[lost, 1], -u[lost, 0]]) * eps[:, None]  # points right
        probes = shapely.points(np.concatenate([mid + normal, mid - normal]))
        tree = shapely.STRtree(polys)
        side = np.full(len(probes), -1, dtype=np.int64)
        p_idx, r_idx = _points_in(tree, polys, probes)
        side[p_idx] = r_idx
        for k in np.flatnonzero(side < 0).tolist():
            # GEOS precision: fall back to the nearest region of the probe
            side[k] = int(tree.nearest(probes[k]))
        m = len(lost)
        right[lost] = np.where(right[lost] < 0, side[:m], right[lost])
        left[lost] = np.where(left[lost] < 0, side[m:], left[lost])
    return right, left


def _points_in(tree: shapely.STRtree, polys: np.ndarray,
               points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (point, polygon) with the point inside, testing bounding-box candidates exactly.

    STRtree's own predicate test does not prepare the tree's polygons, and regions can have
    thousands of vertices; prepared polygons make each test logarithmic instead of linear.
    """
    p_idx, r_idx = tree.query(points)
    shapely.prepare(polys)
    inside = shapely.contains(polys[r_idx], points[p_idx])
    return p_idx[inside], r_idx[inside]


def _enclosing_holes(face: Polygon, cuts: list[Interval], tol: float) -> list[Polygon]:
    """The face's holes that no chain of inner beam pieces joins to its outer ring."""
    if not face.interiors:
        return []
    if not cuts:
        return [Polygon(h) for h in face.interiors]
    rings = [face.exterior, *face.interiors]
    parent = list(range(len(rings) + len(cuts)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(i: int, j: int) -> None:
        parent[find(i)] = find(j)

    ends: dict[Point2, int] = {}
    for k, iv in enumerate(cuts):
        node = len(rings) + k
        for end in (iv.start, iv.end):
            if end in ends:
                union(node, ends[end])
            ends.setdefault(end, node)
    ring_tree = shapely.STRtree(rings)
    cut_ends = shapely.points(np.array([[iv.start, iv.end] for iv in cuts],
                                       dtype=float).reshape(-1, 2))
    hit, ring = ring_tree.query(cut_ends, predicate="dwithin", distance=2 * tol)
    for h, n in zip(hit.tolist(), ring.tolist(), strict=True):
        union(len(rings) + h // 2, n)
    outside = find(0)
    return [Polygon(h) for n, h in enumerate(face.interiors, start=1) if find(n) != outside]


def _obstacles_in(env: Environment, holes: list[Polygon],
                  obstacles: list[Polygon]) -> tuple[str, ...]:
    if not holes or not obstacles:
        return ()
    points = shapely.point_on_surface(np.array(obstacles, dtype=object))
    tree = shapely.STRtree(holes)
    inside, _ = tree.query(points, predicate="within")
    return tuple(env.obstacles[k].id for k in sorted(set(inside.tolist())))


def _intervals(env: Environment, pieces: np.ndarray, regions: Sequence[Region],
               tol: float) -> tuple[Interval, ...]:
    """Match noded pieces to beams and find the regions on either side, vectorised."""
    if not env.beams or len(pieces) == 0:
        return ()
    beams = env.beams
    bp = np.array([b.p for b in beams], dtype=float)
    bq = np.array([b.q for b in beams], dtype=float)
    blen = np.hypot(*(bq - bp).T)
    bu = (bq - bp) / blen[:, None]
    two = shapely.get_num_coordinates(pieces) == 2
    pieces = pieces[two]
    coords = shapely.get_coordinates(pieces).reshape(-1, 2, 2)
    mids = shapely.points(coords.mean(axis=1))
    tiny = tol * 1e-3
    beam_tree = shapely.STRtree(beam_segments(beams))
    pi, bi = beam_tree.query(mids, predicate="dwithin", distance=tiny)
    # the piece must lie along the beam with its middle on the beam's own extent: pushed stubs
    # lie beyond it, while a piece ending on a node a hair past the end still belongs
    rel = coords[pi] - bp[bi][:, None, :]
    t = np.einsum("kij,kj->ki", rel, bu[bi])
    off = np.abs(rel[:, :, 0] * bu[bi][:, None, 1] - rel[:, :, 1] * bu[bi][:, None, 0])
    mid_t = t.mean(axis=1)
    ok = (off.max(axis=1) <= tiny) & (mid_t >= 0) & (mid_t <= blen[bi])
    pi, bi, t = pi[ok], bi[ok], t[ok]
    flip = t[:, 0] > t[:, 1]
    a0 = np.where(flip[:, None], coords[pi, 1], coords[pi, 0])
    a1 = np.where(flip[:, None], coords[pi, 0], coords[pi, 1])
    order = np.lexsort((t.min(axis=1), bi))
    bi, a0, a1 = bi[order], a0[order], a1[order]
    if len(bi) == 0:
        return ()
    right, left = _sides(regions, a0, a1, bu[bi], tiny)
    n = len(bi)
    first = np.r_[True, bi[1:] != bi[:-1]]
    rank = np.arange(n) - np.maximum.accumulate(np.where(first, np.arange(n), 0))
    out = []
    for k, (b_index, r, lft, kk) in enumerate(zip(bi.tolist(), right.tolist(), left.tolist(),
                                                   rank.tolist(), strict=True)):
        b = beams[b_index]
        out.append(Interval(
            id=f"{b.id}.{kk}", beam=b.id, label=b.label, directed=b.directed,
            start=(float(a0[k, 0]), float(a0[k, 1])), end=(float(a1[k, 0]), float(a1[k, 1])),
            right=r, left=lft))
    return tuple(out)
