"""The model of SPEC §2–3: workspace, obstacles, beams and landmarks, and their validation.

An :class:`Environment` is an immutable value. :func:`validate` checks it against every rule of the
model and returns the *resolved* environment: beam ends within :data:`SNAP_TOLERANCE` of a wall,
an obstacle or another beam are snapped onto it, and rays are cut where they first meet a wall or an
obstacle. Everything downstream works on resolved environments.

Tolerances are relative to the environment's size (the diameter of everything it contains), so the
same file behaves the same in millimetres or in metres.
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

__all__ = [
    "MIN_BEAM_LENGTH",
    "SNAP_TOLERANCE",
    "Beam",
    "Environment",
    "Landmark",
    "Obstacle",
    "beam_segments",
    "validate",
]

Point2 = tuple[float, float]

#: A beam end within this distance (times the environment's diameter) of a wall, an obstacle or
#: another beam is snapped onto it; a beam's interior closer than this to an obstacle or the wall
#: counts as touching it.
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
    """Check ``env`` against SPEC §2–3 and return it resolved (rays cut, ends snapped).

    Raises
    ------
    InvalidEnvironmentError
        Naming the feature and the problem, for every case listed in SPEC §3.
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
    careful = _needs_care(env, walls, tol)
    beams = tuple(_resolve_beam(env, b, walls, tol) if k in careful else b
                  for k, b in enumerate(env.beams))
    _check_labels(beams)
    beams = _snap_beams_to_beams(beams, tol)
    _check_overlaps(beams, tol)
    beams = _check_pairs(beams)
    xmin, ymin, xmax, ymax = wall.bounds
    frame = (xmin, ymin, xmax, ymax, env.diameter)
    return replace(env, beams=beams, resolved=True, frame=frame, original=env)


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
    """Spatial indices over the obstacles and the wall, built once per validation."""

    env: Environment
    wall: Polygon
    shapes: tuple[Polygon, ...]

    @cached_property
    def obstacle_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self.shapes)

    @cached_property
    def lines(self) -> tuple[LineString, ...]:
        rings = tuple(s.exterior for s in self.shapes)
        return (*rings, self.wall.exterior) if self.env.bounded else rings

    @cached_property
    def line_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self.lines)

    @cached_property
    def wall_zone(self) -> Polygon:
        zone = self.wall.buffer(self.env.tolerance)
        shapely.prepare(zone)
        return zone

    @cached_property
    def all_lines_tree(self) -> shapely.STRtree:
        return shapely.STRtree([*(s.exterior for s in self.shapes), self.wall.exterior])

    def near_obstacles(self, geom: shapely.Geometry, distance: float) -> list[int]:
        if not self.shapes:
            return []
        return sorted(self.obstacle_tree.query(geom, predicate="dwithin",
                                               distance=distance).tolist())


