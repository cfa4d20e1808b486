"""Cutting the free space into regions and beams into intervals (docs/environments.md).

The wall, the obstacles' rings and the beams were noded once, at validation
(:mod:`beamfilter.geometry.noding`, which explains why that noding's topology is exact); here the
very same pieces are polygonized: the faces inside ``X`` are the regions and the beams' pieces are
the intervals, so a plan that validates decomposes.

Region ids ``r1, r2, …`` follow a deterministic rule: regions are ordered by the lowest-leftmost
vertex of their outer ring (smallest ``x``, then smallest ``y``), then by area, then by the
direction of the ring's edge leaving that vertex — all on coordinates normalised to the plan's
frame and rounded to the resolution, so that scaling or moving a plan keeps its ids.

The cells themselves (:class:`Region`, :class:`Interval` and the arrays holding them) live in
:mod:`beamfilter.geometry.cells`, the faces' rings and the obstacles regions enclose in
:mod:`beamfilter.geometry.faces`, and sample points in :mod:`beamfilter.geometry.sample_points`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from beamfilter.environment import (
    RESOLUTION,
    UNBOUNDED_MARGIN,
    Environment,
    Point2,
    noding_source,
    validate,
)
from beamfilter.errors import LocationError, UnknownNameError
from beamfilter.geometry.cells import Interval, Intervals, Region, Regions
from beamfilter.geometry.faces import FaceRings, enclosures, ring_coordinates
from beamfilter.geometry.noding import Noding, unique_values, vertex_ids
from beamfilter.geometry.sample_points import Boundaries, clearances, roomier_samples

__all__ = ["SAMPLE_CLEARANCE", "Decomposition", "Interval", "Intervals", "Region", "Regions",
           "decompose"]

#: Sample points keep at least this far (times the diameter) from every beam, wall and obstacle —
#: or, in a region too narrow for that, half the radius of the largest disc inside it.
SAMPLE_CLEARANCE = 1e-4


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Regions and intervals of an environment, with point location."""

    environment: Environment
    regions: Regions
    intervals: Intervals

    @cached_property
    def _region_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self.regions.polygon)

    @cached_property
    def _interval_lines(self) -> np.ndarray:
        ivs = self.intervals
        if not len(ivs):
            return np.array([], dtype=object)
        return shapely.linestrings(np.stack([ivs.start, ivs.end], axis=1))

    @cached_property
    def interval_tree(self) -> shapely.STRtree:
        """Spatial index over the intervals' segments (indices into :attr:`intervals`)."""
        return shapely.STRtree(self._interval_lines)

    @cached_property
    def vertices(self) -> np.ndarray:
        """All beam crossing points and beam ends, as an ``(k, 2)`` array."""
        pts = np.concatenate([self.intervals.start, self.intervals.end])
        return np.unique(pts, axis=0).reshape(-1, 2) + 0.0  # + 0.0: no -0.0

    def region(self, region_id: str) -> Region:
        """The region with the given id (``r1`` …)."""
        idx = self.index_of(region_id)
        return self.regions[idx]

    def index_of(self, region_id: str) -> int:
        if region_id.startswith("r") and region_id[1:].isdigit():
            idx = int(region_id[1:]) - 1
            if 0 <= idx < len(self.regions):
                return idx
        raise UnknownNameError("region", region_id, f"r1..r{len(self.regions)}")

    def locate(self, x: float, y: float) -> Region:
        """The region containing ``(x, y)``, anywhere in the plane.

        In an unbounded plane, a point beyond the virtual wall is in the region reached by going
        straight out from the part of the plan nearest to it, across the rays (which go on to
        infinity) met on the way.

        Raises
        ------
        LocationError
            If the point is outside ``W``, inside an obstacle or on a beam.
        """
        env = self.environment
        pt = Point(x, y)
        # "on" means within the resolution: regions may be narrower than the snapping tolerance
        tol = env.resolution
        if not (math.isfinite(x) and math.isfinite(y)):
            raise LocationError((x, y), "is not a finite point")
        if not env.wall.covers(pt) or env.wall.exterior.distance(pt) <= tol:
            if env.bounded:
                raise LocationError((x, y), "is outside the workspace W")
            return self._locate_far(x, y)
        for k in self._obstacle_tree.query(pt, predicate="dwithin", distance=tol).tolist():
            raise LocationError((x, y), f"is inside or on obstacle {env.obstacles[k].id!r}")
        if self.intervals:
            near = self.interval_tree.query(pt, predicate="dwithin", distance=tol)
            if len(near):
                iv = self.intervals[int(near[0])]
                raise LocationError((x, y), f"is on beam {iv.beam!r}")
        hits = self._region_tree.query(pt, predicate="intersects")
        if len(hits) == 0:  # pragma: no cover - only with GEOS precision trouble
            raise LocationError((x, y), "is in no region")
        return self.regions[int(hits[0])]

    @cached_property
    def _obstacle_tree(self) -> shapely.STRtree:
        return shapely.STRtree(_obstacle_shapes(self.environment))

    def _locate_far(self, x: float, y: float) -> Region:
        """Locate a point beyond the virtual wall of an unbounded plane.

        The walk starts half a diameter inside the virtual wall, where nothing but rays lies (all
        else is at least ``UNBOUNDED_MARGIN`` diameters inside it), and goes straight to the
        point; each ray line it crosses, inside the wall or on the ray's way to infinity, moves
        it across that ray's last interval there.
        """
        env = self.environment
        xmin, ymin, xmax, ymax = env.wall.bounds
        inset = 0.5 * env.diameter
        sx = min(max(x, xmin + inset), xmax - inset)
        sy = min(max(y, ymin + inset), ymax - inset)
        region = None
        for shift in (0.0, 1e-3, -1e-3, 2e-3, -2e-3):  # off a ray, should the start be on one
            try:
                region = self.locate(sx + shift * env.diameter, sy + shift * env.diameter).index
                sx, sy = sx + shift * env.diameter, sy + shift * env.diameter
                break
            except LocationError:
                continue
        if region is None:  # pragma: no cover - five rays through five nearby points
            raise LocationError((x, y), "could not be located among the rays")
        original = env.original.beams if env.original is not None else env.beams
        ivs_of: dict[str, list[Interval]] = {}
        for iv in self.intervals:
            ivs_of.setdefault(iv.beam, []).append(iv)
        crossings: list[tuple[float, Interval]] = []
        for given, b in zip(original, env.beams, strict=True):
            if not given.ray:
                continue
            # the ray as drawn (its end on the virtual wall was rounded onto it); "on" it far out
            # means within the resolution times the distance in diameters, as its direction is
            # only known to the last digits
            (ux, uy), (ex, ey) = given.direction, (x - b.p[0], y - b.p[1])
            along = ex * ux + ey * uy
            if along >= 0 and abs(ex * uy - ey * ux) <= env.resolution * max(
                    1.0, along / env.diameter):
                raise LocationError((x, y), f"is on beam {b.id!r}")
            hit = _crossing(b.p, given.direction, (sx, sy), (x, y))
            if hit is None:
                continue
            s, t = hit
            if s >= 1.0:
                raise LocationError((x, y), f"is on beam {b.id!r}")
            ivs = ivs_of[b.id]
            starts = [math.dist(b.p, iv.start) for iv in ivs]
            k = max(i for i, a in enumerate(starts) if a <= t or i == 0)
            crossings.append((s, ivs[k]))
        for _, iv in sorted(crossings, key=lambda c: c[0]):
            if region == iv.right:
                region = iv.left
            elif region == iv.left:
                region = iv.right
        return self.regions[region]

    def locate_many(self, points: np.ndarray) -> np.ndarray:
        """Region indices of many points (``-1`` where a point is in no region), vectorised."""
        pts = shapely.points(np.asarray(points, dtype=float).reshape(-1, 2))
        out = np.full(len(pts), -1, dtype=np.int64)
        polys = self.regions.polygon
        p_idx, r_idx = _points_in(self._region_tree, polys, pts)
        out[p_idx] = r_idx
        return out

    @property
    def sufficient(self) -> bool:
        """True when no region encloses an obstacle, so words determine homotopy
        (docs/homotopy-basis.md)."""
        return not any(self.regions.encloses.values())


