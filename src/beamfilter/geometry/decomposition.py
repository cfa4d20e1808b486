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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from beamfilter.environment import UNBOUNDED_MARGIN, Environment, Point2, validate
from beamfilter.errors import LocationError

__all__ = ["Decomposition", "Interval", "Region", "decompose"]

#: Snapped beam ends are pushed this many tolerances past what they touch before noding.
_PUSH = 8.0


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
            raise LocationError((x, y), "is outside the workspace W")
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
        p_idx, r_idx = self._region_tree.query(pts, predicate="within")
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
    touching = shapely.STRtree(rings + [b.segment for b in env.beams])
    beam_lines = [_pushed(b.p, b.q, tol, touching) for b in env.beams]
    noded = shapely.unary_union(np.array(rings + beam_lines, dtype=object))
    pieces = shapely.get_parts(noded)
    faces = shapely.get_parts(shapely.polygonize(pieces))
    faces = _faces_in_free_space(env, faces, obstacles)
    regions = _ordered_regions(env, faces)
    intervals = _intervals(env, pieces, regions, tol)
    regions = _finish_regions(env, regions, intervals, obstacles)
    return Decomposition(env, regions, intervals)


def _pushed(p: Point2, q: Point2, tol: float, touching: shapely.STRtree) -> LineString:
    """The beam segment with each end that touches something pushed ``_PUSH * tol`` past it."""
    length = math.dist(p, q)
    ux, uy = (q[0] - p[0]) / length, (q[1] - p[1]) / length
    push = _PUSH * tol

    def touches(pt: Point2) -> bool:
        # the beam itself is always within reach of its own end; anything else counts
        return len(touching.query(Point(pt), predicate="dwithin", distance=2 * tol)) > 1

    a = (p[0] - push * ux, p[1] - push * uy) if touches(p) else p
    b = (q[0] + push * ux, q[1] + push * uy) if touches(q) else q
    return LineString([a, b])


def _faces_in_free_space(env: Environment, faces: np.ndarray, obstacles: list[Polygon]) -> list:
    if len(faces) == 0:
        return []
    samples = shapely.point_on_surface(faces)
    keep = shapely.within(samples, env.wall)
    if obstacles:
        tree = shapely.STRtree(obstacles)
        inside, _ = tree.query(samples, predicate="within")
        keep[inside] = False
    return [f for f, k in zip(faces, keep, strict=True) if k]


def _ordered_regions(env: Environment, faces: list) -> tuple[Region, ...]:
    lows = []
    for f in faces:
        coords = shapely.get_coordinates(f.exterior)
        k = int(np.lexsort((coords[:, 1], coords[:, 0]))[0])
        lows.append((float(coords[k, 0]), float(coords[k, 1]), float(f.area)))
    order = sorted(range(len(faces)), key=lows.__getitem__)
    wall_ring = env.wall.exterior
    regions = []
    for k, i in enumerate(order):
        f = faces[i]
        bounded = env.bounded or f.exterior.distance(wall_ring) > env.tolerance
        regions.append(Region(id=f"r{k + 1}", index=k, polygon=f, sample=(0.0, 0.0),
                              bounded=bounded, encloses=()))
    return tuple(regions)


def _finish_regions(env: Environment, regions: tuple[Region, ...],
                    intervals: tuple[Interval, ...],
                    obstacles: list[Polygon]) -> tuple[Region, ...]:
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
    out = []
    for r in regions:
        cuts = inner.get(r.index, [])
        near = r.polygon if r.bounded else r.polygon.intersection(view)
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


def _sample_point(face: Polygon, cuts: list[Interval], tol: float) -> Point2:
    """A point strictly inside the region: inside the face and away from its inner beams."""
    if face.geom_type != "Polygon":  # a clipped unbounded region: use its largest piece
        face = max(shapely.get_parts(face), key=lambda g: g.area)
    pt = shapely.point_on_surface(face)
    if not cuts:
        return (pt.x, pt.y)
    lines = shapely.multilinestrings([[iv.start, iv.end] for iv in cuts])
    if lines.distance(pt) > 1000 * tol:
        return (pt.x, pt.y)
    width = max(1000 * tol, 1e-3 * math.sqrt(face.area))
    rest = face.difference(lines.buffer(width))
    parts = sorted(shapely.get_parts(rest), key=lambda g: -g.area)
    if parts:
        pt = shapely.point_on_surface(parts[0])
    return (pt.x, pt.y)


