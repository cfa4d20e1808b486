"""The model of docs/environments.md: workspace, obstacles, beams and landmarks, and their
validation.

An :class:`Environment` is an immutable value. :func:`validate` checks it against every rule of the
model and returns the *resolved* environment: rays cut where they first meet a wall or an obstacle,
beam ends within :data:`SNAP_TOLERANCE` of a vertex, a wall, an obstacle or another beam put
exactly on it, and the linework noded once (:mod:`beamfilter.geometry.noding`), which is what the
decomposition polygonizes. Everything downstream works on resolved environments.

Tolerances are relative to the environment's size (the diameter of everything it contains), so
the same file behaves the same in millimetres or in metres, here or a thousand kilometres away.

The module is a little over the house's ~500 lines: the model's value classes and the rules that
validate them are read together (each rule names the field it checks), and the exact linework
they rely on already lives in :mod:`beamfilter.geometry.noding` and
:mod:`beamfilter.geometry.snapping`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LinearRing, LineString, Point, Polygon

from beamfilter.errors import InvalidEnvironmentError, UnknownNameError
from beamfilter.geometry.noding import Noding, node_linework, polylines
from beamfilter.geometry.snapping import Placed, beam_polyline, inserted_ring, place_ends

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
        """The basepoint of this obstacle's imaginary beam (docs/homotopy-basis.md).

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
    ``pair`` names the other half of a paired-beam declaration (docs/environments.md), if any.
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
    """A point landmark, used by the virtual-beam generators (docs/filters.md)."""

    id: str
    point: Point2


@dataclass(frozen=True)
class Environment:
    """A workspace with obstacles, beams and landmarks (docs/environments.md).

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
        raise UnknownNameError("beam label", label, self.labels)

    def beam(self, beam_id: str) -> Beam:
        for b in self.beams:
            if b.id == beam_id:
                return b
        raise UnknownNameError("beam", beam_id, [b.id for b in self.beams])

    def obstacle(self, obstacle_id: str) -> Obstacle:
        for o in self.obstacles:
            if o.id == obstacle_id:
                return o
        raise UnknownNameError("obstacle", obstacle_id, [o.id for o in self.obstacles])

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
    """Check ``env`` against docs/environments.md and return it resolved (rays cut, ends put on what
    they touch, the linework noded).

    A beam end within the snapping tolerance of a vertex (a corner of the wall or an obstacle,
    another beam's end) is moved onto it; else, within it of an edge or another beam, it is put
    on that edge or beam. Any other two features closer than the resolution are refused.
    See ``docs/environments.md`` and :mod:`beamfilter.geometry.noding`.

    Raises
    ------
    InvalidEnvironmentError
        Naming the feature and the problem, for every case listed in docs/environments.md; for two
        features too close, naming both.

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
    shapes = tuple(o.shape for o in env.obstacles)
    _check_obstacles(env, wall, shapes, tol)
    walls = _Walls(env, wall, shapes)
    beams = tuple(_resolve_beam(env, b, walls, tol) for b in env.beams)
    _check_labels(beams)
    placed = place_ends(beams, walls.corners, walls.edges, tol)
    beams = _check_pairs(placed.beams)
    _check_ring_contacts(env, beams, walls, placed, tol)
    _check_sides(env, beams, walls)
    xmin, ymin, xmax, ymax = wall.bounds
    frame = (xmin, ymin, xmax, ymax, env.diameter)
    resolved = replace(env, beams=beams, resolved=True, frame=frame, original=env)
    noding = node_linework(
        [inserted_ring(r, placed.on_rings.get(k, [])) for k, r in enumerate(walls.rings)],
        [env.boundary_id if env.bounded else "virtual wall", *(o.id for o in env.obstacles)],
        ["the wall", *("obstacle" for _ in env.obstacles)],
        [beam_polyline(b, placed.on_beams.get(k, ())) for k, b in enumerate(beams)],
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


def _check_obstacles(env: Environment, wall: Polygon, shapes: tuple[Polygon, ...],
                     tol: float) -> None:
    inner = wall.buffer(-tol) if env.bounded else wall
    shapely.prepare(inner)
    inside = shapely.contains(inner, np.array(shapes, dtype=object)).tolist() if shapes else []
    for o, s, ok in zip(env.obstacles, shapes, inside, strict=True):
        if not ok:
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
    best, ring = math.inf, -1
    for k in walls.ring_tree.query(ray, predicate="intersects").tolist():
        hit = ray.intersection(walls.ring_lines[k])
        for pt in shapely.get_parts(shapely.extract_unique_points(hit)):
            d = math.dist(b.p, (pt.x, pt.y))
            if tol < d < best:
                best, ring = d, k
    if not math.isfinite(best):
        raise InvalidEnvironmentError(b.id, "ray never meets the wall")
    if best < math.dist(b.p, b.q) - tol:
        raise InvalidEnvironmentError(b.id, "ray meets an obstacle or the wall before q")
    line = walls.ring_lines[ring]
    near = line.interpolate(line.project(Point(b.p[0] + best * dx, b.p[1] + best * dy)))
    return (float(near.x), float(near.y))


def _check_ring_contacts(env: Environment, beams: tuple[Beam, ...], walls: _Walls,
                         placed: Placed, tol: float) -> None:
    """A beam meets a ring only where one of its ends was put on it."""
    if not beams:
        return
    segs = beam_segments(beams)
    hit, ring = walls.ring_tree.query(segs, predicate="intersects")
    rings = {k: LineString(inserted_ring(r, placed.on_rings.get(k, [])))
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
    """Check paired-beam declarations (docs/environments.md) and make each pair symmetric."""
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
    # most beams are unpaired and already say so: keep those objects rather than copy them
    return tuple(b if b.pair == partner.get(b.id) else replace(b, pair=partner.get(b.id))
                 for b in beams)
