"""The model of SPEC §2–3: workspace, obstacles, beams and landmarks, and their validation.

An :class:`Environment` is an immutable value. :func:`validate` checks it against every rule of the
model and returns the *resolved* environment: rays cut where they first meet a wall or an obstacle,
beam ends within :data:`SNAP_TOLERANCE` of a vertex, a wall, an obstacle or another beam put
exactly on it, and the linework noded once (:mod:`beamfilter.geometry.noding`), which is what the
decomposition polygonizes. Everything downstream works on resolved environments.

Tolerances are relative to the environment's size (the diameter of everything it contains), so
the same file behaves the same in millimetres or in metres, here or a thousand kilometres away.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LinearRing, LineString, Point, Polygon

from beamfilter.errors import InvalidEnvironmentError
from beamfilter.geometry.noding import Noding, node_linework, polylines

__all__ = [
    "MIN_BEAM_LENGTH",
    "RESOLUTION",
    "SNAP_TOLERANCE",
    "Beam",
    "Environment",
    "Landmark",
    "Obstacle",
    "beam_segments",
    "validate",
]

Point2 = tuple[float, float]

#: The resolution, times the environment's diameter: distinct features (vertices, crossing points,
#: edges, beams) closer than this are refused, naming both (docs/environments.md).
RESOLUTION = 1e-9
#: A beam end within this distance (times the environment's diameter) of a vertex, a wall, an
#: obstacle or another beam is put exactly on it.
SNAP_TOLERANCE = 1e-6
#: Beams shorter than this (times the environment's diameter) are rejected as zero-length.
MIN_BEAM_LENGTH = 1e-6
#: How far outside everything the virtual wall of an unbounded environment lies (times diameter).
UNBOUNDED_MARGIN = 2.0


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A polygonal obstacle (no holes). ``polygon`` is its ring without the closing vertex."""

    id: str
    polygon: tuple[Point2, ...]
    anchor: Point2 | None = None

    @property
    def anchor_point(self) -> Point2:
        """The basepoint of this obstacle's imaginary beam (SPEC §8).

        The explicit ``anchor`` when given, else the topmost vertex (largest ``y``, ties by
        smallest ``x``).
        """
        if self.anchor is not None:
            return self.anchor
        return min(self.polygon, key=lambda v: (-v[1], v[0]))

    @property
    def shape(self) -> Polygon:
        return Polygon(self.polygon)


@dataclass(frozen=True, slots=True)
class Beam:
    """A sensor beam: the open segment ``p → q`` (or the ray from ``p`` through ``q``).

    For a directed beam a crossing from the right side of ``p → q`` to its left side is positive.
    ``pair`` names the other half of a paired-beam declaration (SPEC §6), if any.
    """

    id: str
    p: Point2
    q: Point2
    label: str
    directed: bool = False
    ray: bool = False
    pair: str | None = None

    @property
    def segment(self) -> LineString:
        return LineString([self.p, self.q])

    @property
    def direction(self) -> Point2:
        dx, dy = self.q[0] - self.p[0], self.q[1] - self.p[1]
        n = math.hypot(dx, dy)
        return (dx / n, dy / n)


@dataclass(frozen=True, slots=True)
class Landmark:
    """A point landmark, used by the virtual-beam generators (SPEC §11)."""

    id: str
    point: Point2


