"""Possible region sequences: the paper's layered graph ``H`` (docs/filters.md).

For a word ``y_1 … y_k`` the layer ``H_i`` is the set of regions the body may be in after ``i``
observations *given the whole word*: a forward pass (the region filter) followed by a backward
pass that keeps only the regions from which the rest of the word can still be produced. Every
region of a layer then lies on at least one complete sequence, so counting, enumeration and
sampling never meet a dead end. A possible region sequence is ``(r_0, …, r_k)`` with ``r_0`` in the
initial set and an edge ``r_{i-1} → r_i`` of ``G`` observing ``y_i`` for every ``i``; parallel edges
count once (these are sequences of regions, not walks of the multigraph).

Memory is two bitmasks per layer (``O(k·m)`` bits); big-integer counts are never stored per layer.

Counting
--------
The number of sequences is ``1ᵀ M_1 M_2 … M_k 1`` with ``M_i`` the 0/1 transition matrix of
``y_i`` restricted to the layers ``H_{i-1} × H_i``. :meth:`PossibleSequences.count` multiplies
these small matrices in int64 with numpy, pairwise and batched over the whole word, for as long
as an exact bound (row sums, computed alongside) proves that no entry can overflow; only the
resulting block matrices — one per run of steps whose count fits in 62 bits — are then applied
to a vector of Python integers. The big-integer work is thus one small-by-big product per block
instead of one big addition per edge and step. Layers wider than :data:`BLOCK_WIDTH` fall back
to a plain forward pass over Python integers restricted to the layers.

Sampling
--------
:meth:`PossibleSequences.sample` is exactly uniform: each step picks a successor with probability
proportional to the number of completions from it. Those backward counts are kept only at
``√k`` checkpoints and recomputed one segment at a time, all samples advancing together.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Final

import numpy as np

from beamfilter.errors import FilterError, InconsistentWordError
from beamfilter.filters.counting import apply_block, reduce_blocks
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.region_set import RegionSet, check_region, mask_bits
from beamfilter.filters.tables import encode_word
from beamfilter.observation import Observation, Word

if TYPE_CHECKING:
    from beamfilter.environment import Point2
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["BLOCK_WIDTH", "PossibleSequences"]

#: Layers at most this wide are counted with int64 block products; wider ones by a forward pass.
BLOCK_WIDTH: Final = 64
#: Steps handled per batch of int64 block products (bounds the temporary arrays).
_CHUNK: Final = 4096
#: The dense per-code transition tables are built only below this many cells.
_DENSE_CELLS: Final = 1 << 22


class PossibleSequences:
    """The set of region sequences a body may have followed while producing a word.

    Parameters
    ----------
    graph
        The region graph ``G``.
    word
        The sensor word: text (docs/filters.md), observations, tokens or integer codes.
    initial
        Region ids or indices the body may start in; all regions when ``None``.
    bounce
        Bounce tolerance, as in :class:`~beamfilter.filters.region_filter.RegionFilter`.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="x", directed=True),
    ...                          Beam("b", (4, 0), (4, 2), label="x", directed=True)))
    >>> g = region_graph(decompose(env))
    >>> h = PossibleSequences(g, "x x' x")
    >>> h.count()
    2
    >>> list(h.enumerate())
    [('r2', 'r1', 'r2', 'r1'), ('r3', 'r2', 'r3', 'r2')]
    >>> [s.ids for s in h.forward][0], [s.ids for s in h.smooth()][0]
    (('r1', 'r2', 'r3'), ('r2', 'r3'))
    >>> h.contains(["r3", "r2", "r3", "r2"]), h.first_break(["r3", "r2", "r1", "r2"])
    (True, 2)
    >>> h.sample(2, seed=7)
    [('r3', 'r2', 'r3', 'r2'), ('r2', 'r1', 'r2', 'r1')]
    """

    def __init__(self, graph: RegionGraph, word: str | Iterable[Observation | int | str],
                 initial: Iterable[str | int] | None = None, *,
                 bounce: bool | Iterable[str] = False) -> None:
        self.graph = graph
        self.filter = RegionFilter(graph, initial, bounce=bounce)
        self._tables = self.filter._tables
        self.codes: np.ndarray = encode_word(graph, word)
        self._codes: list[int] = self.codes.tolist()
        self.word: Word = tuple(graph.alphabet[c] for c in self._codes)
        tables = self._tables
        forward = [self.filter.initial.mask]
        _, failed = tables.forward(self.filter.initial.mask, self._codes, forward)
        self.failed_at: int | None = failed
        self._forward = forward
        k = len(self._codes)
        alive = [0] * (k + 1)
        if failed is None:
            step = tables.step
            # the memo consulted inline, as in TransitionTables.forward
            memo = tables._memo if tables.memoise else {}
            mask = alive[k] = forward[k]
            codes = self._codes
            for i in range(k - 1, -1, -1):
                c = codes[i]
                back = memo.get((True, c, mask)) or step(mask, c, True)
                mask = alive[i] = forward[i] & back
        self._alive = alive

    # ---------------------------------------------------------------------------------------
    # the layers

    def __len__(self) -> int:
        """The word length ``k`` (sequences have ``k + 1`` regions)."""
        return len(self._codes)

    @property
    def consistent(self) -> bool:
        return self.failed_at is None

    @property
    def forward(self) -> tuple[RegionSet, ...]:
        """The region filter's states (up to the last non-empty one)."""
        return tuple(RegionSet(m) for m in self._forward)

    @property
    def layers(self) -> tuple[RegionSet, ...]:
        """The layers of ``H`` (all empty for an inconsistent word)."""
        return tuple(RegionSet(m) for m in self._alive)

    def smooth(self) -> tuple[RegionSet, ...]:
        """The regions possible at each step ``0 … k`` given the whole word (the layers)."""
        return self.layers

    def check(self) -> PossibleSequences:
        """Return ``self``, or raise :class:`~beamfilter.errors.InconsistentWordError`."""
        if self.failed_at is not None:
            raise InconsistentWordError(self.failed_at, str(self.word[self.failed_at]),
                                        RegionSet(self._forward[-1]))
        return self

    def successors(self, i: int, region: int) -> tuple[int, ...]:
        """The regions of layer ``i + 1`` that ``region`` (in layer ``i``) leads to in ``H``."""
        if not self._alive[i] >> region & 1:
            return ()
        succ = self._tables.succ[self._codes[i]][region] & self._alive[i + 1]
        return tuple(mask_bits(succ))

    def edges(self, i: int) -> tuple[tuple[int, int], ...]:
        """The edges of ``H`` between layers ``i`` and ``i + 1`` as ``(u, v)`` index pairs."""
        return tuple((u, v) for u in mask_bits(self._alive[i]) for v in self.successors(i, u))

    # ---------------------------------------------------------------------------------------
    # membership

    def _as_indices(self, seq: Sequence[str | int]) -> list[int]:
        if len(seq) != len(self._codes) + 1:
            raise FilterError(f"a sequence for a {len(self._codes)}-letter word has "
                              f"{len(self._codes) + 1} regions, got {len(seq)}")
        return [check_region(self.graph, r, i) for i, r in enumerate(seq)]

    def first_break(self, seq: Sequence[str | int]) -> int | None:
        """The first step at which ``seq`` stops being possible, or ``None`` if it is possible.

        Step ``0`` means the start region is not a possible start; step ``i ≥ 1`` that no edge
        observing ``y_i`` (the observation of index ``i - 1``) leads from ``seq[i-1]`` to
        ``seq[i]``.

        Raises
        ------
        FilterError
            If ``seq`` does not have ``k + 1`` regions.
        ParseError
            For something that is not a region id or index, naming its position.
        """
        idx = self._as_indices(seq)
        if not self.filter.initial.mask >> idx[0] & 1:
            return 0
        succ = self._tables.succ
        for i, c in enumerate(self._codes):
            if not succ[c][idx[i]] >> idx[i + 1] & 1:
                return i + 1
        return None

    def contains(self, seq: Sequence[str | int]) -> bool:
        """Whether ``seq`` (``k + 1`` region ids or indices) is a possible region sequence."""
        return self.first_break(seq) is None

    def __contains__(self, seq: object) -> bool:
        if not isinstance(seq, Sequence) or isinstance(seq, str):
            return False
        try:
            return self.contains(seq)
        except (FilterError, ValueError):
            return False

    # ---------------------------------------------------------------------------------------
    # enumeration and sampling

    def enumerate(self, limit: int | None = None) -> Iterator[tuple[str, ...]]:
        """Yield the possible sequences lazily, in lexicographic order of region indices.

        Parameters
        ----------
        limit
            Stop after this many sequences (``None``: all of them, which may be astronomically
            many — use :meth:`count` first).
        """
        if limit is not None and limit <= 0:
            return
        if not self.consistent:
            return
        k = len(self._codes)
        ids = self.graph.region_ids
        produced = 0
        path: list[int] = []
        stack: list[Iterator[int]] = [iter(tuple(mask_bits(self._alive[0])))]
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                stack.pop()
                if path:
                    path.pop()
                continue
            path.append(nxt)
            i = len(path) - 1
            if i == k:
                yield tuple(ids[r] for r in path)
                produced += 1
                if limit is not None and produced >= limit:
                    return
                path.pop()
                continue
            stack.append(iter(self.successors(i, nxt)))

    def __iter__(self) -> Iterator[tuple[str, ...]]:
        return self.enumerate()

    def _backward_layer(self, i: int, after: dict[int, int]) -> dict[int, int]:
        """Completion counts at layer ``i`` from those at layer ``i + 1``."""
        succ = self._tables.succ[self._codes[i]]
        out: dict[int, int] = {}
        for u in mask_bits(self._alive[i]):
            total = 0
            for v in mask_bits(succ[u] & self._alive[i + 1]):
                total += after[v]
            out[u] = total
        return out

    def sample(self, n: int, seed: int | None = None) -> list[tuple[str, ...]]:
        """``n`` sequences drawn independently and exactly uniformly from the possible ones.

        Raises
        ------
        InconsistentWordError
            If the word is inconsistent (there is nothing to draw from).
        """
        if n < 0:
            raise FilterError(f"cannot draw {n} samples")
        if n == 0:
            return []
        self.check()
        rng = random.Random(seed)
        k = len(self._codes)
        span = max(1, math.isqrt(k))
        checkpoints: dict[int, dict[int, int]] = {k: {u: 1 for u in mask_bits(self._alive[k])}}
        after = checkpoints[k]
        for i in range(k - 1, -1, -1):
            after = self._backward_layer(i, after)
            if i % span == 0:
                checkpoints[i] = after

        def pick(weights: Iterable[tuple[int, int]], total: int) -> int:
            r = rng.randrange(total)
            for region, w in weights:
                if r < w:
                    return region
                r -= w
            raise AssertionError("weights do not add up")  # pragma: no cover

        first = checkpoints[0]
        total0 = sum(first.values())
        current = [pick(first.items(), total0) for _ in range(n)]
        paths = [[u] for u in current]
        for start in range(0, k, span):
            end = min(start + span, k)
            # completion counts of layers start+1 .. end, recomputed from the next checkpoint
            layer_counts: dict[int, dict[int, int]] = {end: checkpoints[end]}
            for i in range(end - 1, start, -1):
                layer_counts[i] = self._backward_layer(i, layer_counts[i + 1])
            for i in range(start, end):
                nxt_counts = layer_counts[i + 1]
                succ = self._tables.succ[self._codes[i]]
                for s, u in enumerate(current):
                    options = [(v, nxt_counts[v]) for v in mask_bits(succ[u] & self._alive[i + 1])]
                    v = pick(options, sum(w for _, w in options))
                    current[s] = v
                    paths[s].append(v)
        ids = self.graph.region_ids
        return [tuple(ids[r] for r in p) for p in paths]

    def sample_path(self, seed: int | None = 0, start: Point2 | None = None
                    ) -> tuple[tuple[str, ...], tuple[Point2, ...]]:
        """One concrete polyline through a possible region sequence (the paper's Fig. 22b).

        The sequence is drawn uniformly (:meth:`sample`); the path joins region sample points
        through the midpoints of crossed intervals (:func:`beamfilter.graph.sample_paths.
        walk_path`), so its crossings spell the word. With ``start`` it begins at that point.

        Raises
        ------
        InconsistentWordError
            If the word is inconsistent.
        FilterError
            With bounce tolerance, for a sequence that stays in a region on a bounce (no path of
            the model produces a bounce).
        """
        from beamfilter.graph.sample_paths import walk_path

        self.check()
        if start is not None:
            region = self.graph.decomposition.locate(float(start[0]), float(start[1]))
            if not self._alive[0] >> region.index & 1:
                raise FilterError(f"no possible sequence starts in {region.id}, the region of "
                                  f"the start point {start}")
            sub = PossibleSequences(self.graph, self.codes, [region.index],
                                    bounce=self.filter.bounce)
            seq = sub.sample(1, seed)[0]
        else:
            seq = self.sample(1, seed)[0]
        idx = [int(r[1:]) - 1 for r in seq]
        lookup: dict[tuple[int, int, int], int] = {}
        for n, e in enumerate(self.graph.edges):
            lookup.setdefault((e.source, self.graph.code[e.observation], e.target), n)
        edges: list[int] = []
        for i, c in enumerate(self._codes):
            hit = lookup.get((idx[i], c, idx[i + 1]))
            if hit is None:
                raise FilterError(f"step {i + 1} of {seq} is a bounce: no path crosses a beam "
                                  "and stays in its region")
            edges.append(hit)
        return seq, walk_path(self.graph, edges, start=start)

    # ---------------------------------------------------------------------------------------
    # counting

    def count(self) -> int:
        """The exact number of possible region sequences (0 for an inconsistent word)."""
        if not self.consistent:
            return 0
        k = len(self._codes)
        alive = self._alive
        if k == 0:
            return alive[0].bit_count()
        width = max(a.bit_count() for a in alive)
        if width == 1:
            return 1
        t = self._tables
        if width <= BLOCK_WIDTH and t.n_codes * (t.m + 1) ** 2 <= _DENSE_CELLS:
            return self._count_blocks(width)
        return self._count_forward()

    def _count_forward(self) -> int:
        """The plain forward pass over Python integers, restricted to the layers."""
        alive = self._alive
        succ = self._tables.succ
        counts = {u: 1 for u in mask_bits(alive[0])}
        for i, c in enumerate(self._codes):
            rows = succ[c]
            keep = alive[i + 1]
            nxt: dict[int, int] = {}
            for u, x in counts.items():
                for v in mask_bits(rows[u] & keep):
                    nxt[v] = nxt.get(v, 0) + x
            counts = nxt
        return sum(counts.values())

    def _layer_index(self, width: int) -> np.ndarray:
        """``(k + 1, width)`` region indices of each layer, padded with ``m`` (a zero row)."""
        m = self._tables.m
        nbytes = (m + 7) // 8
        raw = b"".join(a.to_bytes(nbytes, "little") for a in self._alive)
        bits = np.unpackbits(np.frombuffer(raw, dtype=np.uint8).reshape(len(self._alive), nbytes),
                             axis=1, bitorder="little")[:, :m].astype(bool)
        # stable sort puts the alive regions first, in index order
        order = np.argsort(~bits, axis=1, kind="stable")[:, :width]
        present = np.take_along_axis(bits, order, axis=1)
        return np.where(present, order, m)

    def _count_blocks(self, width: int) -> int:
        idx = self._layer_index(width)
        dense = self._tables.dense_float
        codes = self.codes.astype(np.int64)
        k = len(codes)
        vector = [1 if r < self._tables.m else 0 for r in idx[0].tolist()]
        for start in range(0, k, _CHUNK):
            end = min(start + _CHUNK, k)
            c = codes[start:end]
            # leaf i maps layer i to layer i + 1
            leaves = dense[c[:, None, None], idx[start:end, :, None],
                           idx[start + 1:end + 1, None, :]]
            for block in reduce_blocks(leaves):
                vector = apply_block(vector, block)
        return sum(vector)
