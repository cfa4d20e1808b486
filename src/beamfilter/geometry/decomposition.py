"""Cutting the free space into regions and beams into intervals (docs/environments.md).

The wall, the obstacles' rings and the beams were noded once, at validation
(:mod:`beamfilter.geometry.noding`, which explains why that noding's topology is exact); here the
very same pieces are polygonized: the faces inside ``X`` are the regions and the beams' pieces are
the intervals, so a plan that validates decomposes.

Region ids ``r1, r2, …`` follow a deterministic rule: regions are ordered by the lowest-leftmost
vertex of their outer ring (smallest ``x``, then smallest ``y``), then by area, then by the
direction of the ring's edge leaving that vertex — all on coordinates normalised to the plan's
frame and rounded to the resolution, so that scaling or moving a plan keeps its ids.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from beamfilter.environment import (
    RESOLUTION,
    UNBOUNDED_MARGIN,
    Environment,
    Point2,
    noding_source,
    validate,
)
from beamfilter.errors import LocationError, UnknownNameError
from beamfilter.geometry.noding import Noding
from beamfilter.geometry.sample_points import clearances, roomier_samples

__all__ = ["SAMPLE_CLEARANCE", "Decomposition", "Interval", "Region", "decompose"]

#: Sample points keep at least this far (times the diameter) from every beam, wall and obstacle —
#: or, in a region too narrow for that, half the radius of the largest disc inside it.
SAMPLE_CLEARANCE = 1e-4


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
    #: Distance from ``sample`` to the nearest beam, wall or obstacle.
    clearance: float = 0.0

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
        return shapely.STRtree([o.shape for o in self.environment.obstacles])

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
        polys = np.array([r.polygon for r in self.regions], dtype=object)
        p_idx, r_idx = _points_in(self._region_tree, polys, pts)
        out[p_idx] = r_idx
        return out

    @property
    def sufficient(self) -> bool:
        """True when no region encloses an obstacle, so words determine homotopy
        (docs/homotopy-basis.md)."""
        return all(not r.encloses for r in self.regions)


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
    tol = env.tolerance
    noding = noding_of(env)
    obstacles = [o.shape for o in env.obstacles]
    faces = shapely.get_parts(shapely.polygonize(noding.pieces))
    faces, samples = _faces_in_free_space(env, faces, obstacles)
    faces, samples, bounded = _ordered_regions(env, faces, samples)
    intervals = _intervals(env, noding, faces, tol)
    regions = _finish_regions(env, faces, bounded, intervals, obstacles, samples)
    return Decomposition(env, regions, intervals)


def noding_of(env: Environment) -> Noding:
    """The noded linework of a resolved environment (noded afresh if it was edited since)."""
    if env.noding is not None and env.noding.source == noding_source(env):
        return env.noding
    again = validate(replace(env, resolved=False))
    assert again.noding is not None
    return again.noding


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
                     samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The regions' faces in the documented order, oriented (outer ring counterclockwise), with
    their GEOS interior points in the same order and whether each region is bounded.

    The order is computed on coordinates normalised to the plan's frame (its lower-left corner
    and diameter) and rounded to the resolution, so that a scaled or moved plan, whose crossing
    points round differently in the last digits, numbers its regions the same way.
    """
    if len(faces) == 0:
        return faces, samples, np.ones(0, dtype=bool)
    faces = shapely.orient_polygons(faces, exterior_cw=False)
    coords, owner = shapely.get_coordinates(shapely.get_exterior_ring(faces), return_index=True)
    xmin, ymin = env.wall.bounds[:2]
    unit = env.diameter
    norm = (coords - (xmin, ymin)) / unit
    cell = np.round(norm / RESOLUTION)
    # the closing vertex repeats the first one: never pick it
    last = np.r_[owner[1:] != owner[:-1], True]
    by_vertex = np.lexsort((norm[:, 1], norm[:, 0], cell[:, 1], cell[:, 0], last, owner))
    first = by_vertex[np.unique(owner[by_vertex], return_index=True)[1]]
    # regions sharing that vertex: the smaller first (areas rounded, as the coordinates are);
    # equal ones lie in disjoint angular sectors around it, told apart by the direction of the
    # edge leaving it counterclockwise
    area = np.round(shapely.area(faces) / unit**2 / RESOLUTION)
    step = norm[first + 1] - norm[first]
    angle = np.arctan2(step[:, 1], step[:, 0])
    order = np.lexsort((angle, area, cell[first, 1], cell[first, 0]))
    faces = faces[order]
    samples = samples[order]
    if env.bounded:
        bounded = np.ones(len(faces), dtype=bool)
    else:
        bounded = shapely.distance(shapely.get_exterior_ring(faces),
                                   env.wall.exterior) > env.tolerance
    return faces, samples, np.asarray(bounded, dtype=bool)


