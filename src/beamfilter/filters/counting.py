"""Exact counts of region sequences: block products that cannot overflow, and the incremental
counter (docs/filters.md).

:func:`reduce_blocks` multiplies the per-step 0/1 transition matrices of a word pairwise, in
float64 and then int64, for as long as a row-sum bound proves every entry exact;
:func:`apply_block` applies the resulting blocks to a vector of Python integers, so the
big-integer work is one small-by-big product per block. :meth:`PossibleSequences.count
<beamfilter.filters.sequences.PossibleSequences.count>` is built on them.
:class:`SequenceCounter` counts the sequences consistent with the observations so far, one
forward step per observation, for a live view.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Final

import numpy as np

from beamfilter.errors import FilterError
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.region_set import RegionSet, check_region, mask_bits
from beamfilter.observation import Observation

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["SequenceCounter", "apply_block", "reduce_blocks"]

#: Entries (and row sums) of an int64 block must stay below this.
_SAFE: Final = float(2**61)


#: ... and below this they are exact in float64 too (which multiplies faster).
_FLOAT_SAFE: Final = float(2**52)


def reduce_blocks(mats: np.ndarray) -> list[np.ndarray]:
    """Multiply neighbouring matrices pairwise while a row-sum bound proves the result exact.

    The product of nonnegative integer matrices has entries no larger than its row sums, and the
    row sums of ``A·B`` are ``A·rowsums(B)``. Levels whose bound stays below ``2**52`` are done in
    float64 (BLAS; every partial sum is an integer below ``2**53``, hence exact), the next ones in
    int64 below ``2**61``. Returns int64 products in order; their product is that of ``mats``.
    """
    work: np.ndarray = mats.astype(np.float64, copy=False)
    rowsums = work.sum(axis=2)
    exact_float = True
    while len(work) >= 2:
        n = len(work) - len(work) % 2
        left, right = work[0:n:2], work[1:n:2]
        bound = np.einsum("nij,nj->ni", left.astype(np.float64, copy=False), rowsums[1:n:2])
        top = float(bound.max(initial=0.0))
        if top >= _SAFE:
            break
        if exact_float and top >= _FLOAT_SAFE:
            exact_float = False
            work = work.astype(np.int64)
            left, right = work[0:n:2], work[1:n:2]
        prod = np.matmul(left, right)
        if n < len(work):
            prod = np.concatenate([prod, work[n:]])
            bound = np.concatenate([bound, rowsums[n:]])
        work, rowsums = prod, bound
    return list(work.astype(np.int64))


def apply_block(vector: list[int], block: np.ndarray) -> list[int]:
    """``vector · block`` with Python integers (``block`` holds int64 entries)."""
    rows = block.tolist()
    out = [0] * len(rows[0])
    for a, x in enumerate(vector):
        if not x:
            continue
        row = rows[a]
        for b, y in enumerate(row):
            if y:
                out[b] += x * y
    return out


class SequenceCounter:
    """The number of region sequences consistent with the observations so far, incrementally.

    Keeps one Python integer per possible region: how many sequences from the initial set end
    there. Each :meth:`update` is one forward step (``O(edges)`` big-integer additions), so a live
    view can show the count as events arrive. The count is of sequences consistent *so far*;
    later observations may rule some out (what :class:`PossibleSequences` accounts for).

    Once an observation is impossible the count drops to 0, :attr:`failed_at` records its index,
    :attr:`last_counts` keeps the counts before it, and later updates are ignored.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="x"),
    ...                          Beam("b", (4, 0), (4, 2), label="x")))
    >>> counter = SequenceCounter(region_graph(decompose(env)))
    >>> counter.count, counter.update(Observation("x")), counter.update(Observation("x"))
    (3, 4, 6)
    >>> counter.state.ids, counter.counts
    (('r1', 'r2', 'r3'), {'r1': 2, 'r2': 2, 'r3': 2})
    """

    def __init__(self, graph: RegionGraph, initial: Iterable[str | int] | None = None, *,
                 bounce: bool | frozenset[str] = False) -> None:
        self.graph = graph
        self.filter = RegionFilter(graph, initial, bounce=bounce)
        self._succ = self.filter._tables.succ
        self._counts: dict[int, int] = {u: 1 for u in self.filter.initial}
        self.steps = 0
        self.failed_at: int | None = None
        self.last_counts: dict[str, int] = self.counts

    @classmethod
    def from_counts(cls, graph: RegionGraph, counts: Mapping[int | str, int], *,
                    bounce: bool | frozenset[str] = False) -> SequenceCounter:
        """Resume a counter from saved per-region counts (region indices or ids → count).

        Examples
        --------
        >>> from beamfilter.environment import Beam, Environment
        >>> from beamfilter.geometry.decomposition import decompose
        >>> from beamfilter.graph.region_graph import region_graph
        >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
        ...                   beams=(Beam("a", (2, 0), (2, 2), label="x"),))
        >>> g = region_graph(decompose(env))
        >>> c = SequenceCounter.from_counts(g, {"r1": 5, 1: 2})
        >>> c.count, c.update(Observation("x")), c.counts
        (7, 7, {'r1': 2, 'r2': 5})
        """
        kept = {check_region(graph, r, i): int(n)
                for i, (r, n) in enumerate(counts.items()) if n}
        if any(n < 0 for n in kept.values()):
            raise FilterError("sequence counts cannot be negative")
        if not kept:
            raise FilterError("no region has a positive count")
        counter = cls(graph, sorted(kept), bounce=bounce)
        counter._counts = kept
        counter.last_counts = counter.counts
        return counter

    @property
    def count(self) -> int:
        """Sequences consistent with every observation so far (0 after an impossible one)."""
        return sum(self._counts.values()) if self.failed_at is None else 0

    @property
    def consistent(self) -> bool:
        return self.failed_at is None

    @property
    def state(self) -> RegionSet:
        """The region filter's state (empty after an impossible observation)."""
        if self.failed_at is not None:
            return RegionSet()
        return RegionSet.of(self._counts)

    @property
    def counts(self) -> dict[str, int]:
        """Per possible region id, how many sequences end there."""
        ids = self.graph.region_ids
        return {ids[u]: x for u, x in sorted(self._counts.items())}

    def update(self, observation: Observation | int) -> int:
        """Take one observation; return the new count."""
        c = self.filter.code(observation)
        index = self.steps
        self.steps += 1
        if self.failed_at is not None:
            return 0
        rows = self._succ[c]
        nxt: dict[int, int] = {}
        for u, x in self._counts.items():
            for v in mask_bits(rows[u]):
                nxt[v] = nxt.get(v, 0) + x
        if not nxt:
            self.failed_at = index
            self.last_counts = self.counts
            return 0
        self._counts = nxt
        return sum(nxt.values())
