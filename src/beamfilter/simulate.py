"""Ground truth for tests and demos (SPEC §12): a body moving along a random polyline in ``X``.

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
from beamfilter.errors import BeamfilterError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.observation import Observation, Word
from beamfilter.simulate_walk import CLEARANCE, MIN_ANGLE, BeamHits, Playfield, beam_vertices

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
#: Rounds of dropping unreachable proposals per block before the block is cut short.
_ROUNDS = 64
#: Largest block of proposals drawn at once (bounds the memory of a long walk).
_BLOCK = 1 << 16
#: Share of proposals that are uniform points of the playground rather than jumps.
_FRESH = 0.5
#: Failed tries to leave a point before it is given up (a walk backs out of a corner).
_TRIES = 6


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


class PathError(BeamfilterError, ValueError):
    """A polyline that leaves ``X``, touches a beam crossing point or runs along a beam."""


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
    path, hits = _walk(playfield, np.array(start, dtype=float), steps - int(closed and steps > 0),
                       mean, rng)
    if closed and steps > 0:
        tail, tail_hits = _path_home(playfield, path[-1], path[0], rng, mean)
        offset = len(path) - 1
        path = np.concatenate([path, tail])
        hits = _join(hits, tail_hits, offset)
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


def _join(a: BeamHits, b: BeamHits, offset: int) -> BeamHits:
    return BeamHits(np.concatenate([a.segment, b.segment + offset]), np.concatenate([a.t, b.t]),
                    np.concatenate([a.beam, b.beam]), np.concatenate([a.point, b.point]),
                    np.concatenate([a.forward, b.forward]))


def _proposals(rng: np.random.Generator, here: np.ndarray, n: int, mean: float,
               box: tuple[float, float, float, float]) -> np.ndarray:
    """``n`` proposals: each a uniform point of the box (half the time, so the body roams instead
    of staying in a corner) or an exponential jump in a random direction from the one before."""
    fresh = rng.random(n) < _FRESH
    uniform = rng.uniform(box[:2], box[2:], size=(n, 2))
    length = rng.exponential(mean, n)
    theta = rng.uniform(0.0, 2 * math.pi, n)
    jump = np.column_stack([length * np.cos(theta), length * np.sin(theta)])
    jump[fresh] = 0.0
    total = np.cumsum(jump, axis=0)
    last = np.maximum.accumulate(np.where(fresh, np.arange(n), -1))
    base = np.where((last >= 0)[:, None], uniform[np.maximum(last, 0)], here)
    since = total - np.where((last >= 0)[:, None], total[np.maximum(last, 0)], 0.0)
    return base + since


def _walk(playfield: Playfield, start: np.ndarray, steps: int, mean: float,
          rng: np.random.Generator) -> tuple[np.ndarray, BeamHits]:
    """A walk of up to ``steps`` segments from ``start``, with its beam crossings in order."""
    pieces = [start[None, :]]
    found: list[BeamHits] = []
    done, rate, idle = 0, 0.0, 0
    here = start
    while done < steps and idle < 20:
        want = steps - done
        # a small first block measures how many proposals survive, so later ones fit the need
        n = 256 if rate == 0 else int(min(_BLOCK, max(64, 1.1 * want / rate + 16)))
        block, hits = _block(playfield, here, _proposals(rng, here, n, mean, playfield.box))
        kept = len(block) - 1
        rate = max(0.01, kept / n) if kept else max(0.01, rate / 2)
        idle = 0 if kept else idle + 1
        got = min(kept, want)
        if got == 0:
            continue
        keep = hits.segment < got
        found.append(BeamHits(hits.segment[keep] + done, hits.t[keep], hits.beam[keep],
                              hits.point[keep], hits.forward[keep]))
        pieces.append(block[1:got + 1])
        here = block[got]
        done += got
    path = np.concatenate(pieces)
    empty = np.zeros(0, dtype=np.int64)
    if not found:
        return path, BeamHits(empty, np.zeros(0), empty, np.zeros((0, 2)), empty.astype(bool))
    return path, BeamHits(*(np.concatenate([getattr(h, f) for h in found])
                            for f in ("segment", "t", "beam", "point", "forward")))


def _block(playfield: Playfield, here: np.ndarray,
           proposals: np.ndarray) -> tuple[np.ndarray, BeamHits]:
    """The proposals a body can walk through in order from ``here``, dropping unreachable ones.

    Each round checks the pair of consecutive kept points at every unchecked position and drops
    the far end of each pair that fails; a checked pair is never broken again (only far ends of
    failed pairs are dropped), so the kept points form a walk once no unchecked pair is left.
    When few positions are left, each tries a window of its next proposals at once, which ends
    the long tail of a point in a dead end in a few rounds.
    """
    chain = np.concatenate([here[None, :], proposals[playfield.points_ok(proposals)]])
    kept = np.arange(len(chain))
    checked = np.zeros(max(len(kept) - 1, 0), dtype=bool)
    tries = np.zeros(len(kept), dtype=np.int64)
    rows: list[tuple[np.ndarray, ...]] = []
    for _ in range(_ROUNDS):
        todo = np.flatnonzero(~checked)
        if len(todo) == 0:
            break
        width = max(1, min(32, 256 // len(todo)))
        offsets = np.arange(1, width + 1)
        first = todo[:, None]
        ends = np.minimum(first + offsets[None, :], len(kept) - 1)
        a, b = kept[np.broadcast_to(first, ends.shape)].ravel(), kept[ends].ravel()
        ok, hits = playfield.check(chain[a], chain[b])
        rows.append((a[hits.segment], b[hits.segment], hits.t, hits.beam, hits.point,
                     hits.forward))
        ok = ok.reshape(ends.shape) & (first + offsets[None, :] < len(kept))
        drop = np.zeros(len(kept), dtype=bool)
        if width == 1:
            checked[todo[ok[:, 0]]] = True
            bad = np.zeros(len(kept), dtype=bool)
            bad[todo[~ok[:, 0]]] = True
            # in a run of failed pairs only every other one counts: once the far end of one goes,
            # the next pair (which starts there) is moot, and its own far end may well be fine
            idx = np.arange(len(kept))
            run = np.maximum.accumulate(np.where(bad & ~np.roll(bad, 1), idx, 0))
            failed = idx[bad & ((idx - run) % 2 == 0)]
            tries[failed] += 1
            # a point that sees none of many proposals is in a corner: it goes itself (the pair
            # before it is then new), rather than letting it eat the rest of the block
            stuck = failed[(tries[failed] >= _TRIES) & (failed > 0)]
            drop[failed + 1] = True
            drop[stuck + 1] = False
            drop[stuck] = True
            checked[stuck - 1] = False
        else:
            # in order, so that a position dropped by an earlier one is not resolved itself
            for i, row in zip(todo.tolist(), ok, strict=True):
                if drop[i]:
                    continue
                hit = np.flatnonzero(row)
                o = int(hit[0]) + 1 if len(hit) else width + 1
                checked[i] = len(hit) > 0
                tries[i] += o - 1
                if not len(hit) and i > 0 and tries[i] >= _TRIES:
                    drop[i] = True
                    before = i - 1
                    while before > 0 and drop[before]:
                        before -= 1
                    checked[before] = False  # its pair ended at the point that goes
                    continue
                drop[i + 1:min(i + o, len(kept))] = True
        # a checked position's next kept point only goes when that position is unmarked above,
        # so the marks carry over to the points that stay
        stay = ~drop
        kept, checked = kept[stay], np.append(checked, False)[stay][:-1]
        tries = tries[stay]
    todo = np.flatnonzero(~checked)
    if len(todo):  # cut the block where the rounds ran out
        kept = kept[:todo[0] + 1]
    nxt = np.full(len(chain), -1, dtype=np.int64)
    nxt[kept[:-1]] = kept[1:]
    position = np.full(len(chain), -1, dtype=np.int64)
    position[kept] = np.arange(len(kept))
    if rows:
        a, b, t, beam, point, fwd = (np.concatenate(c) for c in zip(*rows, strict=True))
        real = nxt[a] == b
        a, t, beam, point, fwd = a[real], t[real], beam[real], point[real], fwd[real]
        seg = position[a]
        order = np.lexsort((beam, t, seg))
        seg, t, beam, point, fwd = seg[order], t[order], beam[order], point[order], fwd[order]
        # a pair can be checked twice (a window saw it before the point after its start went)
        first = np.ones(len(seg), dtype=bool)
        first[1:] = (seg[1:] != seg[:-1]) | (t[1:] != t[:-1]) | (beam[1:] != beam[:-1])
        hits = BeamHits(seg[first], t[first], beam[first], point[first], fwd[first])
    else:
        empty = np.zeros(0, dtype=np.int64)
        hits = BeamHits(empty, np.zeros(0), empty, np.zeros((0, 2)), empty.astype(bool))
    return chain[kept], hits


def _path_home(playfield: Playfield, here: np.ndarray, home: np.ndarray,
               rng: np.random.Generator, mean: float) -> tuple[np.ndarray, BeamHits]:
    """Segments back to ``home``: direct if possible, else through random waypoints."""
    tail: list[np.ndarray] = []
    found: list[BeamHits] = []
    for _ in range(500):
        ok, hits = playfield.check(here[None, :], home[None, :])
        if ok[0]:
            found.append(BeamHits(hits.segment + len(tail), hits.t, hits.beam, hits.point,
                                  hits.forward))
            tail.append(home)
            hits = BeamHits(*(np.concatenate([getattr(h, f) for h in found])
                              for f in ("segment", "t", "beam", "point", "forward")))
            order = np.lexsort((hits.t, hits.segment))
            return np.array(tail), BeamHits(hits.segment[order], hits.t[order],
                                            hits.beam[order], hits.point[order],
                                            hits.forward[order])
        length = rng.exponential(mean)
        theta = rng.uniform(0, 2 * math.pi)
        cand = here + length * np.array([math.cos(theta), math.sin(theta)])
        if not playfield.points_ok(cand[None, :])[0]:
            continue
        ok, hits = playfield.check(here[None, :], cand[None, :])
        if ok[0]:
            found.append(BeamHits(hits.segment + len(tail), hits.t, hits.beam, hits.point,
                                  hits.forward))
            tail.append(cand)
            here = cand
    raise BeamfilterError("could not close the path back to its start")
