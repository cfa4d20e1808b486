"""The single-body region filter (docs/filters.md, paper Sec. 4.1).

The information state is the set of regions the body may be in, held as a :class:`RegionSet`
(an immutable bitmask over region indices). One observation maps a state ``R`` to
``{v : u ∈ R and G has an edge u → v observing y}``; with *bounce tolerance* every region ``u``
that borders a beam reporting ``y`` (i.e. that has an edge ``u → ·`` observing ``y``) may also
stay where it is.

Two kernels compute the same thing:

- :meth:`RegionFilter.update` / :meth:`RegionFilter.run`: one step per observation over Python
  integer bitmasks, eight regions per table lookup, with a memo of ``(state, observation)`` pairs
  (the filter is a deterministic automaton over the reachable states, which long words revisit);
- :meth:`RegionFilter.run_codes`: for a word already held as integer codes. When every code in
  it is *fixing* — all edges observing it end in one region, as for the beams of a DDD
  (distinguishable, directed, disjoint) collection without bounce — the region after each
  crossing is a table lookup and consistency is one vectorised comparison, with no sequential loop
  at all. Other words go through the memoised loop.

A word that no path can produce is never an error by default: :class:`FilterRun` records the first
failing index and the last non-empty state. ``strict=True`` (or :meth:`FilterRun.check`) raises
:class:`~beamfilter.errors.InconsistentWordError` instead.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from beamfilter.caching import cached_on
from beamfilter.errors import FilterError, InconsistentWordError, ParseError
from beamfilter.observation import Observation, Word
from beamfilter.words import Alphabet, parse_word

if TYPE_CHECKING:
    from beamfilter.environment import Point2
    from beamfilter.graph.region_graph import RegionGraph

#: Bounce tolerance: off, on for every label, or on for the labels in a set.
Bounce = bool | frozenset[str]

__all__ = [
    "CodeRun",
    "FilterRun",
    "RegionFilter",
    "RegionSet",
    "encode_word",
    "graph_alphabet",
]

_MEMO_LIMIT: Final = 1 << 16
#: Observations per slice of the vectorised kernel (keeps its temporaries in cache).
_CHUNK: Final = 1 << 18


# --------------------------------------------------------------------------------------------
# RegionSet


def _bits(mask: int) -> Iterator[int]:
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


@dataclass(frozen=True, slots=True)
class RegionSet:
    """An immutable set of region indices, held as an integer bitmask (bit ``i`` = region ``i``).

    Iteration yields indices in increasing order; :attr:`ids` gives the region ids ``r1 …``
    (region index ``i`` has id ``r{i+1}``, the rule of the decomposition). Membership accepts
    indices and ids.

    Examples
    --------
    >>> s = RegionSet.of([3, 0, "r2"])
    >>> s.ids, len(s), 1 in s, "r4" in s, "r3" in s
    (('r1', 'r2', 'r4'), 3, True, True, False)
    >>> list(s), s == RegionSet(0b1011), s | RegionSet.of([5])
    ([0, 1, 3], True, RegionSet('r1', 'r2', 'r4', 'r6'))
    """

    mask: int = 0

    @classmethod
    def of(cls, regions: Iterable[int | str]) -> RegionSet:
        """The set of the given region indices or ids (``"r3"``)."""
        mask = 0
        for r in regions:
            mask |= 1 << _index(r)
        return cls(mask)

    @classmethod
    def full(cls, n: int) -> RegionSet:
        """All of regions ``0 … n-1``."""
        return cls((1 << n) - 1)

    @property
    def indices(self) -> tuple[int, ...]:
        return tuple(_bits(self.mask))

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(f"r{i + 1}" for i in _bits(self.mask))

    def __len__(self) -> int:
        return self.mask.bit_count()

    def __iter__(self) -> Iterator[int]:
        return _bits(self.mask)

    def __bool__(self) -> bool:
        return self.mask != 0

    def __contains__(self, region: object) -> bool:
        if isinstance(region, bool) or not isinstance(region, int | str):
            return False
        try:
            return bool(self.mask >> _index(region) & 1)
        except FilterError:
            return False

    def __or__(self, other: RegionSet) -> RegionSet:
        return RegionSet(self.mask | other.mask)

    def __and__(self, other: RegionSet) -> RegionSet:
        return RegionSet(self.mask & other.mask)

    def __sub__(self, other: RegionSet) -> RegionSet:
        return RegionSet(self.mask & ~other.mask)

    def __le__(self, other: RegionSet) -> bool:
        return self.mask & ~other.mask == 0

    def __repr__(self) -> str:
        return "RegionSet(" + ", ".join(repr(i) for i in self.ids) + ")"

    def __str__(self) -> str:
        return "{" + ", ".join(self.ids) + "}"


def _index(region: int | str) -> int:
    if isinstance(region, str):
        if region.startswith("r") and region[1:].isdigit() and int(region[1:]) >= 1:
            return int(region[1:]) - 1
        raise FilterError(f"{region!r} is not a region id (r1, r2, …)")
    if isinstance(region, int | np.integer) and not isinstance(region, bool) and region >= 0:
        return int(region)
    raise FilterError(f"{region!r} is not a region index")


# --------------------------------------------------------------------------------------------
# Tables shared by the filter and the sequence machinery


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


class _Tables:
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
            for u in _bits(mask):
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
    def source_table(self) -> np.ndarray:
        """``source_table[c, u]``: whether region ``u`` has an edge observing code ``c``."""
        out = np.zeros((self.n_codes, self.m), dtype=bool)
        for c, s in enumerate(self.sources):
            for u in _bits(s):
                out[c, u] = True
        return out

    @cached_property
    def dense(self) -> np.ndarray:
        """``dense[c, u, v]`` (0/1, ``uint8``), padded with a zero row and column at index ``m``."""
        m = self.m
        out = np.zeros((self.n_codes, m + 1, m + 1), dtype=np.uint8)
        for c in range(self.n_codes):
            for u in range(m):
                for v in _bits(self.succ[c][u]):
                    out[c, u, v] = 1
        return out

    @cached_property
    def dense_float(self) -> np.ndarray:
        """:attr:`dense` as float64, the dtype the counting kernel multiplies in."""
        return self.dense.astype(np.float64)


# --------------------------------------------------------------------------------------------
# Runs


@dataclass(frozen=True)
class FilterRun:
    """The states of a filter over a word.

    ``states[0]`` is the initial state and ``states[i]`` the state after observation ``i - 1``.
    For a consistent word ``len(states) == len(word) + 1``. For an inconsistent one the states
    **stop at the last non-empty state**: ``failed_at`` is the index of the first observation after
    which nothing is possible and ``len(states) == failed_at + 1``, so ``states[-1]`` is always
    the last non-empty state (the empty state is never stored).
    """

    word: Word
    states: tuple[RegionSet, ...]
    consistent: bool
    failed_at: int | None

    @property
    def last_state(self) -> RegionSet:
        """The last non-empty state (the final state of a consistent word)."""
        return self.states[-1]

    @property
    def final(self) -> RegionSet:
        """The state after the whole word: empty when the word is inconsistent."""
        return self.states[-1] if self.consistent else RegionSet()

    def check(self) -> FilterRun:
        """Return ``self``, or raise :class:`~beamfilter.errors.InconsistentWordError`."""
        if self.failed_at is not None:
            raise InconsistentWordError(self.failed_at, str(self.word[self.failed_at]),
                                        self.last_state)
        return self

    def to_json(self) -> dict[str, Any]:
        """``{"initial", "steps": [{"observation", "possible"}], "final", "consistent",
        "failed_at", "last_state"}``; an inconsistent word's failing step has ``possible: []``."""
        steps = [{"observation": str(o), "possible": list(s.ids)}
                 for o, s in zip(self.word, self.states[1:], strict=False)]
        if self.failed_at is not None:
            steps.append({"observation": str(self.word[self.failed_at]), "possible": []})
        return {
            "initial": list(self.states[0].ids),
            "steps": steps,
            "final": list(self.final.ids),
            "consistent": self.consistent,
            "failed_at": self.failed_at,
            "last_state": {"after": len(self.states) - 1, "possible": list(self.last_state.ids)},
        }


