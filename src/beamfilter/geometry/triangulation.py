"""Paths inside a polygon through its constrained Delaunay triangulation (the funnel algorithm).

:class:`TriangulatedPolygon` cuts a polygon (holes allowed) into triangles that cover it exactly;
a shortest chain of adjacent triangles between two points is a corridor inside the polygon, and
the funnel algorithm pulls it tight into a polyline. :mod:`beamfilter.geometry.region_paths`
uses it for paths inside one region, the loop drawings of the homotopy classes for paths around
obstacles.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from beamfilter.environment import Point2

__all__ = ["TriangulatedPolygon"]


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
    >>> from shapely.geometry import LineString, Polygon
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
