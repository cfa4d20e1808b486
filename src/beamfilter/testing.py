"""Random valid environments, for property tests (ours and users') and benchmarks.

:func:`random_environment` draws an environment from a seed: disjoint polygonal obstacles and beams
between walls, obstacles and free points, some crossing. It keeps away from near-degenerate
configurations (beam ends almost but not quite on something, shallow crossings), which are valid
but would make every test about floating point rather than about the filters.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from beamfilter.environment import Beam, Environment, Landmark, Obstacle, Point2, validate
from beamfilter.errors import InvalidEnvironmentError

__all__ = ["EnvironmentKind", "random_environment", "transformed"]

EnvironmentKind = Literal["general", "ddd", "sufficient_ddd", "undirected"]

_SIZE = 10.0
_GAP = 0.4  # minimum distance between obstacles, and from obstacles to the wall
_NEAR = 0.15  # a beam end is either on something or at least this far from it


def random_environment(seed: int, kind: EnvironmentKind = "general", *, bounded: bool = True,
                       max_obstacles: int = 4, max_beams: int = 7) -> Environment:
    """A random valid environment.

    Parameters
    ----------
    seed
        Everything is drawn from ``numpy.random.default_rng(seed)``.
    kind
        ``"general"``: labels shared at random, directed or not, beams may cross or dangle;
        ``"undirected"``: as general, every beam undirected; ``"ddd"``: disjoint, distinguishable,
        directed beams; ``"sufficient_ddd"``: DDD beams that leave every region simply connected
        (every obstacle is joined upwards to another obstacle or the wall, plus extra beams).
    bounded
        A square wall around everything, or the unbounded plane.

    Examples
    --------
    >>> env = random_environment(7, "ddd")
    >>> all(b.directed for b in env.beams), len({b.label for b in env.beams}) == len(env.beams)
    (True, True)
    """
    rng = np.random.default_rng(seed)
    for _ in range(50):
        try:
            env = _draw(rng, kind, bounded, max_obstacles, max_beams)
            return validate(env)
        except InvalidEnvironmentError:  # pragma: no cover - a rare unlucky draw
            continue
    raise RuntimeError(f"could not draw a valid environment for seed {seed}")  # pragma: no cover


def transformed(env: Environment, scale: float = 1.0,
                shift: tuple[float, float] = (0.0, 0.0)) -> Environment:
    """The unvalidated environment ``env`` as drawn, every coordinate mapped to
    ``(x * scale + shift[0], y * scale + shift[1])``: the same plan in other units or elsewhere.

    Examples
    --------
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),))
    >>> transformed(env, scale=1e3, shift=(5.0, 0.0)).beams[0].q
    (2005.0, 2000.0)
    """
    env = env.original if env.original is not None else env

    def move(pt: Point2) -> Point2:
        return (pt[0] * scale + shift[0], pt[1] * scale + shift[1])

    return Environment(
        boundary=None if env.boundary is None else tuple(move(v) for v in env.boundary),
        obstacles=tuple(replace(o, polygon=tuple(move(v) for v in o.polygon),
                                anchor=None if o.anchor is None else move(o.anchor))
                        for o in env.obstacles),
        beams=tuple(replace(b, p=move(b.p), q=move(b.q)) for b in env.beams),
        landmarks=tuple(Landmark(lm.id, move(lm.point)) for lm in env.landmarks),
        boundary_id=env.boundary_id)


def _draw(rng: np.random.Generator, kind: EnvironmentKind, bounded: bool, max_obstacles: int,
          max_beams: int) -> Environment:
    wall = shapely.box(0, 0, _SIZE, _SIZE)
    obstacles = _obstacles(rng, int(rng.integers(0 if kind != "sufficient_ddd" else 1,
                                                 max_obstacles + 1)))
    shapes = [o.shape for o in obstacles]
    segments: list[tuple[Point2, Point2, bool]] = []  # (p, q, ray)
    disjoint = kind in ("ddd", "sufficient_ddd")
    if kind == "sufficient_ddd":
        for o in obstacles:
            # joining rays must stay disjoint from each other (DDD); their full length is
            # checked, which is conservative where a ray would stop at an obstacle first
            for attempt in range(30):
                start, tilt = _upward_start(rng, o)
                if attempt >= 10:
                    tilt = 0.0
                ray = (start, (start[0] + tilt, start[1] + 1.0), True)
                line = _ray_line(ray[0], ray[1], shapes)
                if all(line.distance(_ray_line(a, b, shapes)) >= _NEAR
                       for a, b, _ in segments):
                    segments.append(ray)
                    break
            else:
                raise InvalidEnvironmentError(o.id, "no disjoint upward ray")
    n_beams = int(rng.integers(1, max_beams + 1))
    tries = 0
    while len(segments) < n_beams + (len(obstacles) if kind == "sufficient_ddd" else 0):
        tries += 1
        if tries > 300:
            break
        seg = _candidate(rng, wall, shapes, bounded)
        if seg is None:
            continue
        if _acceptable(seg, segments, shapes, wall, disjoint, bounded):
            segments.append((seg[0], seg[1], False))
    beams = _label(rng, segments, kind)
    return Environment(
        boundary=((0.0, 0.0), (_SIZE, 0.0), (_SIZE, _SIZE), (0.0, _SIZE)) if bounded else None,
        obstacles=tuple(obstacles), beams=beams)


def _obstacles(rng: np.random.Generator, n: int) -> list[Obstacle]:
    out: list[Obstacle] = []
    for _ in range(n * 20):
        if len(out) == n:
            break
        cx, cy = rng.uniform(1.5, _SIZE - 1.5, size=2)
        r = rng.uniform(0.5, 1.3)
        k = int(rng.integers(3, 7))
        angles = np.sort(rng.uniform(0, 2 * math.pi, size=k))
        radii = r * rng.uniform(0.6, 1.0, size=k)
        ring = tuple((round(float(cx + rr * math.cos(a)), 3),
                      round(float(cy + rr * math.sin(a)), 3))
                     for a, rr in zip(angles, radii, strict=True))
        poly = Polygon(ring)
        if not poly.is_valid or poly.area < 0.2:
            continue
        if poly.buffer(_GAP).intersects(shapely.box(0, 0, _SIZE, _SIZE).exterior):
            continue
        if any(poly.distance(o.shape) < _GAP for o in out):
            continue
        # distinct anchor x coordinates keep the homotopy basis well defined
        # (docs/homotopy-basis.md)
        top = min(ring, key=lambda v: (-v[1], v[0]))
        if any(abs(top[0] - o.anchor_point[0]) < 0.05 for o in out):
            continue
        out.append(Obstacle(f"o{len(out) + 1}", ring))
    return out


def _upward_start(rng: np.random.Generator, o: Obstacle) -> tuple[Point2, float]:
    """A point on the obstacle's upper side away from its anchor, and a tilt for a ray upward.

    Starting the joining ray at the anchor itself would lay the beam on the imaginary ray of
    docs/homotopy-basis.md, a special case that would hide mistakes in the homotopy code.
    """
    xmin, _, xmax, ymax = o.shape.bounds
    ax = o.anchor_point[0]
    for _ in range(50):
        x = float(rng.uniform(xmin + 0.05 * (xmax - xmin), xmax - 0.05 * (xmax - xmin)))
        if abs(x - ax) < 0.1:
            continue
        hit = LineString([(x, ymax + 1), (x, ymax - 100)]).intersection(o.shape.exterior)
        ys = [pt.y for pt in shapely.get_parts(shapely.extract_unique_points(hit))]
        if ys:
            return (x, max(ys)), float(rng.uniform(-0.3, 0.3))
    return o.anchor_point, 0.0


def _end_point(rng: np.random.Generator, wall: Polygon, shapes: list[Polygon],
               bounded: bool) -> Point2:
    choice = rng.uniform()
    if choice < 0.35 and bounded:
        t = rng.uniform(0.05, 0.95)
        side = int(rng.integers(0, 4))
        return [(t * _SIZE, 0.0), (_SIZE, t * _SIZE), (t * _SIZE, _SIZE), (0.0, t * _SIZE)][side]
    if choice < 0.65 and shapes:
        s = shapes[int(rng.integers(0, len(shapes)))]
        p = s.exterior.interpolate(rng.uniform(0, 1), normalized=True)
        return (float(p.x), float(p.y))
    x, y = rng.uniform(0.3, _SIZE - 0.3, size=2)
    return (float(x), float(y))


def _candidate(rng: np.random.Generator, wall: Polygon, shapes: list[Polygon],
               bounded: bool) -> tuple[Point2, Point2] | None:
    p = _end_point(rng, wall, shapes, bounded)
    q = _end_point(rng, wall, shapes, bounded)
    if math.dist(p, q) < 1.0:
        return None
    return (p, q)


def _acceptable(seg: tuple[Point2, Point2], others: list[tuple[Point2, Point2, bool]],
                shapes: list[Polygon], wall: Polygon, disjoint: bool, bounded: bool) -> bool:
    p, q = seg
    line = LineString([p, q])
    inner = line.interpolate(0.02, normalized=True), line.interpolate(0.98, normalized=True)
    core = LineString([inner[0], inner[1]])
    if any(core.distance(s) < 0.05 for s in shapes):
        return False
    if bounded and core.distance(wall.exterior) < 0.05:
        return False
    for end in (p, q):
        pt = Point(end)
        d_obs = min([s.exterior.distance(pt) for s in shapes], default=math.inf)
        d_wall = wall.exterior.distance(pt) if bounded else math.inf
        if 1e-9 < min(d_obs, d_wall) < _NEAR:
            return False
    for a, b, ray in others:
        other = LineString([a, b]) if not ray else _ray_line(a, b, shapes)
        if disjoint:
            if line.distance(other) < _NEAR:
                return False
            continue
        # ends keep clear of other beams; crossings are transversal and well inside both beams
        if Point(p).distance(other) < _NEAR or Point(q).distance(other) < _NEAR:
            return False
        if Point(a).distance(line) < _NEAR or Point(b).distance(line) < _NEAR:
            return False
        if line.intersects(other):
            v1 = (q[0] - p[0], q[1] - p[1])
            v2 = (b[0] - a[0], b[1] - a[1])
            sin = abs(v1[0] * v2[1] - v1[1] * v2[0]) / (math.hypot(*v1) * math.hypot(*v2))
            if sin < 0.2:
                return False
    return True


def _ray_line(a: Point2, b: Point2, shapes: list[Polygon]) -> LineString:
    """The part of an upward ray from ``a`` that a later beam could meet (up to the wall)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    return LineString([a, (a[0] + 100 * dx, a[1] + 100 * dy)])


def _label(rng: np.random.Generator, segments: list[tuple[Point2, Point2, bool]],
           kind: EnvironmentKind) -> tuple[Beam, ...]:
    beams = []
    if kind in ("ddd", "sufficient_ddd"):
        for k, (p, q, ray) in enumerate(segments):
            name = f"b{k + 1}"
            if not ray and rng.uniform() < 0.5:
                p, q = q, p
            beams.append(Beam(name, p, q, label=name, directed=True, ray=ray))
        return tuple(beams)
    pool = ["a", "b", "c", "d"]
    directed = {lab: (kind == "general" and bool(rng.uniform() < 0.5)) for lab in pool}
    for k, (p, q, ray) in enumerate(segments):
        lab = pool[int(rng.integers(0, len(pool)))]
        beams.append(Beam(f"b{k + 1}", p, q, label=lab, directed=directed[lab], ray=ray))
    return tuple(beams)