@dataclass(frozen=True)
class Environment:
    """A workspace with obstacles, beams and landmarks (SPEC §2–3).

    ``boundary`` is the outer wall's ring (no closing vertex), or ``None`` for the unbounded plane.

    Examples
    --------
    >>> env = Environment(
    ...     boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...     beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),),
    ... )
    >>> env.labels
    ('a',)
    >>> env.is_directed("a")
    True
    """

    boundary: tuple[Point2, ...] | None = None
    obstacles: tuple[Obstacle, ...] = ()
    beams: tuple[Beam, ...] = ()
    landmarks: tuple[Landmark, ...] = ()
    boundary_id: str = "boundary"
    resolved: bool = field(default=False, compare=False)
    # (xmin, ymin, xmax, ymax, diameter) fixed at validation, so that resolving rays (whose ends
    # then count as points of the environment) cannot move the virtual wall they end on.
    frame: tuple[float, float, float, float, float] | None = field(
        default=None, compare=False, repr=False
    )
    #: For a resolved environment, the environment as the user gave it (rays as rays, ends as
    #: drawn): what saving writes back.
    original: Environment | None = field(default=None, compare=False, repr=False)
    #: For a resolved environment, its noded linework (what validation checked).
    noding: Noding | None = field(default=None, compare=False, repr=False)

    @property
    def labels(self) -> tuple[str, ...]:
        """Beam labels in order of first appearance."""
        return tuple(dict.fromkeys(b.label for b in self.beams))

    def is_directed(self, label: str) -> bool:
        for b in self.beams:
            if b.label == label:
                return b.directed
        raise KeyError(label)

    def beam(self, beam_id: str) -> Beam:
        for b in self.beams:
            if b.id == beam_id:
                return b
        raise KeyError(beam_id)

    def obstacle(self, obstacle_id: str) -> Obstacle:
        for o in self.obstacles:
            if o.id == obstacle_id:
                return o
        raise KeyError(obstacle_id)

    @cached_property
    def diameter(self) -> float:
        """Diameter of the bounding box of everything in the environment (1 if that is a point)."""
        if self.frame is not None:
            return self.frame[4]
        pts = list(_all_points(self))
        if not pts:
            return 1.0
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        size = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
        return size if size > 0 else 1.0

    @property
    def resolution(self) -> float:
        """The absolute resolution, :data:`RESOLUTION` times the diameter."""
        return RESOLUTION * self.diameter

    @property
    def tolerance(self) -> float:
        """The absolute snapping tolerance, :data:`SNAP_TOLERANCE` times the diameter."""
        return SNAP_TOLERANCE * self.diameter

    @cached_property
    def wall(self) -> Polygon:
        """The outer wall ``W``; for an unbounded environment, the virtual box around everything."""
        if self.boundary is not None:
            return Polygon(self.boundary)
        if self.frame is not None:
            return shapely.box(*self.frame[:4])
        pts = list(_all_points(self)) or [(0.0, 0.0)]
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        m = UNBOUNDED_MARGIN * self.diameter
        return shapely.box(min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m)

    @property
    def bounded(self) -> bool:
        return self.boundary is not None

    @cached_property
    def free_space(self) -> Polygon:
        """``X = W`` minus the obstacles, as a shapely polygon (its holes are the obstacles)."""
        return Polygon(
            self.wall.exterior.coords,
            [o.shape.exterior.coords for o in self.obstacles],
        )

    @property
    def free_area(self) -> float:
        return float(self.free_space.area)


def _all_points(env: Environment) -> Iterable[Point2]:
    if env.boundary:
        yield from env.boundary
    for o in env.obstacles:
        yield from o.polygon
        if o.anchor is not None:
            yield o.anchor
    for b in env.beams:
        yield b.p
        if not b.ray:
            yield b.q
    for lm in env.landmarks:
        yield lm.point


# --------------------------------------------------------------------------------------------
# Validation


def validate(env: Environment) -> Environment:
    """Check ``env`` against SPEC §2–3 and return it resolved (rays cut, ends put on what they
    touch, the linework noded).

    A beam end within the snapping tolerance of a vertex (a corner of the wall or an obstacle,
    another beam's end) is moved onto it; else, within it of an edge or another beam, it is put
    on that edge or beam. Any other two features closer than the resolution are refused.
    See ``docs/environments.md`` and :mod:`beamfilter.geometry.noding`.

    Raises
    ------
    InvalidEnvironmentError
        Naming the feature and the problem, for every case listed in SPEC §3; for two features
        too close, naming both.

    Examples
    --------
    >>> env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
    ...                   beams=(Beam("a", (0, 5), (10, 1e-7), label="a"),))
    >>> validate(env).beams[0].q       # within the snapping tolerance of the corner (10, 0)
    (10.0, 0.0)
    """
    if env.resolved:
        return env
    if not math.isfinite(env.diameter):
        raise InvalidEnvironmentError(None, "coordinates are too large: the plan's size overflows")
    _check_ids(env)
    wall = env.wall
    if env.boundary is not None:
        _check_polygon(env.boundary_id, env.boundary, "the boundary")
    for o in env.obstacles:
        _check_polygon(o.id, o.polygon, "obstacle")
    tol = env.tolerance
    _check_obstacles(env, wall, tol)
    walls = _Walls(env, wall, tuple(o.shape for o in env.obstacles))
    beams = tuple(_resolve_beam(env, b, walls, tol) for b in env.beams)
    _check_labels(beams)
    placed = _place_ends(beams, walls, tol)
    beams = _check_pairs(placed.beams)
    _check_ring_contacts(env, beams, walls, placed, tol)
    _check_sides(env, beams, walls)
    xmin, ymin, xmax, ymax = wall.bounds
    frame = (xmin, ymin, xmax, ymax, env.diameter)
    resolved = replace(env, beams=beams, resolved=True, frame=frame, original=env)
    noding = node_linework(
        [_inserted_ring(r, placed.on_rings.get(k, [])) for k, r in enumerate(walls.rings)],
        [env.boundary_id if env.bounded else "virtual wall", *(o.id for o in env.obstacles)],
        ["the wall", *("obstacle" for _ in env.obstacles)],
        [_beam_polyline(b, placed.on_beams.get(k, ())) for k, b in enumerate(beams)],
        [b.id for b in beams], resolved.resolution, noding_source(resolved),
        contacts=placed.contacts)
    return replace(resolved, noding=noding)


