"""Ground truth for tests and demos (docs/simulate.md): a body moving along a random polyline in
``X``.

The simulator knows nothing of ``G`` or the filters: the sensor word comes from intersecting the
polyline with the environment's beams, and the true region after each crossing from a
:class:`RegionTruth`, the side of the crossed beam piece the body went to. By default that is
the decomposition (:class:`~beamfilter.geometry.crossings.DecompositionRegions`); the test suite
plugs in an exact arrangement of its own, so that a wrong decomposition cannot supply the "truth"
it is tested against.

The walk (see :mod:`beamfilter.simulate_walk`) moves on the free space cut along the beams into
triangles (:mod:`beamfilter.geometry.walk_mesh`): its segments are free by construction, or followed
through the triangles in numpy where they cross into the next cell, which also gives their beam
crossings; a walk of ``n`` steps costs time linear in ``n``. The exact one-segment-at-a-time
reader of any polyline's crossings, :func:`~beamfilter.geometry.crossings.polyline_crossings`,
lives in the geometry layer (re-exported here).

The simulator's layer sits right above the geometry: it imports only the model, the geometry
and the values below them, and the graph, filters, topology and everything above may use it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np
import shapely

from beamfilter.caching import cached_on
from beamfilter.environment import Point2
from beamfilter.errors import BeamfilterError, PathError
from beamfilter.geometry.crossings import (
    CLEARANCE,
    MIN_ANGLE,
    Crossing,
    DecompositionRegions,
    polyline_crossings,
)
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.geometry.walk_mesh import BeamHits, join_hits
from beamfilter.observation import Observation, Word
from beamfilter.simulate_walk import Playfield, path_home, walk

__all__ = [
    "CLEARANCE",
    "MIN_ANGLE",
    "Crossing",
    "DecompositionRegions",
    "PathError",
    "RegionTruth",
    "SimulatedPath",
    "polyline_crossings",
    "random_free_point",
    "simulate",
]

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


@dataclass(frozen=True, eq=False)
class SimulatedPath:
    """A simulated body path with its sensor word and its true region sequence.

    ``xy`` holds the path's points as an ``(n + 1, 2)`` array; :attr:`path` gives them as
    tuples (made on first use: a long walk's million tuples take longer than the walk).
    """

    xy: np.ndarray
    word: Word
    regions: tuple[str, ...]
    crossing_data: tuple[Crossing, ...] | _Crossings = field(default=(), repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "xy", np.asarray(self.xy, dtype=float).reshape(-1, 2))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimulatedPath):
            return NotImplemented
        return (self.word == other.word and self.regions == other.regions
                and np.array_equal(self.xy, other.xy))

    __hash__ = None  # type: ignore[assignment]

    @cached_property
    def path(self) -> tuple[Point2, ...]:
        """The points of the path, from its start."""
        return tuple(map(tuple, self.xy.tolist()))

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
            "path": self.xy.tolist(),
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


def _field(d: Decomposition) -> tuple[Playfield, DecompositionRegions]:
    """The decomposition's playfield and interval lookup, built once per decomposition."""
    return (cached_on(d, _playfield), cached_on(d, DecompositionRegions))


def _playfield(d: Decomposition) -> Playfield:
    return Playfield(d.environment, _playground(d))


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
             start: Point2 | None = None, closed: bool = False,
             truth: RegionTruth | None = None) -> SimulatedPath:
    """Move a body along a random polyline of ``steps`` segments and report what it produced.

    The walk moves on a triangulation of the free space (docs/simulate.md): each step goes to a
    random point of the body's triangle or of one of its edges, so every segment is free by
    construction.

    Parameters
    ----------
    d
        The decomposition of the environment.
    steps
        Number of polyline segments (a closed walk may take a few more to come home).
    seed
        Seed of the random generator; the same seed gives the same path.
    start
        Start point; random (uniform in ``X``, away from beams) when omitted.
    closed
        Return to the start point at the end (a loop path).
    truth
        Where the true regions come from; default the decomposition itself
        (:class:`DecompositionRegions`). Tests give an independent truth.

    Raises
    ------
    LocationError
        If ``start`` is not a point of ``X`` off the beams.
    BeamfilterError
        If ``start`` is within ``CLEARANCE`` tolerances of a wall, an obstacle, a beam end or a
        beam crossing.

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
    home = np.array(start, dtype=float)
    path, tris, hits = walk(playfield, home, steps - int(closed and steps > 0), rng)
    if closed and steps > 0:
        tail, tail_hits = path_home(playfield, path, tris, home, rng)
        hits = join_hits((hits, 0), (tail_hits, len(path) - 1))
        path = np.concatenate([path, tail])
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
    # observation 2 * beam (forward) or 2 * beam + 1 (backward), shared by every crossing
    table = np.empty(2 * len(beams), dtype=object)
    table[0::2] = [Observation(bm.label) for bm in beams]
    table[1::2] = [Observation(bm.label, negative=bm.directed) for bm in beams]
    word = tuple(table[2 * hits.beam + 1 - hits.forward.astype(np.int64)].tolist())
    beam_ids = np.array([bm.id for bm in beams], dtype=object)
    data = _Crossings(hits.point, lookup.interval_ids(hits.beam, hits.point)
                      if len(hits.beam) else np.zeros(0, dtype=object),
                      beam_ids[hits.beam] if len(beams) else np.zeros(0, dtype=object),
                      word, hits.forward)
    return SimulatedPath(path, word, regions, data)
