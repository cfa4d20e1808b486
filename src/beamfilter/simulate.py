"""Ground truth for tests and demos (docs/simulate.md): a body moving along a random polyline in
``X``.

The simulator knows nothing of ``G`` or the filters: the sensor word comes from intersecting the
polyline with the environment's beams, and the true region after each crossing from a
:class:`RegionTruth`, the side of the crossed beam piece the body went to. By default that is
the decomposition (:class:`DecompositionRegions`); the test suite plugs in an exact arrangement of
its own, so that a wrong decomposition cannot supply the "truth" it is tested against.

The walk is drawn in blocks (see :mod:`beamfilter.simulate_walk`): a block of random proposals,
each either a jump from the previous one or a uniform point of the playground, is filtered in
bulk; consecutive proposals a body may walk between are kept, and those that cannot be reached
are dropped, in a few vectorised rounds. Each segment's crossings come from the same bulk test,
so a walk of ``n`` steps costs time linear in ``n``.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np
import shapely
from shapely.geometry import LineString

from beamfilter.environment import Point2
from beamfilter.errors import BeamfilterError, PathError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.observation import Observation, Word
from beamfilter.simulate_walk import (
    CLEARANCE,
    MIN_ANGLE,
    BeamHits,
    Playfield,
    beam_vertices,
    join_hits,
    path_home,
    walk,
)

__all__ = [
    "CLEARANCE",
    "Crossing",
    "DecompositionRegions",
    "RegionTruth",
    "SimulatedPath",
    "polyline_crossings",
    "random_free_point",
    "simulate",
]

_MIN_ANGLE = MIN_ANGLE
@dataclass(frozen=True, slots=True)
class Crossing:
    """One beam crossing along a path: where, which interval, and which way."""

    point: Point2
    interval: str
    beam: str
    observation: Observation
    forward: bool  # from the beam's right side to its left side


@dataclass(frozen=True)
class _Crossings:
    """The crossings of a walk as arrays; :class:`Crossing` values are made on demand."""

    points: np.ndarray
    intervals: np.ndarray  # interval ids (str objects)
    beams: np.ndarray  # beam ids
    observations: tuple[Observation, ...]
    forward: np.ndarray

    def values(self) -> tuple[Crossing, ...]:
        return tuple(
            Crossing((x, y), iv, b, o, f)
            for (x, y), iv, b, o, f in zip(self.points.tolist(), self.intervals.tolist(),
                                           self.beams.tolist(), self.observations,
                                           self.forward.tolist(), strict=True))


@dataclass(frozen=True)
class SimulatedPath:
    """A simulated body path with its sensor word and its true region sequence."""

    path: tuple[Point2, ...]
    word: Word
    regions: tuple[str, ...]
    crossing_data: tuple[Crossing, ...] | _Crossings = field(default=(), compare=False,
                                                            repr=False)

    @cached_property
    def crossings(self) -> tuple[Crossing, ...]:
        """Every beam crossing in order along the path (one per observation of :attr:`word`)."""
        data = self.crossing_data
        return data.values() if isinstance(data, _Crossings) else data

    @property
    def region_indices(self) -> tuple[int, ...]:
        return tuple(int(r[1:]) - 1 for r in self.regions)

    def to_json(self) -> dict[str, object]:
        return {
            "path": [[x, y] for x, y in self.path],
            "word": [str(o) for o in self.word],
            "regions": list(self.regions),
        }


class RegionTruth(Protocol):
    """Where the simulator takes its true regions from (region indices of the decomposition).

    ``region_at`` is the region of a point off the beams; ``sides`` the regions right and left of
    beam ``beams[k]`` (an index into the environment's beams) at its point ``points[k]``.
    """

    def region_at(self, x: float, y: float) -> int: ...

    def sides(self, beams: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class DecompositionRegions:
    """The regions a decomposition gives: the intervals' sides, found by a sorted lookup.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> d = decompose(Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                           beams=(Beam("a", (2, 0), (2, 2), label="a"),)))
    >>> truth = DecompositionRegions(d)
    >>> right, left = truth.sides(np.array([0]), np.array([[2.0, 1.0]]))
    >>> d.regions[int(right[0])].id, d.regions[int(left[0])].id, truth.region_at(1, 1)
    ('r2', 'r1', 0)
    """

    def __init__(self, d: Decomposition) -> None:
        self._d = d
        env = d.environment
        index = {b.id: k for k, b in enumerate(env.beams)}
        p = np.array([b.p for b in env.beams], dtype=float).reshape(-1, 2)
        q = np.array([b.q for b in env.beams], dtype=float).reshape(-1, 2)
        self._p, self._dir = p, q - p
        ivs = d.intervals
        beam = np.array([index[iv.beam] for iv in ivs], dtype=np.int64)
        start = np.array([iv.start for iv in ivs], dtype=float).reshape(-1, 2)
        key = beam * 4.0 + self._param(beam, start)
        order = np.argsort(key, kind="stable")
        self._keys = key[order]
        self._order = order
        self._right = np.array([iv.right for iv in ivs], dtype=np.int64)
        self._left = np.array([iv.left for iv in ivs], dtype=np.int64)
        self._ids = np.array([iv.id for iv in ivs], dtype=object)

    def _param(self, beams: np.ndarray, points: np.ndarray) -> np.ndarray:
        d = self._dir[beams]
        rel = points - self._p[beams]
        t = (rel * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300)
        return np.clip(t, 0.0, 1.0)

    def interval_at(self, beams: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Indices into ``d.intervals`` of the pieces of ``beams`` at ``points``."""
        if len(beams) == 0:
            return np.zeros(0, dtype=np.int64)
        if len(self._keys) == 0:
            raise BeamfilterError("the decomposition has no intervals to cross")
        key = beams * 4.0 + self._param(beams, points)
        pos = np.clip(np.searchsorted(self._keys, key, side="right") - 1, 0, len(self._keys) - 1)
        # a point before the first piece's start (by rounding) belongs to that first piece
        low = np.floor(self._keys[pos] / 4.0) < beams
        pos = np.where(low & (pos + 1 < len(self._keys)), pos + 1, pos)
        return self._order[pos]

    def interval_ids(self, beams: np.ndarray, points: np.ndarray) -> np.ndarray:
        return self._ids[self.interval_at(beams, points)]

    def region_at(self, x: float, y: float) -> int:
        return self._d.locate(x, y).index

    def sides(self, beams: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        iv = self.interval_at(beams, points)
        return self._right[iv], self._left[iv]


_FIELDS: weakref.WeakKeyDictionary[Decomposition, tuple[Playfield, DecompositionRegions]] = (
    weakref.WeakKeyDictionary())


def _field(d: Decomposition) -> tuple[Playfield, DecompositionRegions]:
    """The decomposition's playfield and interval lookup, built once per decomposition."""
    got = _FIELDS.get(d)
    if got is None:
        got = (Playfield(d.environment, _playground(d)), DecompositionRegions(d))
        _FIELDS[d] = got
    return got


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
    pts = np.array(path, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not env.beams:
        return ()
    a, b = pts[:-1], pts[1:]
    _, lookup = _field(d)
    hits = _exact_hits(d, a, b)
    if len(hits.segment) == 0:
        return ()
    ids = lookup.interval_ids(hits.beam, hits.point)
    beams = env.beams
    out = []
    for k in range(len(hits.segment)):
        bm = beams[int(hits.beam[k])]
        fwd = bool(hits.forward[k])
        obs = Observation(bm.label, negative=bm.directed and not fwd)
        out.append(Crossing((float(hits.point[k, 0]), float(hits.point[k, 1])), str(ids[k]),
                            bm.id, obs, fwd))
    return tuple(out)


def _exact_hits(d: Decomposition, a: np.ndarray, b: np.ndarray) -> BeamHits:
    """Crossings of user segments with the beams, in order, refusing every doubtful one."""
    env = d.environment
    tol = env.tolerance
    playfield, _ = _field(d)
    p, q = (np.array([getattr(bm, e) for bm in env.beams], dtype=float) for e in ("p", "q"))
    vd = b - a
    length = np.hypot(vd[:, 0], vd[:, 1])
    real = np.flatnonzero(length > 0)
    segs = shapely.linestrings(np.stack([a[real], b[real]], axis=1))
    si, bj = playfield.beam_tree.query(segs, predicate="intersects")
    si = real[si]
    order = np.lexsort((bj, si))
    si, bj = si[order], bj[order]
    r, s = vd[si], q[bj] - p[bj]
    w = p[bj] - a[si]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    slen = np.hypot(s[:, 0], s[:, 1])
    nodes = _beam_nodes(d)
    keep_t: list[float] = []
    keep_pt: list[tuple[float, float]] = []
    for k in range(len(si)):
        beam = env.beams[int(bj[k])]
        if abs(den[k]) <= 1e-15 * length[si[k]] * slen[k]:
            raise PathError(f"the path runs along beam {beam.id!r}")
        t = (w[k, 0] * s[k, 1] - w[k, 1] * s[k, 0]) / den[k]
        u = (w[k, 0] * r[k, 1] - w[k, 1] * r[k, 0]) / den[k]
        t, u = min(1.0, max(0.0, t)), min(1.0, max(0.0, u))
        pt = (a[si[k], 0] + t * r[k, 0], a[si[k], 1] + t * r[k, 1])
        if float(np.abs(nodes[int(bj[k])] - u).min()) * slen[k] <= tol:
            raise PathError(f"the path passes through an end or crossing point of {beam.id!r}")
        if abs(den[k]) / (length[si[k]] * slen[k]) < MIN_ANGLE:
            raise PathError(f"the path grazes beam {beam.id!r}")
        if min(t, 1 - t) * length[si[k]] <= tol:
            # a vertex on a beam would count the crossing once per segment, or a touch
            raise PathError(f"a vertex of the path lies on beam {beam.id!r}")
        keep_t.append(t)
        keep_pt.append(pt)
    t_arr = np.array(keep_t)
    order = np.lexsort((t_arr, si)) if len(si) else np.zeros(0, dtype=np.int64)
    return BeamHits(si[order], t_arr[order], bj[order],
                    np.array(keep_pt, dtype=float).reshape(-1, 2)[order], (den < 0)[order])


def _beam_nodes(d: Decomposition) -> list[np.ndarray]:
    """For each beam, the parameters along it of its ends and of its crossings with beams."""
    env = d.environment
    verts = beam_vertices(env)
    out = []
    for bm in env.beams:
        (px, py), (qx, qy) = bm.p, bm.q
        dx, dy = qx - px, qy - py
        ll = dx * dx + dy * dy
        t = ((verts[:, 0] - px) * dx + (verts[:, 1] - py) * dy) / ll
        off = np.abs((verts[:, 0] - px) * dy - (verts[:, 1] - py) * dx) / math.sqrt(ll)
        on = (off <= env.tolerance) & (t >= -1e-9) & (t <= 1 + 1e-9)
        out.append(np.concatenate([[0.0, 1.0], t[on]]))
    return out


def random_free_point(d: Decomposition, rng: np.random.Generator) -> Point2:
    """A uniformly random point of ``X`` well away from every beam, wall and obstacle."""
    playfield, _ = _field(d)
    x0, y0, x1, y1 = playfield.box
    for _ in range(40):
        cand = rng.uniform((x0, y0), (x1, y1), size=(256, 2))
        ok = np.flatnonzero(playfield.points_ok(cand))
        if len(ok):
            x, y = cand[ok[0]]
            return (float(x), float(y))
    raise BeamfilterError("could not find a free point; is the free space empty?")


def _playground(d: Decomposition) -> tuple[float, float, float, float]:
    """Where paths roam: the wall, or for an unbounded plane the box around the beams."""
    env = d.environment
    if env.bounded:
        return env.wall.bounds
    geoms = [o.shape for o in env.obstacles] + [b.segment for b in env.beams]
    if not geoms:
        return env.wall.bounds
    xmin, ymin, xmax, ymax = shapely.GeometryCollection(geoms).bounds
    pad = 0.25 * max(xmax - xmin, ymax - ymin, 1.0)
    return (xmin - pad, ymin - pad, xmax + pad, ymax + pad)


def simulate(d: Decomposition, steps: int = 20, *, seed: int | None = None,
             start: Point2 | None = None, step_length: float | None = None,
             closed: bool = False, truth: RegionTruth | None = None) -> SimulatedPath:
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
        Mean length of the segments that are not jumps to a uniform point of ``X``; default a
        fifth of the playground's size.
    closed
        Return to the start point at the end (a loop path).
    truth
        Where the true regions come from; default the decomposition itself
        (:class:`DecompositionRegions`). Tests give an independent truth.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> sim = simulate(decompose(env), steps=30, seed=1, start=(1, 1))
    >>> sim.regions[0], len(sim.regions) == len(sim.word) + 1, len(sim.path)
    ('r1', True, 31)
    """
    rng = np.random.default_rng(seed)
    playfield, lookup = _field(d)
    if start is None:
        start = random_free_point(d, rng)
    else:
        start = (float(start[0]), float(start[1]))
        d.locate(*start)  # raises LocationError for a bad start
    x0, y0, x1, y1 = playfield.box
    mean = step_length if step_length is not None else max(x1 - x0, y1 - y0) / 5
    path, hits = walk(playfield, np.array(start, dtype=float), steps - int(closed and steps > 0),
                      mean, rng)
    if closed and steps > 0:
        tail, tail_hits = path_home(playfield, path[-1], path[0], rng, mean, trail=path)
        offset = len(path) - 1
        path = np.concatenate([path, tail])
        hits = join_hits(hits, tail_hits, offset)
    return _result(d, lookup, truth or lookup, path, hits)


def _result(d: Decomposition, lookup: DecompositionRegions, truth: RegionTruth,
            path: np.ndarray, hits: BeamHits) -> SimulatedPath:
    env = d.environment
    beams = env.beams
    here = truth.region_at(float(path[0, 0]), float(path[0, 1]))
    right, left = truth.sides(hits.beam, hits.point)
    after = np.where(hits.forward, left, right)
    before = np.where(hits.forward, right, left)
    came_from = np.concatenate([[here], after[:-1]]) if len(after) else after
    wrong = np.flatnonzero(before != came_from)
    if len(wrong):
        k = int(wrong[0])
        raise BeamfilterError(
            f"inconsistent regions: crossing {k} of beam {beams[int(hits.beam[k])].id!r} at "
            f"{tuple(hits.point[k].tolist())} leaves {d.regions[int(before[k])].id}, but the body "
            f"was in {d.regions[int(came_from[k])].id}")
    ids = np.array([r.id for r in d.regions], dtype=object)
    regions = tuple(ids[np.concatenate([[here], after]).astype(np.int64)].tolist())
    table = [(Observation(bm.label), Observation(bm.label, negative=bm.directed))
             for bm in beams]
    word = tuple(table[b][0 if f else 1]
                 for b, f in zip(hits.beam.tolist(), hits.forward.tolist(), strict=True))
    beam_ids = np.array([bm.id for bm in beams], dtype=object)
    data = _Crossings(hits.point, lookup.interval_ids(hits.beam, hits.point)
                      if len(hits.beam) else np.zeros(0, dtype=object),
                      beam_ids[hits.beam] if len(beams) else np.zeros(0, dtype=object),
                      word, hits.forward)
    points = tuple(map(tuple, path.tolist()))
    return SimulatedPath(points, word, regions, data)
