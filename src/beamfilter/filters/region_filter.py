"""The single-body region filter (docs/filters.md, paper Sec. 4.1).

The information state is the set of regions the body may be in, held as a
:class:`~beamfilter.filters.region_set.RegionSet` (an immutable bitmask over region indices). One
observation maps a state ``R`` to ``{v : u ∈ R and G has an edge u → v observing y}``; with
*bounce tolerance* every region ``u`` that borders a beam reporting ``y`` (i.e. that has an edge
``u → ·`` observing ``y``) may also stay where it is.

Two kernels compute the same thing:

- :meth:`RegionFilter.update` / :meth:`RegionFilter.run`: one step per observation over Python
  integer bitmasks, eight regions per table lookup, with a memo of ``(state, observation)`` pairs
  (the filter is a deterministic automaton over the reachable states, which long words revisit);
- :meth:`RegionFilter.run_codes`: for a word already held as integer codes. When every code in
  it is *fixing* — all edges observing it end in one region, as for the beams of a DDD
  (distinguishable, directed, disjoint) collection without bounce — the region after each
  crossing is a table lookup and consistency is one vectorised comparison, with no sequential loop
  at all. Other words go through the memoised loop.

The tables both kernels read are built once per graph (:mod:`beamfilter.filters.tables`).

A word that no path can produce is never an error by default: :class:`FilterRun` records the first
failing index and the last non-empty state. ``strict=True`` (or :meth:`FilterRun.check`) raises
:class:`~beamfilter.errors.InconsistentWordError` instead.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from beamfilter.errors import FilterError, InconsistentWordError, ParseError
from beamfilter.filters.region_set import RegionSet, check_region
from beamfilter.filters.tables import Bounce, encode_word, transition_tables
from beamfilter.observation import Observation, Word

if TYPE_CHECKING:
    from beamfilter.environment import Point2
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["CodeRun", "FilterRun", "RegionFilter"]

#: Observations per slice of the vectorised kernel (keeps its temporaries in cache).
_CHUNK: Final = 1 << 18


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
            start = RegionSet.of(check_region(graph, r, i) for i, r in enumerate(initial))
            if not start:
                raise FilterError("the initial set of regions is empty")
        self.initial: RegionSet = start
        self._tables = transition_tables(graph, self.bounce)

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