@dataclass(frozen=True, eq=False)
class CodeRun:
    """What :meth:`RegionFilter.run_codes` found, without one object per step.

    ``regions`` (fixing words only) holds, for each observation ``i`` before the failure, the one
    region the body is in after it; ``None`` when the word went through the general kernel.
    ``masks`` (general kernel, when kept) holds the bitmask of every state up to the last
    non-empty one.
    """

    length: int
    initial: RegionSet
    last_state: RegionSet
    failed_at: int | None
    regions: np.ndarray | None = None
    masks: tuple[int, ...] | None = None

    @property
    def consistent(self) -> bool:
        return self.failed_at is None

    @property
    def final(self) -> RegionSet:
        return self.last_state if self.failed_at is None else RegionSet()

    def state(self, i: int) -> RegionSet:
        """The state after ``i`` observations (``0 ≤ i ≤`` the last non-empty step)."""
        last = self.length if self.failed_at is None else self.failed_at
        if not 0 <= i <= last:
            raise IndexError(f"step {i} is outside 0..{last}")
        if i == 0:
            return self.initial
        if self.regions is not None:
            return RegionSet(1 << int(self.regions[i - 1]))
        if self.masks is not None:
            return RegionSet(self.masks[i])
        if i == last:
            return self.last_state
        raise IndexError("states were not kept (run_codes(..., keep=False))")