def noding_source(env: Environment) -> tuple[object, ...]:
    """What a noding depends on: the noding of a plan edited after validation is stale."""
    return (env.boundary, env.obstacles, env.beams)


def _check_ids(env: Environment) -> None:
    seen: set[str] = {env.boundary_id} if env.boundary is not None else set()
    for fid in [o.id for o in env.obstacles] + [b.id for b in env.beams] + [
        lm.id for lm in env.landmarks
    ]:
        if fid in seen:
            raise InvalidEnvironmentError(fid, "duplicate feature id")
        seen.add(fid)


def _check_polygon(fid: str, ring: tuple[Point2, ...], what: str) -> None:
    if len(ring) < 3:
        raise InvalidEnvironmentError(fid, f"{what} needs at least 3 vertices, got {len(ring)}")
    if any(not (math.isfinite(x) and math.isfinite(y)) for x, y in ring):
        raise InvalidEnvironmentError(fid, f"{what} has a non-finite coordinate")
    x0, y0 = ring[0]
    if all(abs((x - x0) * (ring[1][1] - y0) - (y - y0) * (ring[1][0] - x0)) == 0
           for x, y in ring) or len(set(ring)) < 3:
        raise InvalidEnvironmentError(fid, f"{what} is degenerate (zero area)")
    if not LinearRing(ring).is_simple:
        raise InvalidEnvironmentError(fid, f"{what} is not a simple polygon (it crosses itself)")
    poly = Polygon(ring)
    if poly.area <= 0:
        raise InvalidEnvironmentError(fid, f"{what} is degenerate (zero area)")
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        raise InvalidEnvironmentError(fid, f"{what} is not a simple polygon ({reason})")


def _check_obstacles(env: Environment, wall: Polygon, tol: float) -> None:
    shapes = [o.shape for o in env.obstacles]
    inner = wall.buffer(-tol) if env.bounded else wall
    for o, s in zip(env.obstacles, shapes, strict=True):
        if not inner.contains(s):
            raise InvalidEnvironmentError(o.id, "obstacle touches or leaves the boundary")
        if o.anchor is not None and s.distance(Point(o.anchor)) > tol:
            raise InvalidEnvironmentError(o.id, f"anchor {o.anchor} is not inside the obstacle")
    if not shapes:
        return
    tree = shapely.STRtree(shapes)
    left, right = tree.query(shapes, predicate="dwithin", distance=tol)
    for i, j in zip(left.tolist(), right.tolist(), strict=True):
        if i < j:
            a, b = env.obstacles[i].id, env.obstacles[j].id
            verb = "overlaps" if shapes[i].intersection(shapes[j]).area > 0 else "touches"
            raise InvalidEnvironmentError(b, f"obstacle {verb} obstacle {a!r}")


