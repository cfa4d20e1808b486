"""THE PEER OF benchmarks/bench_simulate.py, NOT PART OF THE LIBRARY: the ground-truth simulator
as it was before issue 11 (quadratic: ``LineString.project`` on the growing path per crossing,
one shapely call per segment), kept verbatim except where marked ``legacy:``, which reads the
decomposition's public intervals instead of its private caches.

Original docstring: a body moving along a random polyline in ``X``. The simulator knows nothing
of ``G`` or the filters: the sensor word comes from intersecting the polyline with the beams'
intervals, and the true region after each crossing from locating a point of the path just past
it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from beamfilter.environment import Point2
from beamfilter.errors import BeamfilterError, LocationError, PathError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.observation import Observation
from beamfilter.simulate import Crossing, SimulatedPath

__all__ = ["polyline_crossings", "simulate", "true_regions"]

_CACHE: dict[int, tuple[np.ndarray, shapely.STRtree, np.ndarray]] = {}


def _cached(d: Decomposition) -> tuple[np.ndarray, shapely.STRtree, np.ndarray]:
    got = _CACHE.get(id(d))
    if got is None or got[0].shape[0] != len(d.intervals):
        lines = np.array([LineString([iv.start, iv.end]) for iv in d.intervals], dtype=object)
        pts = {iv.start for iv in d.intervals} | {iv.end for iv in d.intervals}
        got = (lines, shapely.STRtree(lines), np.array(sorted(pts), dtype=float).reshape(-1, 2))
        _CACHE[id(d)] = got
    return got


def _interval_lines(d: Decomposition) -> np.ndarray:
    return _cached(d)[0]


def _interval_tree(d: Decomposition) -> shapely.STRtree:
    return _cached(d)[1]


def _vertices(d: Decomposition) -> np.ndarray:
    return _cached(d)[2]

#: Paths keep this many environment tolerances away from beam crossing points, beam ends, walls
#: and obstacles, and never cross a beam at a shallower angle than _MIN_ANGLE radians.
CLEARANCE = 50.0
_MIN_ANGLE = 1e-3


# legacy: the value classes are the library's own (same fields), so results compare directly


def polyline_crossings(d: Decomposition, path: Sequence[Point2]) -> tuple[Crossing, ...]:
    """The beam crossings of a polyline in ``X``, in order along it.

    Raises
    ------
    PathError
        If the polyline leaves ``X``, passes through a beam crossing point or end, or runs along
        a beam.
    """
    env = d.environment
    if len(path) >= 2 and not env.free_space.covers(LineString(path)):
        raise PathError("the path leaves the free space X")
    out: list[Crossing] = []
    lines = _interval_lines(d)  # legacy: was d._interval_lines
    tree = _interval_tree(d)  # legacy: was d.interval_tree
    tol = env.tolerance
    for a, b in itertools.pairwise(path):
        seg = LineString([a, b])
        if seg.length == 0:
            continue
        hits = []
        for j in tree.query(seg, predicate="intersects").tolist():
            iv = d.intervals[j]
            x = seg.intersection(lines[j])
            if x.geom_type != "Point":
                raise PathError(f"the path runs along beam {iv.beam!r}")
            bx, by = iv.end[0] - iv.start[0], iv.end[1] - iv.start[1]
            px, py = b[0] - a[0], b[1] - a[1]
            cross = bx * py - by * px
            sin = abs(cross) / (math.hypot(bx, by) * math.hypot(px, py))
            near_end = min(math.dist((x.x, x.y), iv.start), math.dist((x.x, x.y), iv.end))
            if near_end <= tol:
                raise PathError(f"the path passes through an end or crossing point of {iv.beam!r}")
            if sin < _MIN_ANGLE:
                raise PathError(f"the path grazes beam {iv.beam!r}")
            t = math.dist(a, (x.x, x.y))
            if min(t, math.dist(b, (x.x, x.y))) <= tol:
                # a vertex on a beam would count the crossing once per segment, or a touch
                raise PathError(f"a vertex of the path lies on beam {iv.beam!r}")
            forward = cross > 0
            obs = Observation(iv.label, negative=iv.directed and not forward)
            hits.append((t, Crossing((x.x, x.y), iv.id, iv.beam, obs, forward)))
        hits.sort(key=lambda h: h[0])
        out.extend(c for _, c in hits)
    return tuple(out)


def true_regions(d: Decomposition, path: Sequence[Point2],
                  crossings: Sequence[Crossing]) -> tuple[str, ...]:
    """Locate the start and a point just past each crossing, independently of ``G``."""
    probes = [path[0]]
    # walk the polyline: the probe after a crossing is the midpoint to the next crossing or vertex
    events: list[tuple[float, Point2]] = []
    s = 0.0
    cum = [0.0]
    for a, b in itertools.pairwise(path):
        s += math.dist(a, b)
        cum.append(s)
    line = LineString(path) if len(path) >= 2 else None
    for c in crossings:
        assert line is not None
        events.append((float(line.project(Point(c.point))), c.point))
    stops = [e[0] for e in events] + [cum[-1]]
    for k in range(len(events)):
        t = (stops[k] + stops[k + 1]) / 2
        assert line is not None
        p = line.interpolate(t)
        probes.append((p.x, p.y))
    out = []
    for p in probes:
        out.append(d.locate(*p).id)
    return tuple(out)


def random_free_point(d: Decomposition, rng: np.random.Generator) -> Point2:
    """A uniformly random point of ``X`` well away from every beam."""
    env = d.environment
    xmin, ymin, xmax, ymax = _playground(d)
    clearance = CLEARANCE * env.tolerance
    for _ in range(10_000):
        x, y = rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)
        pt = Point(x, y)
        if not env.free_space.contains(pt) or env.free_space.exterior.distance(pt) < clearance:
            continue
        if any(o.shape.exterior.distance(pt) < clearance for o in env.obstacles):
            continue
        if len(_interval_tree(d).query(pt, predicate="dwithin", distance=clearance)):
            continue
        return (float(x), float(y))
    raise BeamfilterError("could not find a free point; is the free space empty?")


def _playground(d: Decomposition) -> tuple[float, float, float, float]:
    """Where paths roam: the wall, or for an unbounded plane the box around the beams."""
    env = d.environment
    if env.bounded:
        return env.wall.bounds
    geoms = [o.shape for o in env.obstacles] + [LineString([iv.start, iv.end])
                                                 for iv in d.intervals]
    if not geoms:
        return env.wall.bounds
    xmin, ymin, xmax, ymax = shapely.GeometryCollection(geoms).bounds
    pad = 0.25 * max(xmax - xmin, ymax - ymin, 1.0)
    return (xmin - pad, ymin - pad, xmax + pad, ymax + pad)


def simulate(d: Decomposition, steps: int = 20, *, seed: int | None = None,
             start: Point2 | None = None, step_length: float | None = None,
             closed: bool = False) -> SimulatedPath:
    """Move a body along a random polyline of ``steps`` segments and report what it produced.

    Parameters
    ----------
    d
        The decomposition of the environment.
    steps
        Number of polyline segments.
    seed
        Seed of the random generator; the same seed gives the same path.
    start
        Start point; random (uniform in ``X``, away from beams) when omitted.
    step_length
        Mean segment length; default a fifth of the playground's size.
    closed
        Return to the start point at the end (a loop path).

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> sim = simulate(decompose(env), steps=30, seed=1, start=(1, 1))
    >>> sim.regions[0], len(sim.regions) == len(sim.word) + 1
    ('r1', True)
    """
    env = d.environment
    rng = np.random.default_rng(seed)
    if start is None:
        start = random_free_point(d, rng)
    else:
        start = (float(start[0]), float(start[1]))
        d.locate(*start)  # raises LocationError for a bad start
    xmin, ymin, xmax, ymax = _playground(d)
    size = max(xmax - xmin, ymax - ymin)
    mean = step_length if step_length is not None else size / 5
    clearance = CLEARANCE * env.tolerance
    path = [start]
    for k in range(steps):
        last = k == steps - 1
        if closed and last:
            target = _path_home(d, path, start, rng, mean, clearance)
            path.extend(target)
            break
        nxt = None
        for attempt in range(200):
            if attempt % 2 == 0:
                # a far target in view keeps the body roaming instead of stuck in a corner
                cand = (float(rng.uniform(xmin, xmax)), float(rng.uniform(ymin, ymax)))
            else:
                length = rng.exponential(mean) * (0.5 ** (attempt // 40))
                theta = rng.uniform(0, 2 * math.pi)
                cand = (path[-1][0] + length * math.cos(theta),
                        path[-1][1] + length * math.sin(theta))
            if _segment_ok(d, path[-1], cand, clearance, (xmin, ymin, xmax, ymax)):
                nxt = cand
                break
        if nxt is None:
            continue
        path.append(nxt)
    crossings = polyline_crossings(d, path)
    regions = true_regions(d, path, crossings)
    return SimulatedPath(tuple(path), tuple(c.observation for c in crossings), regions,
                         crossings)


def _path_home(d: Decomposition, path: list[Point2], home: Point2, rng: np.random.Generator,
               mean: float, clearance: float) -> list[Point2]:
    """Segments back to ``home``: direct if possible, else through random waypoints."""
    box = _playground(d)
    here = path[-1]
    tail: list[Point2] = []
    for _ in range(500):
        if _segment_ok(d, here, home, clearance, box, check_end=False):
            return [*tail, home]
        length = rng.exponential(mean)
        theta = rng.uniform(0, 2 * math.pi)
        cand = (here[0] + length * math.cos(theta), here[1] + length * math.sin(theta))
        if _segment_ok(d, here, cand, clearance, box):
            tail.append(cand)
            here = cand
    raise BeamfilterError("could not close the path back to its start")


def _segment_ok(d: Decomposition, a: Point2, b: Point2, clearance: float,
                box: tuple[float, float, float, float], check_end: bool = True) -> bool:
    env = d.environment
    if not (box[0] <= b[0] <= box[2] and box[1] <= b[1] <= box[3]):
        return False
    seg = LineString([a, b])
    if seg.length <= clearance:
        return False
    if not env.free_space.contains(seg):
        return False
    if env.free_space.boundary.distance(seg) < clearance:
        return False
    verts = _vertices(d)  # legacy: was d.vertices
    if len(verts):
        # distance from the segment to every beam end and crossing point
        ax, ay = a
        dx, dy = b[0] - ax, b[1] - ay
        t = np.clip(((verts[:, 0] - ax) * dx + (verts[:, 1] - ay) * dy) / (dx * dx + dy * dy),
                    0.0, 1.0)
        dist = np.hypot(verts[:, 0] - (ax + t * dx), verts[:, 1] - (ay + t * dy))
        if float(dist.min()) < clearance:
            return False
    if check_end and len(_interval_tree(d).query(Point(b), predicate="dwithin",
                                                 distance=clearance)):
        return False
    try:
        polyline_crossings(d, [a, b])
    except (PathError, LocationError):
        return False
    return True
