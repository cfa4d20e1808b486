"""``goal tight --budget K``: the K beams from a candidate set that most reduce ambiguity.

Ambiguity is measured on ``N`` simulated walks of ``S`` steps, drawn once on the given plan and
replayed unchanged on every plan tried, so that plans are compared on the same bodies:

- **possible share** (the objective): after each step of each walk, the share of the free space
  covered by the regions the region filter still allows, averaged over all steps. More beams never
  make it larger: a path consistent with the new plan's word is consistent with the old plan's
  word, and each region of the new plan lies inside one of the old plan's, so the possible set
  only shrinks.
- **possible regions**: the mean number of regions the filter allows after each observation, and
  the number of regions. Reported beside the share; not the objective, since splitting a region
  raises the count although it tells more (an empty room scores 1).

Candidates are segments between obstacle vertices, wall vertices and regularly spaced points on
the wall, free of obstacles (ends on vertices are moved a little into an edge, see
:func:`beamfilter.advise.geometry.nudged`). Selection is greedy with lazy evaluation (each
candidate's last gain bounds its next one; only the top of the queue is re-evaluated). Ambiguity
is not submodular, so lazy greedy is a heuristic: :func:`exhaustive` finds the true optimum on
small cases (the benchmark compares them).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString

from beamfilter.advise.geometry import Mounts, nudged
from beamfilter.advise.plan import AddedBeam, Advice, fresh_names, with_beams
from beamfilter.environment import Beam, Environment, Point2, validate
from beamfilter.errors import AdviseError, InvalidEnvironmentError
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.observation import Observation
from beamfilter.simulate import simulate

__all__ = ["Ambiguity", "Candidate", "advise_tight", "ambiguity", "candidates", "exhaustive",
           "walks"]

Progress = Callable[[int, int], None]
Path = tuple[Point2, ...]


@dataclass(frozen=True)
class Candidate:
    """A candidate beam: ``p → q`` (a ray when ``ray``), mounted on ``joins``."""

    p: Point2
    q: Point2
    joins: tuple[str, str]
    ray: bool = False

    @property
    def length(self) -> float:
        return math.dist(self.p, self.q)


@dataclass(frozen=True)
class Ambiguity:
    """Ambiguity of one plan on the fixed walks (see the module docstring)."""

    share: float
    regions: float
    n_regions: int
    per_walk: tuple[float, ...]


def walks(d: Decomposition, n: int, steps: int, seed: int) -> list[Path]:
    """``n`` random walks of ``steps`` segments on ``d``'s plan, from seeds ``seed, seed+1, …``."""
    return [simulate(d, steps, seed=seed + k).path for k in range(n)]


def _box(d: Decomposition) -> shapely.Geometry:
    """Where unbounded regions are measured: the box the simulated bodies roam."""
    env = d.environment
    if env.bounded:
        return env.wall
    geoms = [o.shape for o in env.obstacles] + [LineString([iv.start, iv.end])
                                                 for iv in d.intervals]
    if not geoms:
        return env.wall
    xmin, ymin, xmax, ymax = shapely.GeometryCollection(geoms).bounds
    pad = 0.25 * max(xmax - xmin, ymax - ymin, 1.0)
    return shapely.box(xmin - pad, ymin - pad, xmax + pad, ymax + pad)


def ambiguity(env: Environment, paths: Sequence[Path],
              fallback: Sequence[float] | None = None) -> Ambiguity:
    """The ambiguity of ``env`` on ``paths`` (``fallback`` is accepted for symmetry and unused:
    walks are replayed as they are, see :func:`crossing_codes`)."""
    d = decompose(env)
    g = region_graph(d)
    f = RegionFilter(g)
    box = _box(d)
    if env.bounded:
        areas = np.array([r.polygon.area for r in d.regions])
    else:
        areas = np.array([r.polygon.intersection(box).area for r in d.regions])
    total = float(areas.sum()) or 1.0
    lines = _interval_array(d)
    observations = [Observation(iv.label, negative=False) for iv in d.intervals]
    per_walk: list[float] = []
    counts: list[int] = []
    for path in paths:
        segment, forward, interval = crossing_codes(lines, path)
        word = [Observation(observations[k].label, negative=d.intervals[k].directed and not fw)
                for k, fw in zip(interval.tolist(), forward.tolist(), strict=True)]
        states = f.run(word).states
        ends = np.searchsorted(segment, np.arange(len(path) - 1), side="right")
        shares = [float(areas[list(states[min(int(n), len(states) - 1)].indices)].sum()) / total
                  for n in ends]
        per_walk.append(float(np.mean(shares)) if shares else 1.0)
        counts += [len(s.indices) for s in states[1:]]
    return Ambiguity(float(np.mean(per_walk)) if per_walk else 1.0,
                     float(np.mean(counts)) if counts else float(len(d.regions)),
                     len(d.regions), tuple(per_walk))


def _interval_array(d: Decomposition) -> np.ndarray:
    return np.array([[iv.start, iv.end] for iv in d.intervals], dtype=float).reshape(-1, 2, 2)