@dataclass(frozen=True, eq=False)
class _Walls:
    """The rings (the wall first, then the obstacles) and spatial indices over them."""

    env: Environment
    wall: Polygon
    shapes: tuple[Polygon, ...]

    @cached_property
    def rings(self) -> tuple[np.ndarray, ...]:
        """Closed coordinate arrays of the wall (the virtual one too) and the obstacles."""
        return tuple(np.asarray(p.exterior.coords, dtype=float)
                     for p in (self.wall, *self.shapes))

    @cached_property
    def obstacle_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self.shapes)

    @cached_property
    def ring_lines(self) -> np.ndarray:
        return polylines(self.rings)

    @cached_property
    def ring_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self.ring_lines)

    @cached_property
    def wall_zone(self) -> Polygon:
        zone = self.wall.buffer(self.env.tolerance)
        shapely.prepare(zone)
        return zone

    @cached_property
    def corners(self) -> tuple[np.ndarray, np.ndarray, shapely.STRtree]:
        """Every ring vertex: coordinates, ``(ring, index)`` and a tree over them."""
        xy = np.concatenate([r[:-1] for r in self.rings])
        owner = np.concatenate([np.column_stack([np.full(len(r) - 1, k), np.arange(len(r) - 1)])
                                for k, r in enumerate(self.rings)])
        return xy, owner, shapely.STRtree(shapely.points(xy))

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, shapely.STRtree]:
        """Every ring edge: ``(k, 2, 2)`` coordinates, ``(ring, index)`` and a tree over them."""
        seg = np.concatenate([np.stack([r[:-1], r[1:]], axis=1) for r in self.rings])
        owner = np.concatenate([np.column_stack([np.full(len(r) - 1, k), np.arange(len(r) - 1)])
                                for k, r in enumerate(self.rings)])
        return seg, owner, shapely.STRtree(shapely.linestrings(seg))

    def near_obstacles(self, geom: shapely.Geometry, distance: float) -> list[int]:
        if not self.shapes:
            return []
        return sorted(self.obstacle_tree.query(geom, predicate="dwithin",
                                               distance=distance).tolist())


def _resolve_beam(env: Environment, b: Beam, walls: _Walls, tol: float) -> Beam:
    """Finite coordinates, a length, and a ray cut where it first meets something."""
    coords = (b.p, b.q)
    if any(not (math.isfinite(x) and math.isfinite(y)) for x, y in coords):
        raise InvalidEnvironmentError(b.id, "beam has a non-finite coordinate")
    if math.dist(b.p, b.q) <= MIN_BEAM_LENGTH * env.diameter:
        raise InvalidEnvironmentError(b.id, "zero-length beam")
    if not b.ray:
        return b
    return replace(b, q=_ray_end(env, b, walls, tol), ray=False)


def _ray_end(env: Environment, b: Beam, walls: _Walls, tol: float) -> Point2:
    """Where the ray from ``p`` through ``q`` first meets the wall or an obstacle."""
    dx, dy = b.direction
    far = 4 * (env.diameter + abs(b.p[0]) + abs(b.p[1])) + 1
    ray = LineString([b.p, (b.p[0] + far * dx, b.p[1] + far * dy)])
    best = math.inf
    for k in walls.ring_tree.query(ray, predicate="intersects").tolist():
        hit = ray.intersection(walls.ring_lines[k])
        for pt in shapely.get_parts(shapely.extract_unique_points(hit)):
            d = math.dist(b.p, (pt.x, pt.y))
            if d > tol:
                best = min(best, d)
    if not math.isfinite(best):
        raise InvalidEnvironmentError(b.id, "ray never meets the wall")
    if best < math.dist(b.p, b.q) - tol:
        raise InvalidEnvironmentError(b.id, "ray meets an obstacle or the wall before q")
    return (b.p[0] + best * dx, b.p[1] + best * dy)


@dataclass(frozen=True)
class _Placed:
    """Beams with their ends put on what they touch, and where those contacts are."""

    beams: tuple[Beam, ...]
    #: ``(beam index, ring index) -> points`` where a beam end lies on a ring.
    contacts: dict[tuple[int, int], set[Point2]]
    #: ``ring index -> [(edge index, point)]`` to insert into the ring.
    on_rings: dict[int, list[tuple[int, Point2]]]
    #: ``beam index -> points`` (other beams' ends) to insert into the beam.
    on_beams: dict[int, set[Point2]]