def _crossing(p: Point2, u: Point2, a: Point2, b: Point2) -> tuple[float, float] | None:
    """Where segment ``a → b`` meets the half-line from ``p`` along unit ``u``: ``(s, t)`` with
    the point at ``a + s (b - a) = p + t u``, ``0 < s <= 1`` and ``t >= 0``; ``None`` if it does
    not (a segment along the half-line does not cross it)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    den = dx * u[1] - dy * u[0]
    if den == 0:
        return None
    ex, ey = p[0] - a[0], p[1] - a[1]
    s = (ex * u[1] - ey * u[0]) / den
    t = (ex * dy - ey * dx) / den
    if 0.0 < s <= 1.0 and t >= 0.0:
        return s, t
    return None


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
    noding = noding_of(env)
    obstacles = _obstacle_shapes(env)
    faces = shapely.get_parts(shapely.polygonize(noding.pieces))
    faces, samples = _faces_in_free_space(env, faces, obstacles)
    faces, samples, bounded, rings = _ordered_regions(env, faces, samples)
    segments = rings.segments(len(faces))
    intervals = _intervals(env, noding, faces, segments)
    regions = _finish_regions(env, faces, bounded, intervals, obstacles, samples, segments, rings)
    return Decomposition(env, regions, intervals)


def _obstacle_shapes(env: Environment) -> np.ndarray:
    """The obstacles' polygons, built in one call (a plan may have thousands)."""
    if not env.obstacles:
        return np.array([], dtype=object)
    coords = np.concatenate([np.asarray(o.polygon, dtype=float) for o in env.obstacles])
    owner = np.repeat(np.arange(len(env.obstacles)), [len(o.polygon) for o in env.obstacles])
    return shapely.polygons(shapely.linearrings(coords, indices=owner))