def crossing_codes(lines: np.ndarray, path: Sequence[Point2]) -> tuple[np.ndarray, np.ndarray,
                                                                          np.ndarray]:
    """The crossings of a polyline with intervals ``lines`` (``(m, 2, 2)``), in order along it:
    the segment index of each, whether it goes from the interval's right to its left, and the
    interval index.

    Written with numpy rather than through :func:`beamfilter.simulate.polyline_crossings`: one
    broadcast over all segments and intervals is what makes scoring hundreds of candidate plans
    affordable. It agrees with the simulator on every walk the simulator accepts (a unit test
    checks it); walks through a crossing point, which the simulator refuses, are not produced by
    the seeded walks on the plan they were drawn on, and have measure zero on the others.
    """
    pts = np.asarray(path, dtype=float)
    if len(pts) < 2 or len(lines) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, np.zeros(0, dtype=bool), empty
    a, b = pts[:-1], pts[1:]
    c, e = lines[:, 0], lines[:, 1]
    r = b - a  # (s, 2)
    s_ = e - c  # (m, 2)
    denom = r[:, None, 0] * s_[None, :, 1] - r[:, None, 1] * s_[None, :, 0]
    diff = c[None, :, :] - a[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (diff[..., 0] * s_[None, :, 1] - diff[..., 1] * s_[None, :, 0]) / denom
        u = (diff[..., 0] * r[:, None, 1] - diff[..., 1] * r[:, None, 0]) / denom
    hit = (denom != 0) & (t > 0) & (t < 1) & (u > 0) & (u < 1)
    seg, iv = np.nonzero(hit)
    order = np.lexsort((t[seg, iv], seg))
    seg, iv = seg[order], iv[order]
    # the beam's direction crossed with the path's: positive when going right to left
    forward = denom[seg, iv] < 0
    return seg, forward, iv


def candidates(env: Environment, *, wall_points: int = 24,
               limit: int | None = 200, seed: int = 0) -> list[Candidate]:
    """Free segments between obstacle vertices, wall vertices and ``wall_points`` evenly spaced
    wall points; at most ``limit`` of them (a seeded random choice), shortest first."""
    env = validate(env)
    mounts = Mounts(env)
    points: list[tuple[str, Point2, bool]] = []  # (mount, point, is a vertex)
    for o in env.obstacles:
        ring = mounts.ring_of(o.id)
        points += [(o.id, v, True) for v in list(ring.coords)[:-1]]
    wall = mounts.target_ring
    if env.bounded:
        points += [("wall", v, True) for v in list(wall.coords)[:-1]]
    step = wall.length / max(wall_points, 1)
    points += [("wall", (pt.x, pt.y), False) for pt in
               (wall.interpolate(step * (k + 0.5)) for k in range(wall_points))]
    pairs: list[tuple[tuple[str, Point2, bool], tuple[str, Point2, bool]]] = []
    for first, second in itertools.combinations(points, 2):
        if first[0] == second[0] and first[0] != "wall":
            continue
        if first[0] == "wall" and (second[0] == "wall" and not env.bounded):
            continue
        if first[0] == "wall" and second[0] != "wall":
            first, second = second, first
        pairs.append((first, second))
    if not pairs:
        return []
    # screen all pairs at once (inside the free space), then check the survivors one by one in
    # a seeded random order until ``limit`` are found: most pairs of a big plan cross obstacles
    segs = shapely.linestrings(np.array([[a[1], b[1]] for a, b in pairs], dtype=float))
    inside = np.flatnonzero(shapely.covers(mounts.zone, segs))
    rng = np.random.default_rng(seed)
    order = rng.permutation(inside) if limit is not None else inside
    out: list[Candidate] = []
    for k in order.tolist():
        (ma, a, va), (mb, b, vb) = pairs[k]
        a2 = nudged(mounts.ring_of(ma), a, b) if va else a
        b2 = nudged(mounts.ring_of(mb), b, a) if vb else b
        if mounts.is_free(a2, b2):
            out.append(Candidate(a2, b2, (ma, mb), ray=not env.bounded and mb == "wall"))
            if limit is not None and len(out) >= limit:
                break
    out.sort(key=lambda c: c.length)
    return out


class _Scorer:
    """Ambiguity of the plan plus a set of candidates, computed once per set."""

    def __init__(self, env: Environment, cands: Sequence[Candidate], paths: Sequence[Path],
                 names: Sequence[str]) -> None:
        self.env, self.cands, self.paths, self.names = env, cands, paths, names
        self.cache: dict[tuple[int, ...], Ambiguity | None] = {}
        self.evaluations = 0

    def beams(self, chosen: Sequence[int]) -> tuple[Beam, ...]:
        return tuple(Beam(self.names[k], self.cands[c].p, self.cands[c].q, label=self.names[k],
                          directed=True, ray=self.cands[c].ray)
                     for k, c in enumerate(chosen))

    def score(self, chosen: tuple[int, ...], fallback: Sequence[float] | None) -> Ambiguity | None:
        key = tuple(chosen)
        if key not in self.cache:
            self.evaluations += 1
            try:
                plan = validate(with_beams(self.env, self.beams(chosen)))
                self.cache[key] = ambiguity(plan, self.paths, fallback)
            except InvalidEnvironmentError:
                self.cache[key] = None
        return self.cache[key]


def advise_tight(env: Environment, budget: int, *, n_walks: int = 20, steps: int = 30,
                 seed: int = 0, limit: int | None = 200,
                 progress: Progress | None = None) -> Advice:
    """Up to ``budget`` beams chosen greedily (lazy evaluation) to cut the possible share.

    Examples
    --------
    >>> import beamfilter as bf
    >>> advice = advise_tight(bf.examples.plan("insufficient").environment, 1, n_walks=3,
    ...                       steps=8, limit=20)
    >>> len(advice.added), advice.curve[1]["share"] <= advice.curve[0]["share"]
    (1, True)
    """
    if budget < 0:
        raise AdviseError(f"must be at least 0, got {budget}", where="budget")
    env = validate(env)
    d = decompose(env)
    paths = walks(d, n_walks, steps, seed)
    cands = candidates(env, limit=limit, seed=seed)
    names = fresh_names(env, max(budget, 1))
    scorer = _Scorer(env, cands, paths, names)
    chosen, curve, notes = _greedy(scorer, budget, progress)
    beams = scorer.beams(chosen)
    added = tuple(
        AddedBeam(b, f"cuts the mean possible share from {curve[k]['share']:.3f} to "
                     f"{curve[k + 1]['share']:.3f}", cands[c].joins)
        for k, (b, c) in enumerate(zip(beams, chosen, strict=True)))
    achieved = (f"mean possible share {curve[-1]['share']:.3f} (from {curve[0]['share']:.3f}) "
                f"with {len(added)} beam(s)")
    if not cands:
        notes.append("no free candidate segment between obstacles and the wall")
    return Advice("tight", with_beams(env, beams), added, achieved=achieved, exact=False,
                  notes=tuple(notes), curve=tuple(curve), already_met=budget == 0)


def _row(k: int, a: Ambiguity) -> dict[str, float]:
    return {"beams": k, "share": a.share, "possible_regions": a.regions,
            "regions": a.n_regions}


def _greedy(scorer: _Scorer, budget: int,
            progress: Progress | None) -> tuple[list[int], list[dict[str, float]], list[str]]:
    base = scorer.score((), None)
    assert base is not None
    current = base
    chosen: list[int] = []
    curve = [_row(0, base)]
    notes: list[str] = []
    if budget == 0:
        return chosen, curve, notes
    n = len(scorer.cands)
    total = n + 4 * budget
    done = 0
    # heap of (-gain bound, candidate, round the bound was computed in)
    heap: list[tuple[float, int, int]] = []
    for c in range(n):
        a = scorer.score((c,), base.per_walk)
        gain = -math.inf if a is None else base.share - a.share
        heap.append((-gain, c, 0))
        done += 1
        if progress is not None:
            progress(min(done, total), total)
    heapq.heapify(heap)
    for rnd in range(budget):
        pick = None
        while heap:
            neg, c, stamp = heapq.heappop(heap)
            if neg == math.inf:
                break
            if stamp == rnd:
                pick = (c, -neg)
                break
            a = scorer.score((*chosen, c), current.per_walk)
            gain = -math.inf if a is None else current.share - a.share
            heapq.heappush(heap, (-gain, c, rnd))
            done += 1
            if progress is not None:
                progress(min(done, total), total)
        if pick is None or pick[1] <= 1e-12:
            notes.append(f"stopped after {len(chosen)} beam(s): no candidate reduces the mean "
                         "possible share further")
            break
        chosen.append(pick[0])
        a = scorer.score(tuple(chosen), current.per_walk)
        assert a is not None
        current = a
        curve.append(_row(len(chosen), a))
    if progress is not None:
        progress(total, total)
    return chosen, curve, notes


def greedy_plain(scorer: _Scorer, budget: int) -> list[int]:
    """Greedy without lazy evaluation: every candidate re-evaluated every round (the peer)."""
    base = scorer.score((), None)
    assert base is not None
    current = base
    chosen: list[int] = []
    for _ in range(budget):
        best: tuple[float, int] | None = None
        for c in range(len(scorer.cands)):
            if c in chosen:
                continue
            a = scorer.score((*chosen, c), current.per_walk)
            if a is not None and (best is None or a.share < best[0]):
                best = (a.share, c)
        if best is None or best[0] >= current.share - 1e-12:
            break
        chosen.append(best[1])
        nxt = scorer.score(tuple(chosen), current.per_walk)
        assert nxt is not None
        current = nxt
    return chosen


def exhaustive(scorer: _Scorer, budget: int) -> tuple[tuple[int, ...], float]:
    """The best set of exactly ``budget`` candidates, by trying them all (small cases only)."""
    base = scorer.score((), None)
    assert base is not None
    best: tuple[tuple[int, ...], float] = ((), base.share)
    for combo in itertools.combinations(range(len(scorer.cands)), budget):
        a = scorer.score(combo, base.per_walk)
        if a is not None and a.share < best[1] - 1e-12:
            best = (combo, a.share)
    return best