def _place_ends(beams: tuple[Beam, ...], walls: _Walls, tol: float) -> _Placed:
    """Put every beam end that lies within ``tol`` of something exactly on it.

    Ends within ``tol`` of each other become one point first (so beams drawn to a common point
    meet there); such a point goes onto a ring vertex within ``tol``, else onto the nearest ring
    edge within ``tol``, else onto the nearest other beam within ``tol``. Candidates are found in
    bulk with GEOS's spatial index, so a large plan costs only its few touching ends.
    """
    n = len(beams)
    contacts: dict[tuple[int, int], set[Point2]] = {}
    on_rings: dict[int, list[tuple[int, Point2]]] = {}
    on_beams: dict[int, set[Point2]] = {}
    if not n:
        return _Placed(beams, contacts, on_rings, on_beams)
    ends = np.array([[b.p, b.q] for b in beams], dtype=float).reshape(-1, 2)
    pts = shapely.points(ends)
    root = _clusters(pts, tol)
    placed: dict[int, Point2] = {}
    ring_of: dict[int, int] = {}
    # onto ring vertices, then ring edges
    c_xy, c_owner, c_tree = walls.corners
    hit, corner = c_tree.query(pts, predicate="dwithin", distance=tol)
    for h, c in sorted(zip(hit.tolist(), corner.tolist(), strict=True),
                       key=lambda hc: (hc[0], math.dist(ends[hc[0]], c_xy[hc[1]]))):
        r = root[h]
        if r not in placed:
            placed[r] = (float(c_xy[c, 0]), float(c_xy[c, 1]))
            ring_of[r] = int(c_owner[c, 0])
    e_xy, e_owner, e_tree = walls.edges
    hit, edge = e_tree.query(pts, predicate="dwithin", distance=tol)
    for h, e in sorted(zip(hit.tolist(), edge.tolist(), strict=True),
                       key=lambda he: (he[0], _seg_dist(ends[he[0]], e_xy[he[1]]))):
        r = root[h]
        if r not in placed:
            placed[r] = _project(ends[r], e_xy[e])
            ring_of[r] = int(e_owner[e, 0])
            on_rings.setdefault(ring_of[r], []).append((int(e_owner[e, 1]), placed[r]))
    # onto other beams, as they are once their own ends are placed on rings
    fixed = ends.copy()
    for h in range(2 * n):
        if root[h] in placed:
            fixed[h] = placed[root[h]]
    segs = fixed.reshape(n, 2, 2)
    members: dict[int, set[int]] = {}
    for h in range(2 * n):
        members.setdefault(root[h], set()).add(h // 2)
    loose = [h for h in range(2 * n) if root[h] == h and h not in placed]
    if loose and n > 1:
        tree = shapely.STRtree(shapely.linestrings(segs))
        hit, other = tree.query(pts[loose], predicate="dwithin", distance=tol)
        for k, j in sorted(zip(hit.tolist(), other.tolist(), strict=True),
                           key=lambda kj: (kj[0], _seg_dist(ends[loose[kj[0]]], segs[kj[1]]))):
            r = loose[k]
            if r in placed or j in members[r]:
                continue
            placed[r] = _project(ends[r], segs[j])
            on_beams.setdefault(j, set()).add(placed[r])
    out = []
    for i, b in enumerate(beams):
        rp, rq = root[2 * i], root[2 * i + 1]
        p = placed.get(rp, (float(ends[rp, 0]), float(ends[rp, 1])))
        q = placed.get(rq, (float(ends[rq, 0]), float(ends[rq, 1])))
        for h, pt in ((2 * i, p), (2 * i + 1, q)):
            if root[h] in ring_of:
                contacts.setdefault((i, ring_of[root[h]]), set()).add(pt)
        out.append(b if (p, q) == (b.p, b.q) else replace(b, p=p, q=q))
    return _Placed(tuple(out), contacts, on_rings, on_beams)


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
    t = min(1.0, max(0.0, float(np.dot(pt - a, d) / np.dot(d, d))))
    if t == 0.0:
        return (float(a[0]), float(a[1]))
    if t == 1.0:
        return (float(b[0]), float(b[1]))
    return (float(a[0] + t * d[0]), float(a[1] + t * d[1]))


def _seg_dist(pt: np.ndarray, seg: np.ndarray) -> float:
    x, y = _project(pt, seg)
    return math.dist((float(pt[0]), float(pt[1])), (x, y))


def _inserted_ring(ring: np.ndarray, points: list[tuple[int, Point2]]) -> np.ndarray:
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


def _beam_polyline(b: Beam, points: set[Point2] | tuple[Point2, ...]) -> np.ndarray:
    """``p``, the other beams' ends lying on this beam in order, ``q``."""
    inner = sorted(set(points) - {b.p, b.q}, key=lambda pt: math.dist(b.p, pt))
    return np.array([b.p, *inner, b.q], dtype=float)


def _check_ring_contacts(env: Environment, beams: tuple[Beam, ...], walls: _Walls,
                         placed: _Placed, tol: float) -> None:
    """A beam meets a ring only where one of its ends was put on it."""
    if not beams:
        return
    segs = beam_segments(beams)
    hit, ring = walls.ring_tree.query(segs, predicate="intersects")
    rings = {k: LineString(_inserted_ring(r, placed.on_rings.get(k, [])))
             for k, r in enumerate(walls.rings) if k in set(ring.tolist())}
    for i, k in sorted(zip(hit.tolist(), ring.tolist(), strict=True)):
        b = beams[i]
        allowed = placed.contacts.get((i, k), set())
        meet = segs[i].intersection(rings[k])
        extra = [g for g in shapely.get_parts(meet)
                 if g.geom_type != "Point" or (g.x, g.y) not in allowed]
        if not extra:
            continue
        if k == 0:
            if not walls.wall_zone.covers(segs[i]):
                raise InvalidEnvironmentError(b.id, "beam leaves the workspace W")
            raise InvalidEnvironmentError(b.id, "beam runs into the outer wall between its ends")
        o = env.obstacles[k - 1]
        inside = segs[i].intersection(walls.shapes[k - 1]).length > tol
        what = "passes through" if inside else "touches"
        raise InvalidEnvironmentError(b.id, f"beam {what} obstacle {o.id!r}")


def _check_sides(env: Environment, beams: tuple[Beam, ...], walls: _Walls) -> None:
    """A beam meeting no ring between its ends is wholly inside ``W`` and outside every obstacle,
    or wholly on the wrong side: its middle tells which."""
    if not beams:
        return
    ends = np.array([[b.p, b.q] for b in beams], dtype=float)
    mids = shapely.points(ends.mean(axis=1))
    outside = np.flatnonzero(~shapely.contains(walls.wall, mids))
    if len(outside):
        raise InvalidEnvironmentError(beams[int(outside[0])].id, "beam leaves the workspace W")
    if not walls.shapes:
        return
    hit, obstacle = walls.obstacle_tree.query(mids, predicate="within")
    if len(hit):
        i, k = min(zip(hit.tolist(), obstacle.tolist(), strict=True))
        b, shape = beams[i], walls.shapes[k]
        ends_in = any(shape.contains(Point(e)) for e in (b.p, b.q))
        what = "ends inside" if ends_in else "passes through"
        raise InvalidEnvironmentError(b.id, f"beam {what} obstacle {env.obstacles[k].id!r}")


def _check_labels(beams: tuple[Beam, ...]) -> None:
    directed: dict[str, tuple[bool, str]] = {}
    for b in beams:
        if not b.label or any(c.isspace() for c in b.label) or "'" in b.label or "," in b.label:
            raise InvalidEnvironmentError(
                b.id, f"label {b.label!r} must be non-empty without spaces, commas or quotes"
            )
        if b.label in directed and directed[b.label][0] != b.directed:
            other = directed[b.label][1]
            raise InvalidEnvironmentError(
                b.id, f"beam shares label {b.label!r} with {other!r} but not directedness"
            )
        directed.setdefault(b.label, (b.directed, b.id))


def beam_segments(beams: tuple[Beam, ...]) -> np.ndarray:
    """The beams' segments ``p → q`` as an array of shapely LineStrings, built in one call."""
    if not beams:
        return np.array([], dtype=object)
    return shapely.linestrings(np.array([[b.p, b.q] for b in beams], dtype=float))


def _check_pairs(beams: tuple[Beam, ...]) -> tuple[Beam, ...]:
    """Check paired-beam declarations (SPEC §6) and make each pair symmetric."""
    by_id = {b.id: b for b in beams}
    users: dict[str, list[str]] = {}
    for b in beams:
        users.setdefault(b.label, []).append(b.id)
    partner: dict[str, str] = {}
    for b in beams:
        if b.pair is None:
            continue
        other = by_id.get(b.pair)
        if other is None:
            raise InvalidEnvironmentError(b.id, f"pair names unknown beam {b.pair!r}")
        if other.id == b.id:
            raise InvalidEnvironmentError(b.id, "beam is paired with itself")
        if other.pair not in (None, b.id):
            raise InvalidEnvironmentError(b.id, f"beam {other.id!r} is paired with another beam")
        if b.directed or other.directed:
            raise InvalidEnvironmentError(b.id, "paired beams must both be undirected")
        if b.label == other.label:
            raise InvalidEnvironmentError(b.id, "paired beams need different labels")
        for member in (b, other):
            shared = [x for x in users[member.label] if x != member.id]
            if shared:
                raise InvalidEnvironmentError(
                    member.id, f"label {member.label!r} of paired beams {b.id!r}|{other.id!r} is "
                               f"also used by {shared[0]!r}; a pair's labels must be its own")
        for x, y in ((b.id, other.id), (other.id, b.id)):
            if partner.setdefault(x, y) != y:
                raise InvalidEnvironmentError(x, "beam is in two pairs")
    return tuple(replace(b, pair=partner.get(b.id)) for b in beams)
