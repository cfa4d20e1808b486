"""Sample paths: an embedding of the region graph ``G`` in the free space (paper Sec. 5.3,
docs/homotopy-basis.md).

For every edge ``e`` of ``G``, :func:`edge_paths` gives a polyline from the sample point of region
``e.source`` to the sample point of ``e.target`` that stays inside those two regions and crosses
exactly one beam, exactly once: ``e``'s own interval, at its midpoint, in ``e``'s direction. The
crossing words of these paths with the imaginary rays of docs/homotopy-basis.md are what the general
method maps walks of ``G`` to. :func:`region_path` joins two points of one region without crossing
any beam, and :func:`walk_path` concatenates both kinds into the picture of a walk (the paper's Fig.
22b).

How a path inside a region is found:

1. The region's *corridor* ``F``: the region's polygon shrunk by a clearance ``c``, minus the
   beam pieces that lie inside it (dangling beams and cut pieces with the region on both sides,
   which the polygon does not show) thickened by ``c``. A path in ``F`` keeps ``c`` away from every
   beam, obstacle and wall.
2. ``F`` is triangulated (constrained Delaunay, so the triangles cover ``F`` exactly), the
   triangles' adjacency is searched for a shortest chain from the triangle of ``a`` to that of
   ``b``, and the chain is pulled tight (the funnel algorithm) into a polyline.
3. ``c`` starts at a fraction of the environment's size and is halved while the two points are
   too close to the boundary for it or ``F`` splits them apart (a narrow passage); the result is
   checked against the beams and the free space before it is returned.

The crossing at an interval's midpoint ``m`` is the straight stub across the beam between the two
points at distance ``s`` on either side of ``m``, where ``s`` is half the distance from ``m`` to
everything else (other beams, this interval's ends, obstacles, walls), so the stub crosses nothing
else. The path of the edge going back over the same interval is the same polyline reversed, so the
two edges' crossing words are inverse to each other.

Results are cached per decomposition and per graph; the first call on a large environment costs a
triangulation per region.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from beamfilter.caching import cached_on
from beamfilter.environment import Point2
from beamfilter.errors import LocationError, SamplePathError
from beamfilter.geometry.decomposition import Decomposition, Interval
from beamfilter.graph.region_graph import RegionGraph

__all__ = [
    "TriangulatedPolygon",
    "crossing_stub",
    "edge_paths",
    "region_path",
    "sample_connector",
    "walk_path",
]

#: The largest clearance tried, times the environment's diameter.
TOP_CLEARANCE = 0.01
#: The smallest clearance tried, times the environment's tolerance. Far below the tolerance, but
#: regions that small only arise where beams almost meet in a point, and a path must still exist.
MIN_CLEARANCE = 1e-3
# Vertices per quarter circle of the corridors' rounded corners: a coarse corridor triangulates
# into few triangles, and its chords still keep more than 90% of the clearance.
_QUAD_SEGS = 4


# --------------------------------------------------------------------------------------------
# Public functions


def edge_paths(graph: RegionGraph) -> tuple[tuple[Point2, ...], ...]:
    """One sample path per edge of ``G``, in the order of ``graph.edges``.

    Each path starts at the sample point of the edge's source region, ends at the sample point of
    its target region, stays inside those two regions and crosses exactly the edge's interval,
    once, at its midpoint, from the source side to the target side.

    Parameters
    ----------
    graph
        The region graph.

    Returns
    -------
    tuple of polylines
        ``paths[k]`` belongs to ``graph.edges[k]``.

    Raises
    ------
    SamplePathError
        If some region's points can only be joined through a passage narrower than the
        environment's tolerance.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate import polyline_crossings
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> d = decompose(env)
    >>> g = region_graph(d)
    >>> paths = edge_paths(g)
    >>> paths[0][0] == d.regions[g.edges[0].source].sample
    True
    >>> [str(c.observation) for c in polyline_crossings(d, paths[0])]
    ['a']
    >>> paths[1] == paths[0][::-1]
    True
    """
    return cached_on(graph, _edge_paths)


def _edge_paths(graph: RegionGraph) -> tuple[tuple[Point2, ...], ...]:
    sampler = _sampler(graph.decomposition)
    by_interval = {iv.id: iv for iv in graph.decomposition.intervals}
    out = []
    for e in graph.edges:
        right_to_left = sampler.interval_path(by_interval[e.interval])
        out.append(right_to_left if e.forward else right_to_left[::-1])
    return tuple(out)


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


def _join(pieces: Sequence[Sequence[Point2]]) -> tuple[Point2, ...]:
    out: list[Point2] = list(pieces[0]) if pieces else []
    for piece in pieces[1:]:
        out.extend(piece[1:] if out and piece and piece[0] == out[-1] else piece)
    return tuple(out)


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


def walk_path(graph: RegionGraph, edge_indices: Sequence[int], start: Point2 | None = None,
              end: Point2 | None = None) -> tuple[Point2, ...]:
    """The polyline of a walk of ``G``: the sample paths of its edges, joined end to end.

    With ``start`` the path begins there (joined to the first region's sample point inside that
    region), with ``end`` it finishes there; otherwise it begins and ends at sample points.

    Parameters
    ----------
    graph
        The region graph.
    edge_indices
        Indices into ``graph.edges``; each edge must start where the previous one ends.
    start, end
        Optional end points, in the walk's first and last region.

    Returns
    -------
    tuple of points

    Raises
    ------
    ValueError
        If consecutive edges do not meet, or an empty walk has ``start`` and ``end`` in different
        regions.
    LocationError
        If ``start`` or ``end`` is not in the walk's first or last region.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate import polyline_crossings
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> d = decompose(env)
    >>> g = region_graph(d)
    >>> path = walk_path(g, [1, 0], start=(1, 0.5), end=(1, 1.5))   # r1 -> r2 -> r1
    >>> [str(c.observation) for c in polyline_crossings(d, path)], path[0], path[-1]
    (["a'", 'a'], (1.0, 0.5), (1.0, 1.5))
    """
    d = graph.decomposition
    edges = [graph.edges[int(k)] for k in edge_indices]
    for k in range(1, len(edges)):
        if edges[k - 1].target != edges[k].source:
            raise ValueError(
                f"edge {edge_indices[k]} starts in {graph.region_ids[edges[k].source]} but edge "
                f"{edge_indices[k - 1]} ends in {graph.region_ids[edges[k - 1].target]}")
    if not edges:
        if start is None and end is None:
            return ()
        if start is None or end is None:
            point = _point(start if start is not None else end)  # type: ignore[arg-type]
            return (point,)
        s, t = _point(start), _point(end)
        r = d.locate(*s).index
        if d.locate(*t).index != r:
            raise ValueError(f"an empty walk cannot go from {s} to {t}: different regions")
        # through the sample point, as the classes are computed (the direct path may wind
        # differently in a region that is not simply connected)
        return _join([sample_connector(d, r, s), sample_connector(d, r, t, leaving=True)])
    paths = edge_paths(graph)
    pieces: list[tuple[Point2, ...]] = []
    if start is not None:
        pieces.append(sample_connector(d, edges[0].source, _point(start)))
    pieces.extend(paths[int(k)] for k in edge_indices)
    if end is not None:
        pieces.append(sample_connector(d, edges[-1].target, _point(end), leaving=True))
    return _join(pieces)


# --------------------------------------------------------------------------------------------
# Implementation


def _point(p: Sequence[float]) -> Point2:
    return (float(p[0]), float(p[1]))


def _sampler(d: Decomposition) -> _Sampler:
    return cached_on(d, _Sampler)


class TriangulatedPolygon:
    """A polygon (holes allowed) cut into constrained Delaunay triangles, for paths inside it.

    The triangles cover the polygon exactly, so a chain of adjacent triangles from the one of
    ``a`` to the one of ``b`` is a corridor inside the polygon; :meth:`paths` pulls it tight.

    Parameters
    ----------
    polygon
        A shapely ``Polygon``.

    Examples
    --------
    >>> from shapely.geometry import Polygon
    >>> room = Polygon([(0, 0), (4, 0), (4, 4), (0, 4)], [[(1, 1), (3, 1), (3, 3), (1, 3)]])
    >>> tight, _ = TriangulatedPolygon(room).paths((2, 0.5), (2, 3.5))
    >>> tight[0], tight[-1], room.covers(LineString(tight))   # around the hole
    ((2, 0.5), (2, 3.5), True)
    """

    def __init__(self, polygon: Polygon) -> None:
        tri_geoms = np.array(shapely.get_parts(shapely.constrained_delaunay_triangles(polygon)))
        self.triangles = shapely.get_coordinates(tri_geoms).reshape(-1, 4, 2)[:, :3, :]
        self.polys = tri_geoms
        self.tree = shapely.STRtree(tri_geoms)
        self.graph = _dual_graph(self.triangles)

    def paths(self, a: Point2, b: Point2) -> list[tuple[Point2, ...]]:
        """The funnel-tightened path and, as a fallback, the plain chain of edge midpoints.

        Empty when ``a`` or ``b`` is outside the polygon or they are in different parts of it.
        """
        tris, tree, graph, polys = self.triangles, self.tree, self.graph, self.polys
        ta, tb = _triangle_of(tree, polys, a), _triangle_of(tree, polys, b)
        if ta < 0 or tb < 0:
            return []
        if ta == tb:
            return [(a, b)]
        try:
            chain = nx.shortest_path(graph, ta, tb, weight="weight")
        except nx.NetworkXNoPath:
            return []
        portals = [_portal(tris[chain[i]], tris[chain[i + 1]]) for i in range(len(chain) - 1)]
        mids = tuple([a, *[((lp[0] + rp[0]) / 2, (lp[1] + rp[1]) / 2) for lp, rp in portals], b])
        return [_funnel(a, b, portals), mids]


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


def _dual_graph(tris: np.ndarray) -> nx.Graph:
    """Triangles as nodes, joined when they share an edge, weighted by centroid distance."""
    g = nx.Graph()
    g.add_nodes_from(range(len(tris)))
    cent = tris.mean(axis=1)
    owner: dict[tuple[tuple[float, float], tuple[float, float]], int] = {}
    for t in range(len(tris)):
        vs = [(float(x), float(y)) for x, y in tris[t]]
        for i in range(3):
            u, v = vs[i], vs[(i + 1) % 3]
            key = (u, v) if u <= v else (v, u)
            other = owner.pop(key, None)
            if other is None:
                owner[key] = t
            else:
                w = float(np.hypot(*(cent[t] - cent[other])))
                g.add_edge(t, other, weight=w)
    return g


def _triangle_of(tree: shapely.STRtree, polys: np.ndarray, p: Point2) -> int:
    pt = Point(p)
    hits = tree.query(pt, predicate="intersects")
    if len(hits) == 0:
        return -1
    for h in hits.tolist():
        if polys[h].contains(pt):
            return int(h)
    return int(hits[0])


def _cross(o: Point2, a: Point2, b: Point2) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _portal(t0: np.ndarray, t1: np.ndarray) -> tuple[Point2, Point2]:
    """The shared edge of triangles ``t0 → t1`` as (left, right) seen when walking into ``t1``."""
    a = [(float(x), float(y)) for x, y in t0]
    b = {(float(x), float(y)) for x, y in t1}
    shared = [v for v in a if v in b]
    w = next(v for v in a if v not in b)
    u, v = shared[0], shared[1]
    # seen from the third vertex of t0, the counterclockwise end of the edge is on the left
    return (v, u) if _cross(w, u, v) > 0 else (u, v)


def _funnel(a: Point2, b: Point2, portals: list[tuple[Point2, Point2]]) -> tuple[Point2, ...]:
    """The shortest path from ``a`` to ``b`` through a chain of portals (the funnel algorithm)."""
    gates = [(a, a), *portals, (b, b)]
    path = [a]
    apex, left, right = a, a, a
    apex_i = left_i = right_i = 0
    i = 1
    while i < len(gates):
        lp, rp = gates[i]
        # tighten the right side: rp must not be to the right of the current right ray
        if _cross(apex, right, rp) >= 0:
            if apex == right or _cross(apex, left, rp) < 0:
                right, right_i = rp, i
            else:
                path.append(left)
                apex, apex_i = left, left_i
                left = right = apex
                left_i = right_i = apex_i
                i = apex_i + 1
                continue
        if _cross(apex, left, lp) <= 0:
            if apex == left or _cross(apex, right, lp) > 0:
                left, left_i = lp, i
            else:
                path.append(right)
                apex, apex_i = right, right_i
                left = right = apex
                left_i = right_i = apex_i
                i = apex_i + 1
                continue
        i += 1
    if path[-1] != b:
        path.append(b)
    return tuple(path)
