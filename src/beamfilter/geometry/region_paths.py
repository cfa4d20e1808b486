"""Paths inside one region of the decomposition, and the stubs that cross its intervals
(docs/homotopy-basis.md).

:func:`region_path` joins two points of one region without crossing any beam;
:func:`sample_connector` joins a point to its region's sample point; :func:`crossing_stub` is the
short straight piece across one interval, and :func:`interval_path` the path from the sample point
on an interval's right side, across it, to the sample point on its left side. The region graph's
sample paths (:mod:`beamfilter.graph.sample_paths`) are made of these.

How a path inside a region is found:

1. The region's *corridor* ``F``: the region's polygon shrunk by a clearance ``c``, minus the
   beam pieces that lie inside it (dangling beams and cut pieces with the region on both sides,
   which the polygon does not show) thickened by ``c``. A path in ``F`` keeps ``c`` away from every
   beam, obstacle and wall.
2. ``F`` is triangulated (:class:`~beamfilter.geometry.triangulation.TriangulatedPolygon`), the
   triangles' adjacency is searched for a shortest chain from the triangle of ``a`` to that of
   ``b``, and the chain is pulled tight (the funnel algorithm) into a polyline.
3. ``c`` starts at a fraction of the environment's size and is halved while the two points are
   too close to the boundary for it or ``F`` splits them apart (a narrow passage); the result is
   checked against the beams and the free space before it is returned.

The crossing at an interval's midpoint ``m`` is the straight stub across the beam between the two
points at distance ``s`` on either side of ``m``, where ``s`` is half the distance from ``m`` to
everything else (other beams, this interval's ends, obstacles, walls), so the stub crosses nothing
else. The path back over the same interval is the same polyline reversed, so the two crossings'
words are inverse to each other.

Results are kept per decomposition (:func:`~beamfilter.caching.cached_on`); the first call on a
large environment costs a triangulation per region.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from beamfilter.caching import cached_on
from beamfilter.environment import Point2
from beamfilter.errors import LocationError, SamplePathError
from beamfilter.geometry.decomposition import Decomposition, Interval
from beamfilter.geometry.triangulation import TriangulatedPolygon

__all__ = [
    "MIN_CLEARANCE",
    "TOP_CLEARANCE",
    "crossing_stub",
    "interval_path",
    "region_path",
    "sample_connector",
]

#: The largest clearance tried, times the environment's diameter.
TOP_CLEARANCE = 0.01

#: The smallest clearance tried, times the environment's tolerance. Far below the tolerance, but
#: regions that small only arise where beams almost meet in a point, and a path must still exist.
MIN_CLEARANCE = 1e-3

# Vertices per quarter circle of the corridors' rounded corners: a coarse corridor triangulates
# into few triangles, and its chords still keep more than 90% of the clearance.
_QUAD_SEGS = 4


def region_path(d: Decomposition, region_index: int, a: Point2, b: Point2) -> tuple[Point2, ...]:
    """A polyline from ``a`` to ``b`` inside one region, crossing no beam.

    Parameters
    ----------
    d
        The decomposition.
    region_index
        Index of the region (``d.regions[region_index]``).
    a, b
        Two points strictly inside that region, off every beam.

    Returns
    -------
    tuple of points
        Starting with ``a`` and ending with ``b``.

    Raises
    ------
    LocationError
        If ``a`` or ``b`` is not in that region.
    SamplePathError
        If the points are joined only through a passage narrower than the tolerance.

    Examples
    --------
    >>> from beamfilter.environment import Environment, Obstacle
    >>> from beamfilter.geometry.decomposition import decompose
    >>> env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
    ...                   obstacles=(Obstacle("o1", ((2, 4), (8, 4), (8, 6), (2, 6))),))
    >>> d = decompose(env)
    >>> path = region_path(d, 0, (5, 2), (5, 8))   # around the obstacle
    >>> path[0], path[-1], len(path) > 2
    ((5.0, 2.0), (5.0, 8.0), True)
    >>> env.free_space.covers(LineString(path))
    True
    """
    return _sampler(d).path(region_index, _point(a), _point(b))


def sample_connector(d: Decomposition, region_index: int, point: Point2, *,
                     leaving: bool = False) -> tuple[Point2, ...]:
    """The connector between a point and its region's sample point (docs/homotopy-basis.md).

    Every path of a walk meets the regions' sample points, so the class of a path from ``x_0``
    to ``x_1`` is read along ``x_0 -> sample -> ... -> sample -> x_1``. In a region that is not
    simply connected the direct path between two of its points may wind differently, so both the
    class computation and the drawn paths go through the sample point with this one function.

    Parameters
    ----------
    d
        The decomposition.
    region_index
        Index of the region holding ``point``.
    point
        A point strictly inside that region, off every beam.
    leaving
        False: from ``point`` to the sample point; True: from the sample point to ``point``.

    Returns
    -------
    tuple of points

    Examples
    --------
    >>> from beamfilter.environment import Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> d = decompose(Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2))))
    >>> path = sample_connector(d, 0, (1, 1))
    >>> path[0], path[-1] == d.regions[0].sample
    ((1.0, 1.0), True)
    """
    sample = d.regions[region_index].sample
    if leaving:
        return region_path(d, region_index, sample, point)
    return region_path(d, region_index, point, sample)


def crossing_stub(d: Decomposition, interval: Interval) -> tuple[Point2, Point2]:
    """The two ends of the straight stub that crosses ``interval`` at its midpoint.

    The first end is on the beam's right side (in region ``interval.right``), the second on its
    left side; the stub crosses nothing but this interval.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),))
    >>> d = decompose(env)
    >>> right, left = crossing_stub(d, d.intervals[0])
    >>> right[0] > 2 > left[0], right[1] == left[1] == 1.0
    (True, True)
    """
    return _sampler(d).stub(interval)


def interval_path(d: Decomposition, interval: Interval) -> tuple[Point2, ...]:
    """The path from the sample point of ``interval``'s right region, across the interval at its
    midpoint (:func:`crossing_stub`), to the sample point of its left region.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> d = decompose(Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                           beams=(Beam("a", (2, 0), (2, 2), label="a"),)))
    >>> iv = d.intervals[0]
    >>> path = interval_path(d, iv)
    >>> path[0] == d.regions[iv.right].sample, path[-1] == d.regions[iv.left].sample
    (True, True)
    """
    return _sampler(d).interval_path(interval)


# --------------------------------------------------------------------------------------------
# Implementation


def _point(p: Sequence[float]) -> Point2:
    return (float(p[0]), float(p[1]))


def _sampler(d: Decomposition) -> _Sampler:
    return cached_on(d, _Sampler)


@dataclass
class _Corridor:
    """A region's corridor at one clearance, triangulated on first use."""

    shape: shapely.Geometry
    parts: list[Polygon]
    triangulated: list[TriangulatedPolygon] | None = None