def _enclosing_holes(face: Polygon, cuts: list[Interval], tol: float) -> list[Polygon]:
    """The face's holes that no chain of inner beam pieces joins to its outer ring."""
    if not face.interiors:
        return []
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
            pt = Point(end)
            for n, ring in enumerate(rings):
                if ring.distance(pt) <= 2 * tol:
                    union(node, n)
    outside = find(0)
    return [Polygon(h) for n, h in enumerate(face.interiors, start=1) if find(n) != outside]


def _obstacles_in(env: Environment, holes: list[Polygon],
                  obstacles: list[Polygon]) -> tuple[str, ...]:
    if not holes:
        return ()
    out = []
    for o, shape in zip(env.obstacles, obstacles, strict=True):
        pt = shape.representative_point()
        if any(h.contains(pt) for h in holes):
            out.append(o.id)
    return tuple(out)


def _intervals(env: Environment, pieces: np.ndarray, regions: Sequence[Region],
               tol: float) -> tuple[Interval, ...]:
    if not env.beams or len(pieces) == 0:
        return ()
    beams = env.beams
    segs = [b.segment for b in beams]
    beam_tree = shapely.STRtree(segs)
    mids = shapely.line_interpolate_point(pieces, 0.5, normalized=True)
    tiny = tol * 1e-3
    piece_idx, beam_idx = beam_tree.query(mids, predicate="dwithin", distance=tiny)
    found: dict[int, list[tuple[float, Point2, Point2]]] = {}
    for pi, bi in zip(piece_idx.tolist(), beam_idx.tolist(), strict=True):
        coords = shapely.get_coordinates(pieces[pi])
        if len(coords) != 2:
            continue
        b = beams[bi]
        a0, a1 = (float(coords[0][0]), float(coords[0][1])), (float(coords[1][0]),
                                                                float(coords[1][1]))
        if segs[bi].distance(Point(a0)) > tiny or segs[bi].distance(Point(a1)) > tiny:
            continue  # a piece of something else that passes near this beam's line
        ux, uy = b.direction
        t0 = (a0[0] - b.p[0]) * ux + (a0[1] - b.p[1]) * uy
        t1 = (a1[0] - b.p[0]) * ux + (a1[1] - b.p[1]) * uy
        if t0 > t1:
            a0, a1, t0, t1 = a1, a0, t1, t0
        found.setdefault(bi, []).append((t0, a0, a1))
    region_tree = shapely.STRtree([r.polygon for r in regions])
    out: list[Interval] = []
    rows = []
    for bi, b in enumerate(beams):
        for k, (_, a0, a1) in enumerate(sorted(found.get(bi, []))):
            rows.append((b, k, a0, a1))
    if not rows:
        return ()
    probes = []
    for b, _, a0, a1 in rows:
        ux, uy = b.direction
        mx, my = (a0[0] + a1[0]) / 2, (a0[1] + a1[1]) / 2
        eps = min(100 * tiny, math.dist(a0, a1) * 0.05)
        probes.append((mx + eps * uy, my - eps * ux))  # right of p→q
        probes.append((mx - eps * uy, my + eps * ux))  # left of p→q
    pts = shapely.points(np.array(probes))
    side = np.full(len(pts), -1, dtype=np.int64)
    pi, ri = region_tree.query(pts, predicate="within")
    side[pi] = ri
    for n, (b, k, a0, a1) in enumerate(rows):
        right, left = int(side[2 * n]), int(side[2 * n + 1])
        if right < 0 or left < 0:
            # GEOS precision: fall back to the nearest region of each probe
            right = right if right >= 0 else int(region_tree.nearest(pts[2 * n]))
            left = left if left >= 0 else int(region_tree.nearest(pts[2 * n + 1]))
        out.append(Interval(
            id=f"{b.id}.{k}", beam=b.id, label=b.label, directed=b.directed,
            start=a0, end=a1, right=right, left=left))
    return tuple(out)
