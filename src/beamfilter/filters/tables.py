"""The region graph as tables for the filters: observation codes and per-code transitions.

:func:`encode_word` turns a word into an array of observation codes (indices into
``graph.alphabet``). :class:`TransitionTables` holds, per code, the successor and predecessor
bitmasks of every region (with bounce loops if asked), the byte tables that step eight regions
per lookup, a memo of ``(state, code)`` steps, and the dense and "fixing" views the vectorised
kernels use. :func:`transition_tables` builds them once per graph and bounce setting
(:func:`~beamfilter.caching.cached_on`), so every filter over the same graph object shares them.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import cached_property
from typing import TYPE_CHECKING, Final

import numpy as np

from beamfilter.caching import cached_on
from beamfilter.errors import ParseError
from beamfilter.filters.region_set import mask_bits
from beamfilter.observation import Observation
from beamfilter.words import Alphabet, parse_word

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["Bounce", "TransitionTables", "encode_word", "graph_alphabet", "transition_tables"]

#: Bounce tolerance: off, on for every label, or on for the labels in a set.
Bounce = bool | frozenset[str]

_MEMO_LIMIT: Final = 1 << 16


def graph_alphabet(graph: RegionGraph) -> Alphabet:
    """The :class:`~beamfilter.words.Alphabet` of a region graph's environment."""
    return Alphabet.of(graph.decomposition.environment)


def encode_word(graph: RegionGraph, word: str | Iterable[Observation | int | str]) -> np.ndarray:
    """A word as an array of observation codes (indices into ``graph.alphabet``).

    ``word`` may be text (parsed with the environment's alphabet), observations, tokens or codes.
    The dtype is the smallest unsigned one that holds every code.

    Raises
    ------
    ParseError
        For an unknown label or code, naming its 0-based position.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> g = region_graph(decompose(env))
    >>> encode_word(g, "a a' a").tolist(), [str(o) for o in g.alphabet]
    ([0, 1, 0], ['a', "a'"])
    """
    n = len(graph.alphabet)
    dtype = np.uint8 if n <= 256 else np.uint16 if n <= 65536 else np.uint32
    if isinstance(word, np.ndarray):
        arr = np.asarray(word)
        if arr.size and (arr.min() < 0 or arr.max() >= n):
            bad = int(np.flatnonzero((arr < 0) | (arr >= n))[0])
            raise ParseError(bad, str(arr[bad]), f"not an observation code (0..{n - 1})")
        return arr.astype(dtype, copy=False)
    obs = parse_word(word, graph_alphabet(graph)) if isinstance(word, str) else list(word)
    code = graph.code
    if all(type(o) is Observation for o in obs):
        try:
            return np.fromiter((code[o] for o in obs), dtype=dtype,  # type: ignore[index]
                               count=len(obs))
        except KeyError:
            pass  # the loop below names the position
    alphabet = graph_alphabet(graph)
    out = np.empty(len(obs), dtype=dtype)
    for i, o in enumerate(obs):
        if isinstance(o, int | np.integer) and not isinstance(o, bool):
            if not 0 <= o < n:
                raise ParseError(i, str(o), f"not an observation code (0..{n - 1})")
            out[i] = o
            continue
        if isinstance(o, str):
            o = alphabet.observation(o, i)
        elif not isinstance(o, Observation):
            raise ParseError(i, repr(o), "not an observation, a token or a code")
        c = code.get(o)
        if c is None:
            raise ParseError(i, str(o), "not an observation of this environment")
        out[i] = c
    return out