class _Sampler:
    """Everything about sample paths of one decomposition, computed lazily and kept."""

    def __init__(self, d: Decomposition) -> None:
        self.d = d
        env = d.environment
        self.tol = env.tolerance
        top = TOP_CLEARANCE * env.diameter
        low = MIN_CLEARANCE * self.tol
        self.ladder = [top / 2**k for k in range(64) if top / 2**k >= low] or [low]
        cuts: dict[int, list[Interval]] = {}
        for iv in d.intervals:
            if iv.right == iv.left:
                cuts.setdefault(iv.right, []).append(iv)
        self.cuts = {r: shapely.multilinestrings([[iv.start, iv.end] for iv in ivs])
                     for r, ivs in cuts.items()}
        self.corridors: dict[tuple[int, int], _Corridor] = {}
        self.stubs: dict[str, tuple[Point2, Point2]] = {}
        self.interval_paths: dict[str, tuple[Point2, ...]] = {}
        self.boundaries = [shapely.boundary(r.polygon) for r in d.regions]
        for b in self.boundaries:
            shapely.prepare(b)
        shapely.prepare(env.free_space)

    # --- points and clearances ---------------------------------------------------------------

    def clearance(self, region: int, p: Point2) -> float:
        """How far ``p`` is from the region's boundary and the beams inside it (0 if outside)."""
        poly = self.d.regions[region].polygon
        pt = Point(p)
        if not poly.contains(pt):
            return 0.0
        dist = float(self.boundaries[region].distance(pt))
        cut = self.cuts.get(region)
        if cut is not None:
            dist = min(dist, float(cut.distance(pt)))
        return dist

    # --- corridors ---------------------------------------------------------------------------

    def corridor(self, region: int, k: int) -> _Corridor:
        key = (region, k)
        c = self.corridors.get(key)
        if c is None:
            width = self.ladder[k]
            shape = self.d.regions[region].polygon.buffer(-width, quad_segs=_QUAD_SEGS)
            cut = self.cuts.get(region)
            if cut is not None and not shape.is_empty:
                shape = shape.difference(cut.buffer(width, quad_segs=_QUAD_SEGS))
            parts = [g for g in shapely.get_parts(shape) if g.geom_type == "Polygon"
                     and not g.is_empty]
            for g in parts:
                shapely.prepare(g)
            c = _Corridor(shape, parts)
            self.corridors[key] = c
        return c

    def _part_of(self, corridor: _Corridor, p: Point2) -> int:
        pt = Point(p)
        for n, part in enumerate(corridor.parts):
            if part.contains(pt):
                return n
        return -1

    # --- paths -------------------------------------------------------------------------------

    def path(self, region: int, a: Point2, b: Point2) -> tuple[Point2, ...]:
        d = self.d
        if not 0 <= region < len(d.regions):
            raise IndexError(f"no region with index {region} (there are {len(d.regions)})")
        rid = d.regions[region].id
        ca, cb = self.clearance(region, a), self.clearance(region, b)
        for p, cl in ((a, ca), (b, cb)):
            if cl <= 0:
                raise LocationError(p, f"is not strictly inside region {rid} (off its beams)")
        if a == b:
            return (a, b)
        room = min(ca, cb) / 2
        if self._straight_ok(region, a, b, min(room, self.ladder[0])):
            return (a, b)
        for k in range(len(self.ladder)):
            if self.ladder[k] > room:
                continue
            corridor = self.corridor(region, k)
            na, nb = self._part_of(corridor, a), self._part_of(corridor, b)
            if na < 0 or na != nb:
                continue
            for candidate in self._corridor_paths(corridor, na, a, b):
                if self._valid(region, candidate, self.ladder[k] / 2):
                    return candidate
        raise SamplePathError(
            f"no path found inside region {rid} from {a} to {b}: they are joined only through a "
            f"passage narrower than {2 * self.ladder[-1]:g}, or lie too close to its boundary")

    def _corridor_paths(self, corridor: _Corridor, n: int, a: Point2,
                        b: Point2) -> list[tuple[Point2, ...]]:
        """The funnel-tightened path and, as a fallback, the plain chain of edge midpoints."""
        if corridor.triangulated is None:
            corridor.triangulated = [TriangulatedPolygon(part) for part in corridor.parts]
        return corridor.triangulated[n].paths(a, b)

    def _straight_ok(self, region: int, a: Point2, b: Point2, clearance: float) -> bool:
        """Whether the straight segment keeps ``clearance`` from the region's boundary and cuts."""
        line = LineString([a, b])
        if not self.d.regions[region].polygon.contains(line):
            return False
        if float(self.boundaries[region].distance(line)) < clearance:
            return False
        cut = self.cuts.get(region)
        return cut is None or float(cut.distance(line)) >= clearance

    def _valid(self, region: int, path: tuple[Point2, ...], clearance: float) -> bool:
        """The path stays in free space and keeps ``clearance`` (at most twice the tolerance)
        off every beam, so it stays in the region."""
        if len(path) < 2:
            return True
        line = LineString(path)
        env = self.d.environment
        if not env.free_space.covers(line):
            return False
        if self.d.intervals and len(self.d.interval_tree.query(
                line, predicate="dwithin", distance=min(clearance, 2 * self.tol))):
            return False
        return bool(self.d.regions[region].polygon.covers(line))

    # --- crossings ---------------------------------------------------------------------------

    def stub(self, iv: Interval) -> tuple[Point2, Point2]:
        got = self.stubs.get(iv.id)
        if got is not None:
            return got
        d = self.d
        env = d.environment
        m = iv.midpoint
        pt = Point(m)
        others = [LineString([o.start, o.end]) for o in d.intervals if o.id != iv.id]
        dist = min([float(env.free_space.boundary.distance(pt)),
                    math.dist(m, iv.start), math.dist(m, iv.end)]
                   + [float(x) for x in shapely.distance(pt, np.array(others, dtype=object))])
        s = min(dist / 2, self.ladder[0] * 4)
        bx, by = iv.end[0] - iv.start[0], iv.end[1] - iv.start[1]
        n = math.hypot(bx, by)
        ux, uy = bx / n, by / n
        right = (m[0] + s * uy, m[1] - s * ux)
        left = (m[0] - s * uy, m[1] + s * ux)
        got = (right, left)
        self.stubs[iv.id] = got
        return got

    def interval_path(self, iv: Interval) -> tuple[Point2, ...]:
        """Sample point of the right region → across ``iv`` → sample point of the left one."""
        got = self.interval_paths.get(iv.id)
        if got is not None:
            return got
        right, left = self.stub(iv)
        d = self.d
        first = self.path(iv.right, d.regions[iv.right].sample, right)
        second = self.path(iv.left, left, d.regions[iv.left].sample)
        got = tuple(first) + tuple(second)
        self.interval_paths[iv.id] = got
        return got