# --------------------------------------------------------------------------------------------
# The filter


class RegionFilter:
    """The region filter over a region graph ``G``.

    Parameters
    ----------
    graph
        The region graph.
    initial
        Region ids or indices the body may start in; all regions when ``None``.
    bounce
        Bounce tolerance (docs/filters.md): an observation may also mean "entered the beam and
        backed out", staying in a region that borders a beam reporting it. ``True`` for every label,
        or the labels it applies to (a crossing of paired beams, for example, is never a bounce).

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),
    ...                          Beam("b", (4, 0), (4, 2), label="b")))
    >>> g = region_graph(decompose(env))
    >>> f = RegionFilter(g)
    >>> f.initial.ids
    ('r1', 'r2', 'r3')
    >>> s = f.update(f.initial, Observation("a"))
    >>> s.ids, f.update(s, Observation("b")).ids
    (('r1', 'r2'), ('r3',))
    >>> run = f.run("a b b b")
    >>> [st.ids for st in run.states], run.consistent
    ([('r1', 'r2', 'r3'), ('r1', 'r2'), ('r3',), ('r2',), ('r3',)], True)
    >>> bad = RegionFilter(g, ["r1"]).run("a b a")
    >>> bad.consistent, bad.failed_at, bad.last_state.ids
    (False, 2, ('r3',))
    """

    def __init__(self, graph: RegionGraph, initial: Iterable[str | int] | None = None, *,
                 bounce: bool | Iterable[str] = False) -> None:
        self.graph = graph
        self.bounce: Bounce = bounce if isinstance(bounce, bool) else frozenset(bounce)
        m = graph.n_regions
        if initial is None:
            start = RegionSet.full(m)
        else:
            start = RegionSet.of(_check_region(graph, r, i) for i, r in enumerate(initial))
            if not start:
                raise FilterError("the initial set of regions is empty")
        self.initial: RegionSet = start
        self._tables = _tables(graph, self.bounce)

    @classmethod
    def from_point(cls, graph: RegionGraph, point: Point2, bounce: bool = False) -> RegionFilter:
        """A filter that starts in the region containing ``point``.

        Raises
        ------
        LocationError
            If the point is on a beam, in an obstacle or outside ``W``.
        """
        region = graph.decomposition.locate(float(point[0]), float(point[1]))
        return cls(graph, [region.index], bounce=bounce)

    @property
    def n_regions(self) -> int:
        return self.graph.n_regions

    def code(self, observation: Observation | int) -> int:
        """The integer code of an observation (codes pass through, checked)."""
        if isinstance(observation, Observation):
            c = self.graph.code.get(observation)
            if c is None:
                raise ParseError(0, str(observation), "not an observation of this environment")
            return c
        c = int(observation)
        if not 0 <= c < len(self.graph.alphabet):
            raise ParseError(0, str(observation),
                             f"not an observation code (0..{len(self.graph.alphabet) - 1})")
        return c

    def update(self, state: RegionSet, observation: Observation | int) -> RegionSet:
        """The state after one more observation (pure: ``state`` is not changed).

        An impossible observation gives the empty set; it never raises for that.
        """
        return RegionSet(self._tables.step(state.mask, self.code(observation)))

    def run(self, word: str | Iterable[Observation | int | str], *,
            strict: bool = False) -> FilterRun:
        """Run the filter over a whole word from :attr:`initial`.

        Parameters
        ----------
        word
            Text (docs/filters.md), observations, tokens or integer codes.
        strict
            Raise :class:`~beamfilter.errors.InconsistentWordError` for an inconsistent word
            instead of returning a run with ``consistent=False``.
        """
        codes = encode_word(self.graph, word).tolist()
        alphabet = self.graph.alphabet
        word_obs = tuple(alphabet[c] for c in codes)
        masks = [self.initial.mask]
        _, failed = self._tables.forward(self.initial.mask, codes, masks)
        run = FilterRun(word_obs, tuple(RegionSet(x) for x in masks), failed is None, failed)
        return run.check() if strict else run

    def run_codes(self, codes: np.ndarray | Sequence[int], *, keep: bool = True) -> CodeRun:
        """Run over a word held as integer codes, vectorised when every code is fixing.

        Parameters
        ----------
        codes
            Observation codes (indices into ``graph.alphabet``), e.g. from :func:`encode_word`.
        keep
            Keep every state (a region array for fixing words, bitmasks otherwise).

        Examples
        --------
        >>> from beamfilter.environment import Beam, Environment
        >>> from beamfilter.geometry.decomposition import decompose
        >>> from beamfilter.graph.region_graph import region_graph
        >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
        ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),
        ...                          Beam("b", (4, 0), (4, 2), label="b", directed=True)))
        >>> g = region_graph(decompose(env))
        >>> f = RegionFilter(g)
        >>> run = f.run_codes(encode_word(g, "a' b' b a"))
        >>> run.consistent, run.last_state.ids, run.regions.tolist()
        (True, ('r1',), [1, 2, 1, 0])
        >>> f.run_codes(encode_word(g, "a' b' a")).failed_at
        2
        """
        arr = encode_word(self.graph, np.asarray(codes))
        k = len(arr)
        tables = self._tables
        if k == 0:
            return CodeRun(0, self.initial, self.initial, None,
                           masks=(self.initial.mask,) if keep else None)
        if tables.all_fixing or bool(
                (tables.fixing_target[np.bincount(arr, minlength=tables.n_codes) > 0] >= 0).all()):
            return self._run_fixing(arr, None, keep)
        kept = [self.initial.mask] if keep else None
        mask, failed = tables.forward(self.initial.mask, arr.tolist(), kept)
        return CodeRun(k, self.initial, RegionSet(mask), failed,
                       masks=tuple(kept) if kept is not None else None)

    def _run_fixing(self, arr: np.ndarray, tgt: np.ndarray | None, keep: bool) -> CodeRun:
        tables = self._tables
        k = len(arr)
        if not self.initial.mask & tables.sources[int(arr[0])]:
            return CodeRun(k, self.initial, self.initial, 0,
                           regions=np.empty(0, dtype=np.int64) if keep else None)
        # the region before observation i ≥ 1 is the fixed target of observation i - 1, so
        # whether observation i is possible depends only on the pair of codes (c_{i-1}, c_i)
        failed: int | None = None
        if arr.dtype == np.uint8 and arr.flags.c_contiguous:
            failed = _first_unfollowed_u8(arr, tables.follows_u8)
        else:
            follows = tables.follows
            n = np.int64(tables.n_codes)
            for lo in range(1, k, _CHUNK):
                hi = min(lo + _CHUNK, k)
                pairs = arr[lo - 1:hi - 1].astype(np.int64) * n + arr[lo:hi]
                ok = follows[pairs]
                if not ok.all():
                    failed = lo + int(np.argmin(ok))
                    break
        end = k if failed is None else failed
        targets = tables.fixing_target_small
        last = RegionSet(1 << int(targets[arr[end - 1]]))
        regions = (targets[arr[:end]] if tgt is None else tgt[:end]) if keep else None
        return CodeRun(k, self.initial, last, failed, regions=regions)

    def is_fixing(self, observation: Observation | int) -> bool:
        """Whether every edge observing ``observation`` ends in one region (it fixes the state)."""
        return bool(self._tables.fixing_target[self.code(observation)] >= 0)


