"""Free segments for new beams: components, shortest free segments, endpoint nudging.

A new beam is mounted at both ends: on an obstacle or on the outer wall (for the unbounded plane,
a ray "to the wall" runs to infinity; its length is measured to the box around the plan's
contents). Its interior must stay in the free space and keep clear of every obstacle.

Endpoints at an obstacle's or the wall's vertex are valid beams, but a vertex end is where the
decomposition is most fragile (see docs/advise.md, "Endpoints"); :func:`nudged` moves such an
end a little into an edge's interior, which callers try when the plan with the vertex end does not
decompose as the goal needs.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import nearest_points

from beamfilter.environment import Environment, Point2

__all__ = ["Component", "Mounts", "components", "free_segment", "nudged"]

#: An end within this many tolerances of a ring counts as mounted on it.
_CONTACT = 4.0
#: Free segments keep this many tolerances away from obstacles they do not end on.
_CLEARANCE = 50.0


@dataclass(frozen=True)
class Component:
    """Obstacles (and beams) chained together by beams; ``wall`` when joined to the wall."""

    obstacles: tuple[str, ...]
    beams: tuple[str, ...]
    wall: bool
    encloses_face: bool = False  # a beam-only component whose beams close a face (a hole)

    @property
    def name(self) -> str:
        if self.wall:
            return "wall"
        return "+".join(self.obstacles) if self.obstacles else "beams " + "+".join(self.beams)


@dataclass(frozen=True, eq=False)
class Mounts:
    """The geometry new beams are checked against, built once per plan."""

    env: Environment  # resolved

    @cached_property
    def shapes(self) -> tuple[Polygon, ...]:
        return tuple(o.shape for o in self.env.obstacles)

    @cached_property
    def tree(self) -> shapely.STRtree:
        return shapely.STRtree(list(self.shapes))

    @property
    def tol(self) -> float:
        return self.env.tolerance

    @cached_property
    def target_ring(self) -> LineString:
        """The outer wall; for the unbounded plane the box new rays are measured to."""
        env = self.env
        if env.bounded:
            return env.wall.exterior
        pts = [v for o in env.obstacles for v in o.polygon] + [
            e for b in env.beams for e in (b.p, b.q)]
        if not pts:
            pts = [(0.0, 0.0)]
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        pad = 0.1 * env.diameter
        return shapely.box(min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad).exterior

    @cached_property
    def region(self) -> Polygon:
        """Where beams may run: the wall (or the measuring box) minus the obstacles."""
        outer = Polygon(self.target_ring.coords)
        return Polygon(outer.exterior.coords, [s.exterior.coords for s in self.shapes])

    @cached_property
    def zone(self) -> Polygon:
        """:attr:`region` grown by the tolerance (ends on a ring must be covered), prepared."""
        zone = self.region.buffer(self.tol)
        shapely.prepare(zone)
        return zone

    @cached_property
    def _rings(self) -> dict[str, LineString]:
        return {o.id: s.exterior for o, s in zip(self.env.obstacles, self.shapes, strict=True)}

    def ring_of(self, mount: str | LineString) -> LineString:
        """The ring of an obstacle id, of ``"wall"``, the segment of ``"beam:ID"``; a line is
        its own ring (a loop of beams, say)."""
        if isinstance(mount, LineString):
            return mount
        if mount == "wall":
            return self.target_ring
        if mount.startswith("beam:"):
            return self.env.beam(mount[5:]).segment
        return self._rings[mount]

    def mount_at(self, point: Point2) -> str | None:
        """What a point is mounted on: an obstacle id, ``"wall"``, or ``None``."""
        pt = Point(point)
        reach = _CONTACT * self.tol
        for k in self.tree.query(pt, predicate="dwithin", distance=reach).tolist():
            return self.env.obstacles[k].id
        if self.target_ring.distance(pt) <= reach:
            return "wall"
        return None

    def is_free(self, p: Point2, q: Point2) -> bool:
        """Whether the segment ``p q`` runs inside the free space, clear of every obstacle and of
        the wall except near the ends mounted on them."""
        seg = LineString([p, q])
        length = seg.length
        clear = _CLEARANCE * self.tol
        if length <= 4 * clear:
            return False
        if not self.zone.covers(seg):
            return False
        on = {self.mount_at(p), self.mount_at(q)}
        # the end stretches may approach what they are mounted on (a beam leaving an edge at a
        # shallow angle); the rest keeps clear of everything
        core = _middle(p, q, 0.05 * length)
        assert core is not None
        for k in self.tree.query(seg, predicate="dwithin", distance=clear).tolist():
            near = core if self.env.obstacles[k].id in on else seg
            if near.distance(self.shapes[k]) <= clear:
                return False
        near = core if "wall" in on else seg
        return bool(near.distance(self.target_ring) > clear)


def _middle(p: Point2, q: Point2, trim: float) -> LineString | None:
    length = math.dist(p, q)
    if length <= 2 * trim:
        return None
    ux, uy = (q[0] - p[0]) / length, (q[1] - p[1]) / length
    return LineString([(p[0] + trim * ux, p[1] + trim * uy), (q[0] - trim * ux, q[1] - trim * uy)])


def components(env: Environment) -> list[Component]:
    """The components of obstacles, beams and the wall joined by beam contacts and crossings.

    Two features are joined when a beam ends on the other (within the snapping tolerance) or two
    beams cross or meet. The first component is the wall's.
    """
    obs = env.obstacles
    beams = env.beams
    n_o, n_b = len(obs), len(beams)
    wall = n_o + n_b
    rows: list[int] = []
    cols: list[int] = []
    mounts = Mounts(env)
    reach = _CONTACT * env.tolerance
    for k, b in enumerate(beams):
        for end in (b.p, b.q):
            pt = Point(end)
            for j in mounts.tree.query(pt, predicate="dwithin", distance=reach).tolist():
                rows.append(n_o + k)
                cols.append(j)
            if env.wall.exterior.distance(pt) <= reach:
                rows.append(n_o + k)
                cols.append(wall)
    if n_b > 1:
        segs = [b.segment for b in beams]
        tree = shapely.STRtree(segs)
        left, right = tree.query(segs, predicate="dwithin", distance=reach)
        rows += (n_o + left).tolist()
        cols += (n_o + right).tolist()
    links = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(wall + 1, wall + 1))
    _, label = connected_components(links, directed=False)
    groups: dict[int, list[int]] = {}
    for i, lab in enumerate(label.tolist()):
        groups.setdefault(lab, []).append(i)
    out: list[Component] = []
    for members in sorted(groups.values(), key=lambda m: (wall not in m, m)):
        os_ = tuple(obs[i].id for i in members if i < n_o)
        bs = tuple(beams[i - n_o].id for i in members if n_o <= i < wall)
        has_wall = wall in members
        face = False
        if not has_wall and not os_ and len(bs) >= 3:
            lines = shapely.unary_union([env.beam(b).segment for b in bs])
            face = len(shapely.get_parts(shapely.polygonize(shapely.get_parts(lines)))) > 0
        out.append(Component(os_, bs, has_wall, face))
    return out


def nearest_pair(ra: LineString, rb: LineString) -> tuple[Point2, Point2]:
    """The closest points of two rings; when the closest distance is reached along two parallel
    edges, the middle of that stretch (shapely gives one of its ends, often a vertex)."""
    pa, pb = nearest_points(ra, rb)
    p, q = (pa.x, pa.y), (pb.x, pb.y)
    d = math.dist(p, q)
    if d == 0:
        return p, q
    for ea in _edges_at(ra, p):
        for eb in _edges_at(rb, q):
            mid = _parallel_middle(ea, eb, p, q, d)
            if mid is not None:
                return mid
    return p, q


def _parallel_middle(ea: tuple[Point2, Point2], eb: tuple[Point2, Point2], p: Point2, q: Point2,
                     d: float) -> tuple[Point2, Point2] | None:
    (a0, a1), (b0, b1) = ea, eb
    ax, ay = a1[0] - a0[0], a1[1] - a0[1]
    bx, by = b1[0] - b0[0], b1[1] - b0[1]
    la, lb = math.hypot(ax, ay), math.hypot(bx, by)
    if la == 0 or lb == 0 or abs(ax * by - ay * bx) > 1e-9 * la * lb:
        return None
    tx, ty = ax / la, ay / la
    ux, uy = (q[0] - p[0]) / d, (q[1] - p[1]) / d
    if abs(ux * tx + uy * ty) > 1e-9:
        return None
    # both edges as intervals of the common direction, measured from a0
    sb = sorted(((b0[0] - a0[0]) * tx + (b0[1] - a0[1]) * ty,
                 (b1[0] - a0[0]) * tx + (b1[1] - a0[1]) * ty))
    lo, hi = max(0.0, sb[0]), min(la, sb[1])
    if hi <= lo:
        return None
    s = (lo + hi) / 2
    mid = (a0[0] + s * tx, a0[1] + s * ty)
    return mid, (mid[0] + d * ux, mid[1] + d * uy)


def _edges_at(ring: LineString, point: Point2) -> list[tuple[Point2, Point2]]:
    """The ring's edges through ``point`` (two at a vertex)."""
    coords = np.asarray(ring.coords, dtype=float)
    a, b = coords[:-1], coords[1:]
    d = b - a
    pt = np.asarray(point, dtype=float)
    t = np.clip(((pt - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0, 1)
    dist = np.hypot(*(a + t[:, None] * d - pt).T)
    near = np.flatnonzero(dist <= dist.min() + 1e-9 * max(ring.length, 1.0))
    return [((float(a[k, 0]), float(a[k, 1])), (float(b[k, 0]), float(b[k, 1])))
            for k in near.tolist()]


def nudged(ring: LineString, point: Point2, towards: Point2, fraction: float = 0.02) -> Point2:
    """``point`` moved off a vertex of ``ring`` into the interior of an adjacent edge.

    The edge kept is the one more nearly perpendicular to the beam (so the beam does not leave it
    at a shallow angle); the end moves by ``fraction`` of that edge's length. A point that is no
    vertex is returned as it is.
    """
    coords = list(ring.coords)[:-1]
    n = len(coords)
    tol = 1e-9 * max(ring.length, 1.0)
    for k, v in enumerate(coords):
        if math.dist(v, point) <= tol:
            best: tuple[float, Point2] | None = None
            bx, by = towards[0] - v[0], towards[1] - v[1]
            bl = math.hypot(bx, by) or 1.0
            for w in (coords[k - 1], coords[(k + 1) % n]):
                ex, ey = w[0] - v[0], w[1] - v[1]
                el = math.hypot(ex, ey)
                cos = abs(ex * bx + ey * by) / (el * bl)
                cand = (v[0] + fraction * ex, v[1] + fraction * ey)
                if best is None or cos < best[0]:
                    best = (cos, cand)
            assert best is not None
            return best[1]
    return point


def is_vertex(ring: LineString, point: Point2) -> bool:
    tol = 1e-9 * max(ring.length, 1.0)
    return any(math.dist(v, point) <= tol for v in ring.coords)


def free_segment(mounts: Mounts, a: Sequence[str | LineString], b: Sequence[str | LineString],
                 samples: int = 8) -> tuple[Point2, Point2] | None:
    """The shortest free segment from a ring of ``a`` to a ring of ``b`` (mount names).

    First the exact shortest segment between each pair of rings (shapely's nearest points); when
    that one is blocked by another obstacle, the best of a family of alternatives: from every
    vertex and ``samples`` points per edge of one ring to the nearest point of the other, both
    ways. ``None`` when nothing is free. The second case is a heuristic (docs/advise.md).
    """
    best: tuple[float, tuple[Point2, Point2]] | None = None
    blocked = False
    for ma in a:
        for mb in b:
            if ma == mb:
                continue
            p, q = nearest_pair(mounts.ring_of(ma), mounts.ring_of(mb))
            if mounts.is_free(p, q):
                d = math.dist(p, q)
                if best is None or d < best[0]:
                    best = (d, (p, q))
            else:
                blocked = True
    if best is not None and not blocked:
        return best[1]
    for ma in a:
        for mb in b:
            if ma == mb:
                continue
            for p, q in _alternatives(mounts.ring_of(ma), mounts.ring_of(mb), samples):
                d = math.dist(p, q)
                if (best is None or d < best[0]) and mounts.is_free(p, q):
                    best = (d, (p, q))
    return None if best is None else best[1]


def _alternatives(ra: LineString, rb: LineString,
                  samples: int) -> Iterable[tuple[Point2, Point2]]:
    for src, dst, flip in ((ra, rb, False), (rb, ra, True)):
        for pt in ring_points(src, samples):
            near = dst.interpolate(dst.project(Point(pt)))
            pair = (pt, (near.x, near.y))
            yield (pair[1], pair[0]) if flip else pair


def ring_points(ring: LineString, samples: int) -> list[Point2]:
    """The ring's vertices and ``samples`` evenly spaced points inside each edge."""
    coords = list(ring.coords)
    out: list[Point2] = []
    for (x0, y0), (x1, y1) in itertools.pairwise(coords):
        out.append((x0, y0))
        for k in range(1, samples + 1):
            t = k / (samples + 1)
            out.append((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))
    return out