def _needs_care(env: Environment, walls: _Walls, tol: float) -> set[int]:
    """Indices of the beams that may need snapping or be invalid, screened in bulk.

    Most beams of a large plan touch nothing within the tolerance and are valid as drawn; checking
    them all at once with GEOS's vectorised predicates, and only the rest one by one, keeps
    validation linear-time in practice.
    """
    beams = env.beams
    if not beams:
        return set()
    ends = np.array([[b.p, b.q] for b in beams], dtype=float)
    flagged = {k for k, b in enumerate(beams) if b.ray}
    finite = np.isfinite(ends).all(axis=(1, 2))
    lengths = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
    bad = ~finite | (lengths <= MIN_BEAM_LENGTH * env.diameter * 4)
    flagged |= set(np.flatnonzero(bad).tolist())
    ok = np.flatnonzero(~bad)
    pts = shapely.points(ends[ok].reshape(-1, 2))
    if walls.lines:
        hit, _ = walls.line_tree.query(pts, predicate="dwithin", distance=2 * tol)
        flagged |= set(ok[hit // 2].tolist())
    segs = shapely.linestrings(ends[ok])
    outside = ~shapely.covers(walls.wall_zone, segs)
    flagged |= set(ok[outside].tolist())
    if walls.shapes:
        hit, _ = walls.obstacle_tree.query(segs, predicate="dwithin", distance=2 * tol)
        flagged |= set(ok[hit].tolist())
    if env.bounded:
        near_wall = shapely.distance(segs, walls.wall.exterior) < 2 * tol
        flagged |= set(ok[near_wall].tolist())
    return flagged


def _resolve_beam(env: Environment, b: Beam, walls: _Walls, tol: float) -> Beam:
    coords = (b.p, b.q)
    if any(not (math.isfinite(x) and math.isfinite(y)) for x, y in coords):
        raise InvalidEnvironmentError(b.id, "beam has a non-finite coordinate")
    if math.dist(b.p, b.q) <= MIN_BEAM_LENGTH * env.diameter:
        raise InvalidEnvironmentError(b.id, "zero-length beam")
    wall = walls.wall
    p, q = b.p, b.q
    if b.ray:
        q = _ray_end(env, b, walls, tol)
    p = _snap_to_walls(walls, p, tol)
    q = _snap_to_walls(walls, q, tol)
    seg = LineString([p, q])
    if not walls.wall_zone.covers(seg):
        raise InvalidEnvironmentError(b.id, "beam leaves the workspace W")
    interior = _trimmed(p, q, 2 * tol)
    if interior is not None:
        if env.bounded and interior.distance(wall.exterior) < tol:
            raise InvalidEnvironmentError(b.id, "beam runs into the outer wall between its ends")
        for k in walls.near_obstacles(interior, tol):
            o = env.obstacles[k]
            inside = interior.intersection(walls.shapes[k]).length > tol
            what = "passes through" if inside else "touches"
            raise InvalidEnvironmentError(b.id, f"beam {what} obstacle {o.id!r}")
    for end in (p, q):
        pt = Point(end)
        for k in walls.near_obstacles(pt, 0.0):
            if walls.shapes[k].exterior.distance(pt) > tol:
                raise InvalidEnvironmentError(
                    b.id, f"beam ends inside obstacle {env.obstacles[k].id!r}")
    return replace(b, p=p, q=q, ray=False) if b.ray else replace(b, p=p, q=q)


def _ray_end(env: Environment, b: Beam, walls: _Walls, tol: float) -> Point2:
    """Where the ray from ``p`` through ``q`` first meets the wall or an obstacle."""
    dx, dy = b.direction
    far = 4 * (env.diameter + abs(b.p[0]) + abs(b.p[1])) + 1
    ray = LineString([b.p, (b.p[0] + far * dx, b.p[1] + far * dy)])
    tree = walls.all_lines_tree
    lines = [*(s.exterior for s in walls.shapes), walls.wall.exterior]
    best = math.inf
    for k in tree.query(ray, predicate="intersects").tolist():
        hit = ray.intersection(lines[k])
        for pt in shapely.get_parts(shapely.extract_unique_points(hit)):
            d = math.dist(b.p, (pt.x, pt.y))
            if d > tol:
                best = min(best, d)
    if not math.isfinite(best):
        raise InvalidEnvironmentError(b.id, "ray never meets the wall")
    if best < math.dist(b.p, b.q) - tol:
        raise InvalidEnvironmentError(b.id, "ray meets an obstacle or the wall before q")
    return (b.p[0] + best * dx, b.p[1] + best * dy)


def _snap_to_walls(walls: _Walls, pt: Point2, tol: float) -> Point2:
    point = Point(pt)
    if not walls.lines:
        return pt
    for k in walls.line_tree.query(point, predicate="dwithin", distance=tol).tolist():
        line = walls.lines[k]
        near = line.interpolate(line.project(point))
        return (near.x, near.y)
    return pt


def _trimmed(p: Point2, q: Point2, by: float) -> LineString | None:
    length = math.dist(p, q)
    if length <= 2 * by:
        return None
    ux, uy = (q[0] - p[0]) / length, (q[1] - p[1]) / length
    return LineString([(p[0] + by * ux, p[1] + by * uy), (q[0] - by * ux, q[1] - by * uy)])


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


def _snap_beams_to_beams(beams: tuple[Beam, ...], tol: float) -> tuple[Beam, ...]:
    """Snap a beam end lying within ``tol`` of another beam onto that beam (T-junctions)."""
    if len(beams) < 2:
        return beams
    segs = beam_segments(beams)
    tree = shapely.STRtree(segs)
    ends = [[b.p, b.q] for b in beams]
    pts = shapely.points(np.array(ends, dtype=float).reshape(-1, 2))
    hit, other = tree.query(pts, predicate="dwithin", distance=tol)
    done: set[int] = set()
    for h, j in zip(hit.tolist(), other.tolist(), strict=True):
        i, k = divmod(h, 2)
        if j == i or h in done:
            continue
        done.add(h)
        pt = pts[h]
        if pt.distance(segs[j]) > 0:
            near = segs[j].interpolate(segs[j].project(pt))
            ends[i][k] = (near.x, near.y)
    return tuple(b if (b.p, b.q) == tuple(e) else replace(b, p=e[0], q=e[1])
                 for b, e in zip(beams, ends, strict=True))


def _check_overlaps(beams: tuple[Beam, ...], tol: float) -> None:
    if len(beams) < 2:
        return
    segs = beam_segments(beams)
    tree = shapely.STRtree(segs)
    left, right = tree.query(segs, predicate="intersects")
    pairs = left < right
    left, right = left[pairs], right[pairs]
    shared = shapely.length(shapely.intersection(segs[left], segs[right]))
    bad = np.flatnonzero(shared > tol)
    if len(bad):
        # report the pair a reader meets first: the later beam of the earliest such pair
        k = min(bad.tolist(), key=lambda n: (int(right[n]), int(left[n])))
        i, j = int(left[k]), int(right[k])
        raise InvalidEnvironmentError(
            beams[j].id, f"beam overlaps beam {beams[i].id!r} along a piece of line")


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
