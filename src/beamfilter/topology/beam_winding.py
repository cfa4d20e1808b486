"""Winding numbers of a sufficient DDD collection by counting (the paper's Sec. 6.1–6.2).

No group arithmetic: one integer counter per beam (positive minus negative crossings), then each
forest beam's count is added to the winding number of every obstacle its loop encloses, with the
loop's orientation as sign. For a perfect collection every loop encloses exactly one obstacle, so
the counters are the winding numbers, up to each beam's orientation. :class:`WindingCounter`
keeps them up to date one observation at a time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from beamfilter.errors import UnknownNameError
from beamfilter.filters.tables import encode_word
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.observation import Observation
from beamfilter.topology.basis import winding_around
from beamfilter.topology.beam_basis import Forest, beam_loop_paths, sufficient_forest

__all__ = ["WindingCounter", "beam_counts", "winding_counters", "winding_table"]


def winding_table(graph: RegionGraph,
                  forest: Forest | None = None) -> dict[str, dict[str, int]]:
    """For each forest beam, the winding number of its loop around every obstacle (Sec. 6.2).

    These are the obstacles the loop encloses, with sign ``+1`` when it goes round them
    counterclockwise. Computed by angle sums around the anchors, so no valid basis is needed.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("sufficient_tree").graph
    >>> table = winding_table(g)
    >>> {b: [o for o, n in row.items() if n] for b, row in table.items()}
    {'b': ['o1', 'o3'], 'c': ['o1', 'o2', 'o3'], 'd': ['o3'], 'e': ['o4']}
    """
    if forest is None:
        forest = sufficient_forest(graph)
    env = graph.decomposition.environment
    anchors = {o.id: o.anchor_point for o in env.obstacles}
    return {label: winding_around(anchors, path)
            for label, path in beam_loop_paths(graph, forest).items()}


def beam_counts(graph: RegionGraph, word: Sequence[Observation]) -> dict[str, int]:
    """One counter per beam label: positive minus negative crossings (Sec. 6.1), ``O(|word|)``.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.words import Alphabet, parse_word
    >>> plan = bf.examples.plan("perfect")
    >>> env, g = plan.environment, plan.graph
    >>> beam_counts(g, parse_word("a a b' a'", Alphabet.of(env)))
    {'a': 1, 'b': -1, 'c': 0}
    """
    codes = encode_word(graph, word).astype(np.int64)
    counts = np.bincount(codes, minlength=len(graph.alphabet))
    out = dict.fromkeys(graph.decomposition.environment.labels, 0)
    for obs, c in graph.code.items():
        out[obs.label] += int(counts[c]) * (-1 if obs.negative else 1)
    return out


def _matrix(graph: RegionGraph, table: dict[str, dict[str, int]]) -> np.ndarray:
    obstacles = [o.id for o in graph.decomposition.environment.obstacles]
    m = np.zeros((len(graph.alphabet), len(obstacles)), dtype=np.int64)
    for obs, c in graph.code.items():
        row = table.get(obs.label)
        if row is not None:
            m[c] = [(-row[o] if obs.negative else row[o]) for o in obstacles]
    return m


def winding_counters(graph: RegionGraph, word: Sequence[Observation],
                     forest: Forest | None = None) -> dict[str, int]:
    """Winding numbers of a loop around every obstacle, from per-beam counters (Sec. 6.1–6.2).

    The word is assumed to be a loop (the region filter checks consistency); the result does not
    depend on the basepoint. Time ``O(|word|)``: a count per observation code, then the forest
    correction of :func:`winding_table`.

    Raises
    ------
    MethodError
        If the collection is not sufficient DDD.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.words import Alphabet, parse_word
    >>> plan = bf.examples.plan("sufficient_tree")
    >>> env, g = plan.environment, plan.graph
    >>> winding_counters(g, parse_word("f e g'", Alphabet.of(env)))  # once around o4
    {'o1': 0, 'o2': 0, 'o3': 0, 'o4': 1}
    """
    counter = WindingCounter(graph, forest)
    counter.update_many(word)
    return counter.winding()


class WindingCounter:
    """The constant-time winding filter of Sec. 6.1–6.2: ``v_{k+1} = φ(v_k, y_{k+1})``.

    Keeps one integer per observation code; :meth:`winding` applies the forest correction.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.observation import Observation
    >>> g = bf.examples.plan("perfect").graph
    >>> counter = WindingCounter(g)
    >>> for label in "abb":
    ...     counter.update(Observation(label))
    >>> counter.winding()
    {'o1': 1, 'o2': 2, 'o3': 0}
    """

    def __init__(self, graph: RegionGraph, forest: Forest | None = None) -> None:
        if forest is None:
            forest = sufficient_forest(graph)
        self.graph = graph
        self.forest = forest
        self._matrix = _matrix(graph, winding_table(graph, forest))
        self._code = graph.code
        self._counts = np.zeros(len(graph.alphabet), dtype=np.int64)
        self._obstacles = [o.id for o in graph.decomposition.environment.obstacles]

    def update(self, observation: Observation) -> None:
        """Count one observation (constant time)."""
        c = self._code.get(observation)
        if c is None:
            raise UnknownNameError("observation", str(observation),
                                   [str(o) for o in self.graph.alphabet])
        self._counts[c] += 1

    def update_many(self, word: Sequence[Observation]) -> None:
        """Count a whole word at once (vectorised)."""
        codes = encode_word(self.graph, word).astype(np.int64)
        self._counts += np.bincount(codes, minlength=len(self._counts))

    def winding(self) -> dict[str, int]:
        """The winding number around every obstacle of the loop counted so far."""
        v = self._counts @ self._matrix
        return {o: int(n) for o, n in zip(self._obstacles, v.tolist(), strict=True)}