def _first_unfollowed_u8(arr: np.ndarray, table: np.ndarray) -> int | None:
    """The first ``i ≥ 1`` with ``table[arr[i-1] + 256 * arr[i]]`` false, or ``None``.

    Adjacent ``uint8`` codes are read in place as ``uint16`` numbers, the even pairs
    ``(0, 1), (2, 3) …`` from the array and the odd pairs ``(1, 2), (3, 4) …`` from the array
    shifted by one, so the check is two table gathers with no arithmetic.
    """
    k = len(arr)
    step = _CHUNK * 2
    for lo in range(0, k - 1, step):
        hi = min(lo + step + 1, k)
        part = arr[lo:hi]
        n_even = (len(part)) // 2
        n_odd = (len(part) - 1) // 2
        even = table[part[: 2 * n_even].view("<u2")]
        odd = table[part[1: 1 + 2 * n_odd].view("<u2")]
        if even.all() and odd.all():
            continue
        first = k
        if not even.all():
            first = min(first, lo + 2 * int(np.argmin(even)) + 1)
        if not odd.all():
            first = min(first, lo + 2 * int(np.argmin(odd)) + 2)
        return first
    return None


def _check_region(graph: RegionGraph, region: str | int, position: int) -> int:
    m = graph.n_regions
    try:
        idx = _index(region)
    except FilterError:
        raise ParseError(position, str(region), f"not a region (regions are r1..r{m})") from None
    if idx >= m:
        raise ParseError(position, str(region), f"no such region (regions are r1..r{m})")
    return idx


def _tables(graph: RegionGraph, bounce: Bounce) -> _Tables:
    """The tables of ``graph`` (shared by every filter over the same graph object)."""
    return cached_on(graph, _Tables, bounce)