def noding_of(env: Environment) -> Noding:
    """The noded linework of a resolved environment (noded afresh if it was edited since)."""
    if env.noding is not None and env.noding.source == noding_source(env):
        return env.noding
    again = validate(replace(env, resolved=False))
    assert again.noding is not None
    return again.noding


def _faces_in_free_space(env: Environment, faces: np.ndarray,
                         obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The faces inside ``X`` (not in an obstacle), with a GEOS interior point of each."""
    if len(faces) == 0:
        return np.array([], dtype=object), np.array([], dtype=object)
    samples = shapely.point_on_surface(faces)
    keep = shapely.within(samples, env.wall)
    if len(obstacles):
        tree = shapely.STRtree(obstacles)
        inside, _ = tree.query(samples, predicate="within")
        keep[inside] = False
    return faces[keep], samples[keep]


def _ordered_regions(env: Environment, faces: np.ndarray, samples: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, FaceRings]:
    """The regions' faces in the documented order, oriented (outer ring counterclockwise), with
    their GEOS interior points in the same order, whether each region is bounded, and the
    segments of their rings.

    The order is computed on coordinates normalised to the plan's frame (its lower-left corner
    and diameter) and rounded to the resolution, so that a scaled or moved plan, whose crossing
    points round differently in the last digits, numbers its regions the same way.
    """
    if len(faces) == 0:
        none = np.zeros(0, dtype=np.int64)
        return faces, samples, np.ones(0, dtype=bool), FaceRings(
            np.zeros((0, 2)), none, none, np.zeros(0, dtype=bool))
    faces = shapely.orient_polygons(faces, exterior_cw=False)
    coords, ring_of, ring_face, outer = ring_coordinates(faces)
    xmin, ymin = env.wall.bounds[:2]
    unit = env.diameter
    on_outer = outer[ring_of]
    owner = ring_face[ring_of[on_outer]]
    norm = (coords[on_outer] - (xmin, ymin)) / unit
    cell = np.round(norm / RESOLUTION)
    # per face, the lowest-leftmost vertex: the least cell x, then cell y, then x, then y, the
    # first such vertex; the closing vertex repeats the first one: never pick it
    pick = np.r_[owner[1:] == owner[:-1], False]
    starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
    for key in (cell[:, 0], cell[:, 1], norm[:, 0], norm[:, 1]):
        masked = np.where(pick, key, np.inf)
        pick &= masked == np.minimum.reduceat(masked, starts)[owner]
    chosen = np.flatnonzero(pick)
    first = chosen[np.r_[True, owner[chosen][1:] != owner[chosen][:-1]]]
    # regions sharing that vertex: the smaller first (areas rounded, as the coordinates are);
    # equal ones lie in disjoint angular sectors around it, told apart by the direction of the
    # edge leaving it counterclockwise
    area = np.round(shapely.area(faces) / unit**2 / RESOLUTION)
    step = norm[first + 1] - norm[first]
    angle = np.arctan2(step[:, 1], step[:, 0])
    order = np.lexsort((angle, area, cell[first, 1], cell[first, 0]))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    faces = faces[order]
    samples = samples[order]
    if env.bounded:
        bounded = np.ones(len(faces), dtype=bool)
    else:
        bounded = shapely.distance(shapely.get_exterior_ring(faces),
                                   env.wall.exterior) > env.tolerance
    return faces, samples, np.asarray(bounded, dtype=bool), FaceRings(
        coords, ring_of, rank[ring_face], outer)


def _finish_regions(env: Environment, polys: np.ndarray, bounded: np.ndarray,
                    intervals: Intervals, obstacles: np.ndarray, quick: np.ndarray,
                    rings: Boundaries, face_rings: FaceRings) -> Regions:
    """The regions of the ordered faces ``polys``: sample points clear of every beam, and the
    obstacles each region really encloses.

    GEOS polygonize drops "cut edges" (beam pieces with the same region on both sides), so a face
    polygon can show an obstacle as a hole although a beam cuts the region from that obstacle to
    the outside, which makes the region simply connected after all. Those pieces are collected
    here per region and taken into account.
    """
    cut = np.flatnonzero(intervals.right == intervals.left)
    cut_face = intervals.right[cut]
    cut_a, cut_b = intervals.start[cut], intervals.end[cut]
    # what a sample point keeps clear of: the face's rings and the cuts inside it
    walls = Boundaries.of(np.concatenate([rings.a, cut_a]), np.concatenate([rings.b, cut_b]),
                          np.concatenate([rings.face, cut_face]), len(polys))
    view = _content_box(env)
    want = SAMPLE_CLEARANCE * env.diameter
    shapes = polys.copy()
    if not bounded.all():
        # regions reaching infinity: sample near what the user drew, not by the virtual wall
        clipped = shapely.intersection(polys[~bounded], view)
        shapes[~bounded] = np.where(shapely.is_empty(clipped), polys[~bounded], clipped)
        quick = quick.copy()
        quick[~bounded] = shapely.point_on_surface(shapes[~bounded])
    samples = shapely.get_coordinates(quick)
    clear = clearances(walls, samples)
    crowded = np.flatnonzero(clear < want)
    cuts_of: dict[int, list[int]] = {}
    for k, f in zip(cut.tolist(), cut_face.tolist(), strict=True):
        cuts_of.setdefault(f, []).append(k)
    if len(crowded):
        slits = {f: np.stack([intervals.start[cuts_of[f]], intervals.end[cuts_of[f]]], axis=1)
                 for f in crowded.tolist() if f in cuts_of}
        roomier_samples(shapes, walls, slits, want, crowded, samples, clear)
    encloses, hole_count = enclosures(env, face_rings, cut_face, cut_a, cut_b, obstacles)
    return Regions(polys, samples, bounded, clear, encloses, hole_count)


def _content_box(env: Environment) -> Polygon:
    """Around what the user drew: for unbounded environments, where sample points belong."""
    xmin, ymin, xmax, ymax = env.wall.bounds
    if env.bounded:
        return env.wall
    shrink = UNBOUNDED_MARGIN * env.diameter - 0.5 * env.diameter
    return shapely.box(xmin + shrink, ymin + shrink, xmax - shrink, ymax - shrink)


def _sides(polys: np.ndarray, rings: Boundaries, a0: np.ndarray,
           a1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The regions right and left of each interval ``a0 → a1``.

    Region polygons are oriented so that their interior lies left of every ring segment, and
    noding gives ring segments the very coordinates of the beam pieces; so a piece found as a ring
    segment ``a0 → a1`` has that ring's region on its left, found as ``a1 → a0`` on its right.
    A piece in no ring is one GEOS polygonize drops: a dangling beam, or a cut with one region on
    both sides. It lies inside that region's polygon, and so does its middle.
    """
    n = len(a0)
    ends = np.ascontiguousarray(np.concatenate([a0, a1]), dtype=np.float64)
    first, vid = vertex_ids(ends)
    big = int(vid.max()) + 1
    ia, ib = vid[:n], vid[n:]
    # ring segments as pairs of interval ends (a ring segment between other points, an
    # obstacle's side, is no interval's)
    known = ends.view(np.complex128).ravel()[first]  # sorted, as vertex_ids numbers them
    sa, sb = _number_of(known, rings.a), _number_of(known, rings.b)
    on = (sa >= 0) & (sb >= 0)
    keys = sa[on] * big + sb[on]
    order = np.argsort(keys)
    keys, faces = keys[order], rings.face[on][order]

    def face_of(k: np.ndarray) -> np.ndarray:
        pos = np.clip(np.searchsorted(keys, k), 0, max(len(keys) - 1, 0))
        found = (keys[pos] == k) if len(keys) else np.zeros(len(k), dtype=bool)
        return np.where(found, faces[pos] if len(keys) else -1, -1)

    left = face_of(ia * big + ib)
    right = face_of(ib * big + ia)
    lost = np.flatnonzero((left < 0) | (right < 0))
    if len(lost):
        mids = shapely.points((a0[lost] + a1[lost]) / 2)
        tree = shapely.STRtree(polys)
        inside = np.full(len(lost), -1, dtype=np.int64)
        p_idx, r_idx = _points_in(tree, polys, mids)
        inside[p_idx] = r_idx
        for k in np.flatnonzero(inside < 0).tolist():  # pragma: no cover - GEOS precision
            inside[k] = int(tree.nearest(mids[k]))
        right[lost] = np.where(right[lost] < 0, inside, right[lost])
        left[lost] = np.where(left[lost] < 0, inside, left[lost])
    return right, left