class TransitionTables:
    """Per observation code: successor and predecessor bitmasks, with bounce loops if asked."""

    def __init__(self, graph: RegionGraph, bounce: Bounce) -> None:
        m = graph.n_regions
        n_codes = len(graph.alphabet)
        succ = [[0] * m for _ in range(n_codes)]
        pred = [[0] * m for _ in range(n_codes)]
        for e in graph.edges:
            c = graph.code[e.observation]
            succ[c][e.source] |= 1 << e.target
            pred[c][e.target] |= 1 << e.source
        if bounce:
            # a body that enters a beam and backs out still makes it report what crossing it
            # from this side reports: a loop u → u for every observation u has an edge for
            for c in range(n_codes):
                if bounce is not True and graph.alphabet[c].label not in bounce:
                    continue
                for u in range(m):
                    if succ[c][u]:
                        succ[c][u] |= 1 << u
                        pred[c][u] |= 1 << u
        self.m = m
        self.n_codes = n_codes
        self.succ = succ
        self.pred = pred
        self.sources = [sum(1 << u for u in range(m) if succ[c][u]) for c in range(n_codes)]
        self.targets = [sum(1 << v for v in range(m) if pred[c][v]) for c in range(n_codes)]
        self._byte_tables: dict[tuple[bool, int], list[list[int]]] = {}
        self._memo: dict[tuple[bool, int, int], int] = {}
        #: Remember ``(state, code)`` results (off only to measure the bare kernel).
        self.memoise = True

    def _table(self, backward: bool, c: int) -> list[list[int]]:
        key = (backward, c)
        table = self._byte_tables.get(key)
        if table is None:
            rows = self.pred[c] if backward else self.succ[c]
            table = []
            for j in range(0, self.m, 8):
                chunk = [0] * 256
                for b in range(1, 256):
                    low = b & -b
                    k = low.bit_length() - 1
                    chunk[b] = chunk[b ^ low] | (rows[j + k] if j + k < self.m else 0)
                table.append(chunk)
            self._byte_tables[key] = table
        return table

    def step(self, mask: int, c: int, backward: bool = False) -> int:
        """Successors (or predecessors) of the regions in ``mask`` under code ``c``."""
        key = (backward, c, mask)
        out = self._memo.get(key) if self.memoise else None
        if out is not None:
            return out
        rows = self.pred[c] if backward else self.succ[c]
        if mask.bit_count() <= 4:
            out = 0
            for u in mask_bits(mask):
                out |= rows[u]
        else:
            table = self._table(backward, c)
            out = 0
            j = 0
            rest = mask
            while rest:
                b = rest & 255
                if b:
                    out |= table[j][b]
                rest >>= 8
                j += 1
        if self.memoise:
            if len(self._memo) >= _MEMO_LIMIT:
                self._memo.clear()
            self._memo[key] = out
        return out

    def forward(self, mask: int, codes: Iterable[int],
                kept: list[int] | None = None) -> tuple[int, int | None]:
        """Step ``mask`` through ``codes``: the last non-empty state and the index of the first
        impossible code (``None`` if there is none). Each non-empty state after ``mask`` is
        appended to ``kept`` when it is given."""
        step = self.step
        # the memo is consulted inline: long words are mostly memo hits, and a call per step
        # would cost as much as the hit itself
        memo = self._memo if self.memoise else {}
        for i, c in enumerate(codes):
            nxt = memo.get((False, c, mask)) or step(mask, c)
            if not nxt:
                return mask, i
            mask = nxt
            if kept is not None:
                kept.append(mask)
        return mask, None

    @cached_property
    def fixing_target(self) -> np.ndarray:
        """Per code, the single region every edge observing it ends in, or ``-1``."""
        out = np.full(self.n_codes, -1, dtype=np.int64)
        for c, t in enumerate(self.targets):
            if t and t & (t - 1) == 0:
                out[c] = t.bit_length() - 1
        return out

    @cached_property
    def fixing_target_small(self) -> np.ndarray:
        """:attr:`fixing_target` in the smallest integer dtype (gathers move less memory)."""
        dtype = np.int16 if self.m < 2**15 else np.int32
        return self.fixing_target.astype(dtype)

    @cached_property
    def follows(self) -> np.ndarray:
        """``follows[c * n + d]``: after fixing code ``c`` the body can observe ``d``."""
        n = self.n_codes
        out = np.zeros(n * n, dtype=bool)
        for c, t in enumerate(self.fixing_target.tolist()):
            if t >= 0:
                for d in range(n):
                    out[c * n + d] = bool(self.sources[d] >> t & 1)
        return out

    @cached_property
    def follows_u8(self) -> np.ndarray:
        """:attr:`follows` indexed by the little-endian ``uint16`` of two ``uint8`` codes,
        ``c + 256 * d`` (so adjacent codes of a ``uint8`` word can be read as one number)."""
        n = self.n_codes
        out = np.zeros(1 << 16, dtype=bool)
        if n <= 256:
            square = self.follows.reshape(n, n)
            grid = np.zeros((256, 256), dtype=bool)
            grid[:n, :n] = square.T  # grid[d, c]: row = high byte = the later code
            out[:] = grid.reshape(-1)
        return out

    @cached_property
    def all_fixing(self) -> bool:
        return bool((self.fixing_target >= 0).all())

    @cached_property
    def dense(self) -> np.ndarray:
        """``dense[c, u, v]`` (0/1, ``uint8``), padded with a zero row and column at index ``m``."""
        m = self.m
        out = np.zeros((self.n_codes, m + 1, m + 1), dtype=np.uint8)
        for c in range(self.n_codes):
            for u in range(m):
                for v in mask_bits(self.succ[c][u]):
                    out[c, u, v] = 1
        return out

    @cached_property
    def dense_float(self) -> np.ndarray:
        """:attr:`dense` as float64, the dtype the counting kernel multiplies in."""
        return self.dense.astype(np.float64)


def transition_tables(graph: RegionGraph, bounce: Bounce) -> TransitionTables:
    """The tables of ``graph`` (shared by every filter over the same graph object)."""
    return cached_on(graph, TransitionTables, bounce)
