"""The region graph ``G`` (docs/environments.md): a labelled directed multigraph over the regions.

For every interval between regions ``u`` (right of its beam) and ``v`` (left): a directed beam
``a`` gives ``u → v`` observing ``a`` and ``v → u`` observing ``a'``; an undirected one gives both
edges observing ``a``. Self-loops and parallel edges are kept, one per interval and direction.

Besides the edge list the graph holds the same edges as integer arrays (``src``, ``dst``,
``obs``), which the filters use as kernels; observation codes index :attr:`RegionGraph.alphabet`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from beamfilter.geometry.decomposition import Decomposition
from beamfilter.observation import Observation

__all__ = ["Edge", "RegionGraph", "region_graph"]


@dataclass(frozen=True, slots=True)
class Edge:
    """One edge of ``G``: crossing ``interval`` of ``beam`` from ``source`` to ``target``.

    ``forward`` is true when the crossing goes from the beam's right side to its left side.
    """

    source: int
    target: int
    observation: Observation
    beam: str
    interval: str
    forward: bool


@dataclass(frozen=True, eq=False)
class RegionGraph:
    """``G``: vertices are region indices ``0 … m-1`` (ids ``r1 … rm``), edges as above.

    The edges are held as arrays — ``src``, ``dst``, ``obs`` (codes into :attr:`alphabet`), edge
    ``2k`` crossing interval ``k`` forwards and edge ``2k + 1`` back — and :attr:`edges` builds
    the :class:`Edge` objects from them the first time it is asked for.
    """

    decomposition: Decomposition
    alphabet: tuple[Observation, ...]
    src: np.ndarray
    dst: np.ndarray
    obs: np.ndarray

    @property
    def region_ids(self) -> tuple[str, ...]:
        return tuple(f"r{k + 1}" for k in range(len(self.decomposition.regions)))

    @property
    def n_regions(self) -> int:
        return len(self.decomposition.regions)

    @cached_property
    def code(self) -> dict[Observation, int]:
        """Observation → its integer code (index into :attr:`alphabet`)."""
        return {o: i for i, o in enumerate(self.alphabet)}

    @cached_property
    def edges(self) -> tuple[Edge, ...]:
        """Every edge, in the order of :attr:`src`: interval ``k`` forwards, then back."""
        out: list[Edge] = []
        alphabet = self.alphabet
        for iv, (u, v), (there, back) in zip(
                self.decomposition.intervals, self.src.reshape(-1, 2).tolist(),
                self.obs.reshape(-1, 2).tolist(), strict=True):
            out.append(Edge(u, v, alphabet[there], iv.beam, iv.id, True))
            out.append(Edge(v, u, alphabet[back], iv.beam, iv.id, False))
        return tuple(out)

    @cached_property
    def _successors(self) -> dict[tuple[int, int], tuple[int, ...]]:
        out: dict[tuple[int, int], set[int]] = {}
        for e in self.edges:
            out.setdefault((e.source, self.code[e.observation]), set()).add(e.target)
        return {k: tuple(sorted(v)) for k, v in out.items()}

    def successors(self, region: int, observation: Observation | int) -> tuple[int, ...]:
        """Regions reachable from ``region`` by one crossing observed as ``observation``."""
        c = observation if isinstance(observation, int) else self.code.get(observation, -1)
        return self._successors.get((region, c), ())

    def out_edges(self, region: int) -> tuple[Edge, ...]:
        return tuple(e for e in self.edges if e.source == region)

    @cached_property
    def matrices(self) -> tuple[sp.csr_matrix, ...]:
        """Per observation code, the 0/1 transition matrix ``A[u, v]`` (``u → v`` possible)."""
        m = self.n_regions
        mats = []
        for c in range(len(self.alphabet)):
            sel = self.obs == c
            data = np.ones(int(sel.sum()), dtype=np.int8)
            a = sp.csr_matrix((data, (self.src[sel], self.dst[sel])), shape=(m, m))
            a.data[:] = 1  # parallel edges collapse: sequences of regions, not walks
            mats.append(a)
        return tuple(mats)

    def is_walk(self, regions: Iterable[int], word: Iterable[Observation]) -> bool:
        """Whether ``regions`` (length ``len(word) + 1``) is a walk of ``G`` spelling ``word``."""
        rs = list(regions)
        ws = list(word)
        if len(rs) != len(ws) + 1:
            return False
        return all(rs[k + 1] in self.successors(rs[k], ws[k]) for k in range(len(ws)))

    def to_json(self) -> dict[str, Any]:
        """``{"regions": [...], "edges": [...]}`` as documented in the README."""
        ids = self.region_ids
        return {
            "regions": [_region_json(r) for r in self.decomposition.regions],
            "edges": [
                {"source": ids[e.source], "target": ids[e.target],
                 "observation": str(e.observation), "beam": e.beam, "interval": e.interval}
                for e in self.edges
            ],
        }

    def to_dot(self) -> str:
        """Graphviz DOT text of ``G``: one node per region, one edge per interval and direction."""
        ids = self.region_ids
        lines = ["digraph G {", "  rankdir=LR;", "  node [shape=circle];"]
        for r in self.decomposition.regions:
            lines.append(f'  {r.id} [label="{r.id}"];')
        for e in self.edges:
            lines.append(f'  {ids[e.source]} -> {ids[e.target]} '
                         f'[label="{e.observation}", tooltip="{e.interval}"];')
        lines.append("}")
        return "\n".join(lines) + "\n"


def _region_json(r: Any) -> dict[str, Any]:
    return {
        "id": r.id,
        "sample": [r.sample[0], r.sample[1]],
        "area": r.area if r.bounded else None,
        "simply_connected": r.simply_connected,
        "encloses": list(r.encloses),
    }


def region_graph(decomposition: Decomposition) -> RegionGraph:
    """Build ``G`` from a decomposition.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> g = region_graph(decompose(env))
    >>> [(g.region_ids[e.source], str(e.observation), g.region_ids[e.target]) for e in g.edges]
    [('r2', 'a', 'r1'), ('r1', "a'", 'r2')]
    """
    beams = decomposition.environment.beams
    directed = {b.label: b.directed for b in beams}
    alphabet = tuple(sorted(Observation(label, negative)
                            for label, is_directed in directed.items()
                            for negative in ((False, True) if is_directed else (False,))))
    code = {o: i for i, o in enumerate(alphabet)}
    # per beam, the codes of crossing it forwards (right to left) and back
    ways = np.array([[code[Observation(b.label)], code[Observation(b.label, negative=b.directed)]]
                     for b in beams], dtype=np.int64).reshape(-1, 2)
    ivs = decomposition.intervals
    u, v = np.asarray(ivs.right), np.asarray(ivs.left)
    src = np.stack([u, v], axis=1).ravel()
    dst = np.stack([v, u], axis=1).ravel()
    obs = ways[np.asarray(ivs.beam_index)].ravel()
    for a in (src, dst, obs):
        a.flags.writeable = False
    return RegionGraph(decomposition, alphabet, src, dst, obs)