def _finish_regions(env: Environment, polys: np.ndarray, bounded: np.ndarray,
                    intervals: tuple[Interval, ...], obstacles: list[Polygon],
                    quick: np.ndarray) -> tuple[Region, ...]:
    """The regions of the ordered faces ``polys``: sample points clear of every beam, and the
    obstacles each region really encloses.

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
    want = SAMPLE_CLEARANCE * env.diameter
    shapes = polys.copy()
    if not bounded.all():
        # regions reaching infinity: sample near what the user drew, not by the virtual wall
        clipped = shapely.intersection(polys[~bounded], view)
        shapes[~bounded] = np.where(shapely.is_empty(clipped), polys[~bounded], clipped)
        quick = quick.copy()
        quick[~bounded] = shapely.point_on_surface(shapes[~bounded])
    edges = shapely.boundary(polys)
    clear = clearances(edges, quick, inner)
    samples = shapely.get_coordinates(quick)
    crowded = np.flatnonzero(clear < want)
    if len(crowded):
        roomier_samples(shapes, edges, inner, want, crowded, samples, clear)
    obstacle_points = (shapely.STRtree(shapely.point_on_surface(np.array(obstacles, dtype=object)))
                       if obstacles else None)
    # most faces have no holes: ask GEOS once rather than each polygon for its interiors
    holey = (shapely.get_num_interior_rings(polys) > 0).tolist()
    out = []
    for k, (poly, (x, y), room, is_bounded, has_holes) in enumerate(zip(
            polys.tolist(), samples.tolist(), clear.tolist(), bounded.tolist(), holey,
            strict=True)):
        encloses: tuple[str, ...] = ()
        hole_count = 0
        if has_holes:
            holes, hole_count = _enclosing_holes(poly, inner.get(k, []))
            encloses = _obstacles_in(env, holes, obstacle_points)
        out.append(Region(id=f"r{k + 1}", index=k, polygon=poly, sample=(x, y),
                          bounded=is_bounded, encloses=encloses, hole_count=hole_count,
                          clearance=room))
    return tuple(out)


def _content_box(env: Environment) -> Polygon:
    """Around what the user drew: for unbounded environments, where sample points belong."""
    xmin, ymin, xmax, ymax = env.wall.bounds
    if env.bounded:
        return env.wall
    shrink = UNBOUNDED_MARGIN * env.diameter - 0.5 * env.diameter
    return shapely.box(xmin + shrink, ymin + shrink, xmax - shrink, ymax - shrink)


def _sides(polys: np.ndarray, a0: np.ndarray,
           a1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The regions right and left of each interval ``a0 → a1``.

    Region polygons are oriented so that their interior lies left of every ring segment, and
    noding gives ring segments the very coordinates of the beam pieces; so a piece found as a ring
    segment ``a0 → a1`` has that ring's region on its left, found as ``a1 → a0`` on its right.
    A piece in no ring is one GEOS polygonize drops: a dangling beam, or a cut with one region on
    both sides. It lies inside that region's polygon, and so does its middle.
    """
    n = len(a0)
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


def _enclosing_holes(face: Polygon, cuts: list[Interval]) -> tuple[list[Polygon], int]:
    """The face's holes that nothing joins to its outer ring, and how many holes the region has
    (those holes, counted once per group joined to each other).

    A hole is joined to a ring by a chain of beam pieces inside the region, or by touching it at
    a point (a node where beams cross): a loop around it would have to pass through that node,
    which is not in the region. The noding is exact, so joins are shared coordinates.
    """
    if not face.interiors:
        return [], 0
    rings = [face.exterior, *face.interiors]
    parent = list(range(len(rings) + len(cuts)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    owner: dict[Point2, int] = {}

    def join(pt: Point2, node: int) -> None:
        other = owner.setdefault(pt, node)
        if other != node:
            parent[find(node)] = find(other)

    for n, ring in enumerate(rings):
        for x, y in ring.coords:
            join((x, y), n)
    for k, iv in enumerate(cuts):
        join(iv.start, len(rings) + k)
        join(iv.end, len(rings) + k)
    outside = find(0)
    inner = [n for n in range(1, len(rings)) if find(n) != outside]
    return [Polygon(rings[n]) for n in inner], len({find(n) for n in inner})


def _obstacles_in(env: Environment, holes: list[Polygon],
                  obstacle_points: shapely.STRtree | None) -> tuple[str, ...]:
    """The obstacles inside the holes (``obstacle_points``: a tree of a point inside each)."""
    if not holes or obstacle_points is None:
        return ()
    _, inside = obstacle_points.query(np.array(holes, dtype=object), predicate="contains")
    return tuple(env.obstacles[k].id for k in sorted(set(inside.tolist())))


def _intervals(env: Environment, noding: Noding, polys: np.ndarray,
               tol: float) -> tuple[Interval, ...]:
    """The beams' noded pieces, oriented and counted along their beams, with their sides."""
    if not env.beams:
        return ()
    coords, bi = noding.beam_pieces()
    if len(bi) == 0:
        return ()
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
    right, left = _sides(polys, a0, a1)
    n = len(bi)
    first = np.r_[True, bi[1:] != bi[:-1]]
    rank = np.arange(n) - np.maximum.accumulate(np.where(first, np.arange(n), 0))
    starts = [(x, y) for x, y in a0.tolist()]
    ends = [(x, y) for x, y in a1.tolist()]
    return tuple(
        Interval(id=f"{b.id}.{kk}", beam=b.id, label=b.label, directed=b.directed,
                 start=start, end=end, right=r, left=lft)
        for b, start, end, r, lft, kk in zip(
            [beams[i] for i in bi.tolist()], starts, ends, right.tolist(), left.tolist(),
            rank.tolist(), strict=True))
