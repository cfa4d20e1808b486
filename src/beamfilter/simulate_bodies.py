"""Ground truth for several bodies (docs/bodies.md, docs/simulate.md): bodies moved one at a time.

Each body follows its own random polyline, simulated with :func:`beamfilter.simulate.simulate`
(so its crossings and regions come from geometry, not from ``G``). The beams cannot tell bodies
apart and never see two crossings at once, and time is ignored, so any interleaving of the bodies'
crossing sequences is a possible history: one is drawn uniformly at random (every body waits
while another crosses). The result is the merged sensor word and the true assignment of regions to
bodies after each observation, which every multi-body filter must contain.

:func:`ring_environment` builds the paper's Fig. 11 family: a ring around one obstacle cut into
``k`` rooms by ``k`` undirected beams.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from beamfilter.environment import Beam, Environment, Obstacle, Point2, validate
from beamfilter.errors import BeamfilterError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.observation import Word
from beamfilter.simulate import RegionTruth, SimulatedPath, simulate

__all__ = ["MultiBodyPath", "ring_environment", "simulate_bodies"]


@dataclass(frozen=True)
class MultiBodyPath:
    """Several simulated bodies and what the beams reported.

    Attributes
    ----------
    bodies
        Each body's own simulated path (its word and region sequence).
    word
        The merged sensor word.
    movers
        For each observation of :attr:`word`, the index of the body that crossed.
    assignments
        The true region of every body (ids, body ``i`` at position ``i``) before the first
        observation and after each one: ``len(word) + 1`` tuples.
    """

    bodies: tuple[SimulatedPath, ...]
    word: Word
    movers: tuple[int, ...]
    assignments: tuple[tuple[str, ...], ...]

    @property
    def n_bodies(self) -> int:
        return len(self.bodies)

    @property
    def assignment_indices(self) -> tuple[tuple[int, ...], ...]:
        """:attr:`assignments` as region indices (``r1`` is 0)."""
        return tuple(tuple(int(r[1:]) - 1 for r in a) for a in self.assignments)

    def occupancies(self, n_regions: int) -> tuple[tuple[int, ...], ...]:
        """The true occupancy vector (bodies per region) before and after each observation."""
        out = []
        for a in self.assignment_indices:
            counts = [0] * n_regions
            for r in a:
                counts[r] += 1
            out.append(tuple(counts))
        return tuple(out)

    def to_json(self) -> dict[str, object]:
        return {
            "word": [str(o) for o in self.word],
            "movers": list(self.movers),
            "assignments": [list(a) for a in self.assignments],
            "paths": [[[x, y] for x, y in b.path] for b in self.bodies],
        }


def simulate_bodies(d: Decomposition, n_bodies: int, steps: int = 10, *,
                    seed: int | None = None, starts: Sequence[Point2] | None = None,
                    start_regions: Sequence[str] | None = None,
                    truth: RegionTruth | None = None) -> MultiBodyPath:
    """Move ``n_bodies`` bodies on random polylines and interleave their crossings at random.

    Parameters
    ----------
    d
        The decomposition of the environment.
    n_bodies
        Number of bodies.
    steps
        Polyline segments per body.
    seed
        Seed of everything random; the same seed gives the same history.
    starts
        One start point per body; default random points of ``X``.
    start_regions
        Instead of ``starts``: one region id per body; the body starts at that region's sample
        point (so ``["r1", "r1"]`` starts two bodies together in ``r1``).
    truth
        Where the true regions come from, as for :func:`~beamfilter.simulate.simulate`.

    Examples
    --------
    >>> from beamfilter.geometry.decomposition import decompose
    >>> d = decompose(ring_environment(3))
    >>> sim = simulate_bodies(d, 2, steps=6, seed=3, start_regions=["r1", "r1"])
    >>> sim.assignments[0], len(sim.assignments) == len(sim.word) + 1
    (('r1', 'r1'), True)
    >>> len(sim.movers) == len(sim.word)
    True
    """
    if isinstance(n_bodies, bool) or not isinstance(n_bodies, int) or n_bodies < 1:
        raise BeamfilterError(f"the number of bodies must be a positive integer, got {n_bodies!r}")
    if starts is not None and start_regions is not None:
        raise BeamfilterError("give starts or start_regions, not both")
    points: list[Point2 | None]
    if start_regions is not None:
        if len(start_regions) != n_bodies:
            raise BeamfilterError(
                f"{len(start_regions)} start regions for {n_bodies} bodies")
        points = [d.regions[_region_index(d, r)].sample for r in start_regions]
    elif starts is not None:
        if len(starts) != n_bodies:
            raise BeamfilterError(f"{len(starts)} start points for {n_bodies} bodies")
        points = list(starts)
    else:
        points = [None] * n_bodies
    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, 2**31 - 1, size=n_bodies)
    bodies = tuple(simulate(d, steps, seed=int(s), start=p, truth=truth)
                   for s, p in zip(seeds, points, strict=True))

    movers = _interleaving(rng, [len(b.word) for b in bodies])
    position = [0] * n_bodies
    current = [b.regions[0] for b in bodies]
    assignments = [tuple(current)]
    word = []
    for i in movers:
        k = position[i]
        word.append(bodies[i].word[k])
        current[i] = bodies[i].regions[k + 1]
        assignments.append(tuple(current))
        position[i] += 1
    return MultiBodyPath(bodies, tuple(word), tuple(movers), tuple(assignments))


def _interleaving(rng: np.random.Generator, counts: list[int]) -> list[int]:
    """A uniformly random interleaving of sequences of the given lengths, as the index of the
    sequence each element comes from: a random permutation of the multiset of indices is
    exactly that, drawn in linear time."""
    movers = np.repeat(np.arange(len(counts)), counts)
    rng.shuffle(movers)
    return movers.tolist()


def _region_index(d: Decomposition, region_id: str) -> int:
    try:
        return d.index_of(region_id)
    except KeyError:
        raise BeamfilterError(
            f"unknown region {region_id!r} (regions are r1..r{len(d.regions)})") from None


def ring_environment(k: int = 3, *, size: float = 10.0, hole: float = 4.0,
                     directed: bool = False, labels: int | None = None) -> Environment:
    """A ring of ``k`` rooms around one square obstacle, cut by ``k`` beams (paper Fig. 11 for 3).

    The beams run radially from the obstacle to the wall, labelled ``a``, ``b``, … (``b1``,
    ``b2``, … beyond 26). Neighbouring rooms share exactly one beam.

    Parameters
    ----------
    k
        Number of beams and rooms (at least 1; one beam leaves one room around the obstacle).
    size, hole
        Side of the square wall and of the central obstacle.
    directed
        Make every beam directed.
    labels
        Use only this many distinct labels, repeating around the ring (``2``: ``a b a b …``),
        so that beams are indistinguishable; default one label per beam.

    Examples
    --------
    >>> from beamfilter.geometry.decomposition import decompose
    >>> len(decompose(ring_environment(5)).regions)
    5
    >>> [b.label for b in ring_environment(5, labels=2).beams]
    ['a', 'b', 'a', 'b', 'a']
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise BeamfilterError(f"a ring needs a positive number of beams, got {k!r}")
    n_labels = k if labels is None else labels
    if isinstance(n_labels, bool) or not isinstance(n_labels, int) or n_labels < 1:
        raise BeamfilterError(f"labels must be a positive integer, got {labels!r}")
    c = size / 2
    h = hole / 2
    wall = ((0.0, 0.0), (size, 0.0), (size, size), (0.0, size))
    obstacle = Obstacle("o1", ((c - h, c - h), (c + h, c - h), (c + h, c + h), (c - h, c + h)))
    beams = []
    for j in range(k):
        # an offset keeps every beam off the squares' corners and diagonals
        theta = 2 * math.pi * j / k + 0.3
        u, v = math.cos(theta), math.sin(theta)
        scale = max(abs(u), abs(v))
        p = (c + h * u / scale, c + h * v / scale)
        q = (c + c * u / scale, c + c * v / scale)
        i = j % n_labels
        label = chr(ord("a") + i) if n_labels <= 26 else f"b{i + 1}"
        beams.append(Beam(f"beam{j + 1}", p, q, label=label, directed=directed))
    return validate(Environment(boundary=wall, obstacles=(obstacle,), beams=tuple(beams)))