def _number_of(known: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The index of each point in the sorted complex numbers ``known``, or -1."""
    keys = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
    pos = np.minimum(np.searchsorted(known, keys), len(known) - 1)
    return np.where(known[pos] == keys, pos, -1)


def _points_in(tree: shapely.STRtree, polys: np.ndarray,
               points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (point, polygon) with the point inside, testing bounding-box candidates exactly.

    STRtree's own predicate test does not prepare the tree's polygons, and regions can have
    thousands of vertices; prepared polygons make each test logarithmic instead of linear.
    """
    p_idx, r_idx = tree.query(points)
    shapely.prepare(polys[unique_values(r_idx)])  # only the candidates: preparing takes time
    inside = shapely.contains(polys[r_idx], points[p_idx])
    return p_idx[inside], r_idx[inside]


def _intervals(env: Environment, noding: Noding, polys: np.ndarray,
               rings: Boundaries) -> Intervals:
    """The beams' noded pieces, oriented and counted along their beams, with their sides."""
    coords, bi = noding.beam_pieces() if env.beams else (np.zeros((0, 2, 2)), np.zeros(0, int))
    if len(bi) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Intervals(env.beams, empty, np.zeros((0, 2)), np.zeros((0, 2)), empty, empty, empty)
    beams = env.beams
    bp = np.array([b.p for b in beams], dtype=float)
    bq = np.array([b.q for b in beams], dtype=float)
    bu = (bq - bp) / np.hypot(*(bq - bp).T)[:, None]
    t = np.einsum("kij,kj->ki", coords - bp[bi][:, None, :], bu[bi])
    flip = t[:, 0] > t[:, 1]
    a0 = np.where(flip[:, None], coords[:, 1], coords[:, 0])
    a1 = np.where(flip[:, None], coords[:, 0], coords[:, 1])
    order = np.lexsort((t.min(axis=1), bi))
    bi, a0, a1 = bi[order], a0[order], a1[order]
    right, left = _sides(polys, rings, a0, a1)
    n = len(bi)
    first = np.r_[True, bi[1:] != bi[:-1]]
    rank = np.arange(n) - np.maximum.accumulate(np.where(first, np.arange(n), 0))
    return Intervals(beams, bi, a0, a1, right, left, rank)
