"""Filtering a word in chunks whose results compose: the region filter as a monoid action.

A word ``w`` acts on sets of regions: ``R ↦ R·w``, the filter's state after ``w`` from ``R``, and
``R·(uv) = (R·u)·v``. The action is a union homomorphism (``(R ∪ S)·w = R·w ∪ S·w``), so it is
known from what it does to single regions: a :class:`ChunkSummary` holds, for each start region
``u``, the end set ``{u}·w`` and the first index at which ``{u}·w`` became empty. Chunks of a long
word are summarised independently (in parallel, by other workers) and joined in order
(:func:`compose`): the state from ``R`` is the union of the states from its regions, and the word
becomes impossible exactly when the last of those single-region runs dies.

The same holds for everything the batch reports over time. The regions possible during a time
bucket are the union of the states in force in it, so a chunk keeps per bucket and per start
region the union of the single-region states, and the number of region sequences is the vector
``1_R · M_1 ⋯ M_k · 1`` of 0/1 transition matrices, whose chunk products multiply in order.

The per-step kernel runs the *vector* of single-region states as one automaton state, interned, so
a step is one dictionary look-up once the vectors a word visits have been seen (long words visit
few: the region filter is a deterministic automaton and the vector one its power); a new vector
costs one filter step per start region.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from beamfilter.filters.counting import reduce_blocks
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.region_set import RegionSet
from beamfilter.graph.region_graph import RegionGraph

__all__ = ["ChunkSummary", "Composed", "compose", "summarise"]

#: Steps whose 0/1 matrices are multiplied as one batch (bounds the temporary arrays).
_BATCH = 4096


@dataclass(frozen=True)
class ChunkSummary:
    """What a chunk of ``length`` observations does to each single start region.

    ``ends[u]``: the end set (bitmask) from region ``u`` (0 if the run from ``u`` died);
    ``deaths[u]``: the index in the chunk of the observation that emptied it (``None`` if it
    lived). Occupancy (when the events had times): ``buckets`` lists the time buckets the chunk
    has events in (or lies across), ascending, and ``unions[j][u]`` the union of the states from
    ``u`` in force during ``buckets[j]``; ``lead[u]`` the union of those before the chunk's first
    timed event (it belongs to the bucket of the latest timed event before the chunk);
    ``first_bucket`` and ``last_bucket`` the buckets of the first and the last timed event
    (``first_index`` the index of the first), and
    ``before_first[u]`` the state in force just before the first (for the empty buckets between
    this chunk and the one before).
    ``counts[u][v]``: the number of region sequences from ``u`` to ``v`` (``None`` when not asked).
    """

    length: int
    ends: tuple[int, ...]
    deaths: tuple[int | None, ...]
    buckets: tuple[int, ...] = ()
    unions: tuple[tuple[int, ...], ...] = ()
    lead: tuple[int, ...] | None = None
    first_bucket: int = -1
    first_index: int = -1
    last_bucket: int = -1
    before_first: tuple[int, ...] = ()
    counts: tuple[tuple[int, ...], ...] | None = None


@dataclass(frozen=True)
class Composed:
    """The filter over a whole word from ``initial``, from its chunks.

    ``final`` is the state after the word (empty when inconsistent), ``last`` the last non-empty
    one, ``failed_at`` the index of the first impossible observation (``None`` when consistent),
    ``occupancy`` the possible regions per time bucket, ``count`` the number of region sequences
    (``None`` when not asked).
    """

    length: int
    initial: RegionSet
    final: RegionSet
    failed_at: int | None
    occupancy: tuple[tuple[int, RegionSet], ...]
    count: int | None

    @property
    def consistent(self) -> bool:
        return self.failed_at is None


def _bits(mask: int) -> list[int]:
    return [i for i in range(mask.bit_length()) if mask >> i & 1]


def summarise(graph: RegionGraph, codes: Sequence[int] | np.ndarray,
              buckets: Sequence[int | None] | np.ndarray | None = None, *,
              count: bool = False) -> ChunkSummary:
    """Summarise one chunk of a word (integer observation codes of ``graph``).

    Parameters
    ----------
    graph
        The region graph.
    codes
        The chunk's observation codes (:func:`~beamfilter.filters.tables.encode_word`).
    buckets
        Per observation, the time bucket its event falls in (``None`` / negative: no time);
        ``None`` for no occupancy at all.
    count
        Also compute the chunk's matrix of region-sequence counts.

    Examples
    --------
    >>> from beamfilter import Beam, Environment, Plan
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="x"),
    ...                          Beam("b", (4, 0), (4, 2), label="x")))
    >>> g = Plan(env).graph
    >>> s = summarise(g, [0, 0])         # "x x"
    >>> [RegionSet(e).ids for e in s.ends]
    [('r1', 'r3'), ('r2',), ('r1', 'r3')]
    """
    # dense per-code tables for the vector kernel: a new vector is one union per start region
    flt = RegionFilter(graph)
    m = graph.n_regions
    n_codes = len(graph.alphabet)
    codes_list = [int(c) for c in np.asarray(codes).tolist()]
    start = tuple(1 << u for u in range(m))
    vectors: list[tuple[int, ...]] = [start]
    alive: list[int] = [(1 << m) - 1]
    intern: dict[tuple[int, ...], int] = {start: 0}
    trans: dict[int, int] = {}
    deaths: list[int | None] = [None] * m
    bk = None if buckets is None else [(-1 if b is None or b < 0 else int(b))
                                       for b in np.asarray(buckets, dtype=object).tolist()]
    seen: dict[int, set[int]] = {}
    lead: set[int] | None = set() if bk is not None else None
    current = -1  # the bucket of the latest timed event
    first = first_index = -1
    before_first = start
    vid = 0
    for i, c in enumerate(codes_list):
        key = vid * n_codes + c
        nxt = trans.get(key)
        if nxt is None:
            new = tuple(flt.update(RegionSet(x), c).mask if x else 0 for x in vectors[vid])
            nxt = intern.get(new)
            if nxt is None:
                nxt = len(vectors)
                intern[new] = nxt
                vectors.append(new)
                alive.append(sum(1 << u for u, x in enumerate(new) if x))
            trans[key] = nxt
        if alive[nxt] != alive[vid]:
            for u in _bits(alive[vid] & ~alive[nxt]):
                deaths[u] = i
        if bk is not None:
            b = bk[i]
            if b < 0:
                b = current
            elif first < 0:
                first, first_index, before_first = b, i, vectors[vid]
            if b < 0:
                assert lead is not None
                lead.add(vid)
                lead.add(nxt)
            else:
                if current >= 0 and b > current + 1:
                    # buckets without events: the state before this event was in force
                    for g in range(current + 1, b):
                        seen.setdefault(g, set()).add(vid)
                bucket = seen.get(b)
                if bucket is None:
                    bucket = seen[b] = set()
                bucket.add(vid)
                bucket.add(nxt)
                current = b
        vid = nxt
        if not alive[vid]:
            break  # every run died: nothing more is possible
    order = tuple(sorted(seen))
    unions = tuple(_union(vectors, seen[b], m) for b in order)
    lead_union = None if lead is None or not lead else _union(vectors, lead, m)
    matrix = _count_matrix(graph, codes_list) if count else None
    return ChunkSummary(len(codes_list), vectors[vid], tuple(deaths), order, unions,
                        lead_union, first, first_index, current, before_first, matrix)


def _union(vectors: list[tuple[int, ...]], ids: set[int], m: int) -> tuple[int, ...]:
    out = [0] * m
    for v in ids:
        for u, x in enumerate(vectors[v]):
            out[u] |= x
    return tuple(out)


def _count_matrix(graph: RegionGraph, codes: list[int]) -> tuple[tuple[int, ...], ...]:
    """``M_1 ⋯ M_k`` exactly: int64 blocks proven not to overflow, multiplied in big integers."""
    m = graph.n_regions
    dense = np.zeros((len(graph.alphabet), m, m), dtype=np.float64)
    dense[np.asarray(graph.obs), np.asarray(graph.src), np.asarray(graph.dst)] = 1.0
    product = np.empty((m, m), dtype=object)
    product[:] = 0
    for u in range(m):
        product[u, u] = 1
    arr = np.asarray(codes, dtype=np.int64)
    for lo in range(0, len(arr), _BATCH):
        for block in reduce_blocks(dense[arr[lo:lo + _BATCH]]):
            product = product.dot(block.astype(object))
    return tuple(tuple(int(x) for x in row) for row in product)


def compose(summaries: Sequence[ChunkSummary], initial: RegionSet,
            bucket_seconds: float | None = None) -> Composed:
    """Join chunk summaries in order, from the initial state ``initial``.

    Examples
    --------
    >>> from beamfilter import Beam, Environment, Plan
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),
    ...                          Beam("b", (4, 0), (4, 2), label="b")))
    >>> g = Plan(env).graph
    >>> word = [g.code[o] for o in RegionFilter(g).run("a b b b a").word]
    >>> whole = compose([summarise(g, word, count=True)], RegionSet.full(3))
    >>> parts = compose([summarise(g, word[:2], count=True), summarise(g, word[2:], count=True)],
    ...                 RegionSet.full(3))
    >>> whole == parts, whole.final.ids, whole.failed_at, whole.count
    (True, (), 4, 0)
    """
    state = initial.mask
    offset = 0
    failed: int | None = None
    last_bucket = -1
    occupancy: dict[int, int] = {}
    pending = 0
    vector: list[int] | None = None
    if summaries and summaries[0].counts is not None:
        vector = [1 if initial.mask >> u & 1 else 0 for u in range(len(summaries[0].ends))]
    for s in summaries:
        starts = _bits(state)
        if failed is None:
            end = _image(s.ends, starts)
            local = None if end else max(d for u in starts if (d := s.deaths[u]) is not None)
            # whether the run got as far as the chunk's first timed event
            timed = s.first_index >= 0 and (local is None or s.first_index <= local)
            if s.lead is not None:
                pending |= _image(s.lead, starts)
            # untimed events belong to the latest timed one before them, else the first after
            into = last_bucket if last_bucket >= 0 else s.first_bucket if timed else -1
            if pending and into >= 0:
                occupancy[into] = occupancy.get(into, 0) | pending
                pending = 0
            if timed and last_bucket >= 0:
                gap_state = _image(s.before_first, starts)
                for gap in range(last_bucket + 1, s.first_bucket):
                    occupancy[gap] = occupancy.get(gap, 0) | gap_state
            for b, union in zip(s.buckets, s.unions, strict=True):
                mask = _image(union, starts)
                if mask:  # after the word became impossible nothing is possible
                    occupancy[b] = occupancy.get(b, 0) | mask
            if s.last_bucket >= 0 and timed:
                last_bucket = s.last_bucket
            if local is not None:
                failed = offset + local
            else:
                state = end
        if vector is not None and s.counts is not None:
            rows = s.counts
            vector = [sum(vector[u] * rows[u][v] for u in range(len(vector)) if vector[u])
                      for v in range(len(vector))]
        offset += s.length
    seconds = bucket_seconds or 0.0
    occ = tuple((math.floor(b * seconds) if seconds else b, RegionSet(mask))
                for b, mask in sorted(occupancy.items()))
    return Composed(offset, initial, RegionSet(state) if failed is None else RegionSet(),
                    failed, occ, None if vector is None else sum(vector))


def _image(per_start: Sequence[int], starts: list[int]) -> int:
    out = 0
    for u in starts:
        out |= per_start[u]
    return out

