"""Filters for several bodies (docs/bodies.md): sets of assignments or of occupancy vectors.

``n`` bodies move in the environment; the beams cannot tell them apart and exactly one body
crosses at a time. The information state after a word is the set of configurations the bodies can
be in:

- labelled bodies (``labelled=True``): the set of *assignments*, one region per body (the paper's
  ``pow(R^n)``; ``m^n`` assignments);
- unlabelled bodies (the default): the set of *occupancy vectors*, how many bodies are in each
  region (``C(m+n-1, n)`` of them, the paper's Fig. 12).

An observation moves one body along an edge of ``G`` with that observation; any body may have
moved. A :class:`BodiesState` holds its configurations as one sorted ``int64`` array of codes
(:mod:`beamfilter.graph.products`), never as a Python object per configuration, and the filter
step is a handful of array operations.

Initial states (:meth:`BodiesFilter.initial`) come from the CLI syntax ``r1,r1`` (one region per
body), ``r1,r1;r2,r2`` (alternatives), ``any`` (every configuration) or ``together`` (all bodies in
one region, any region); or from Python: an assignment (a sequence of region ids or indices), an
occupancy (a mapping ``region -> count``), or a collection of either.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final, TypeAlias

import numpy as np

from beamfilter.errors import BeamfilterError, BodiesSpecError, InconsistentWordError, TooLargeError
from beamfilter.graph.products import (
    DEFAULT_MAX_CONFIGURATIONS,
    BodyProduct,
    Codes,
    OccupancyProduct,
    body_product,
)
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.observation import Observation, Word
from beamfilter.words import Alphabet, parse_word

__all__ = [
    "ANY",
    "TOGETHER",
    "BodiesFilter",
    "BodiesRun",
    "BodiesState",
    "BodiesTracker",
    "InitialSpec",
]

ANY: Final = "any"
"""Initial spec: every configuration."""
TOGETHER: Final = "together"
"""Initial spec: every body in one region, any region."""

_Region: TypeAlias = str | int

_SHOW: Final = 6  # configurations shown by str() before "…"


class BodiesState:
    """A set of configurations of the bodies: an information state of :class:`BodiesFilter`.

    Immutable and hashable (two states are equal when they hold the same configurations of the
    same product), so it can key the breadth-first search of a question filter.

    Examples
    --------
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate_bodies import ring_environment
    >>> bf = BodiesFilter(region_graph(decompose(ring_environment(3))), 2, labelled=True)
    >>> s = bf.step(bf.initial("r1,r1"), "b")
    >>> len(s), s.assignments(), ("r2", "r1") in s
    (2, [('r1', 'r2'), ('r2', 'r1')], True)
    >>> print(s)
    {(r1, r2), (r2, r1)}
    """

    __slots__ = ("_hash", "codes", "product")

    def __init__(self, product: BodyProduct, codes: Codes) -> None:
        arr = np.array(codes, dtype=np.int64)
        arr.setflags(write=False)
        self.product = product
        self.codes = arr
        self._hash = hash((product.labelled, product.n_bodies, arr.tobytes()))

    # -- value semantics ------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BodiesState):
            return NotImplemented
        return (self._hash == other._hash and self.product.graph is other.product.graph
                and self.product.labelled == other.product.labelled
                and self.product.n_bodies == other.product.n_bodies
                and np.array_equal(self.codes, other.codes))

    def __hash__(self) -> int:
        return self._hash

    def __len__(self) -> int:
        return len(self.codes)

    def __repr__(self) -> str:
        kind = "assignments" if self.labelled else "occupancies"
        return f"BodiesState({len(self)} {kind}: {self})"

    def __str__(self) -> str:
        items = [self._format_row(r) for r in self.product.decode(self.codes[:_SHOW])]
        more = f", … ({len(self)} in all)" if len(self) > _SHOW else ""
        return "{" + ", ".join(items) + more + "}"

    def _format_row(self, row: np.ndarray) -> str:
        ids = self.region_ids
        if self.labelled:
            return "(" + ", ".join(ids[int(r)] for r in row) + ")"
        # unlabelled: the multiset of regions, e.g. r1*2+r3
        parts = []
        for r, group in itertools.groupby(int(x) for x in row):
            k = len(list(group))
            parts.append(ids[r] if k == 1 else f"{ids[r]}*{k}")
        return "+".join(parts)

    # -- queries --------------------------------------------------------------------------------

    @property
    def labelled(self) -> bool:
        return self.product.labelled

    @property
    def n_bodies(self) -> int:
        return self.product.n_bodies

    @property
    def region_ids(self) -> tuple[str, ...]:
        return self.product.graph.region_ids

    def rows(self) -> np.ndarray:
        """Region indices, one row per configuration and one column per body.

        For unlabelled bodies each row is the sorted multiset of the bodies' regions.
        """
        return self.product.decode(self.codes)

    def counts(self) -> np.ndarray:
        """Occupancy vectors, one row per configuration (``len(self) × m``)."""
        return self.product.counts(self.codes)

    def assignments(self) -> list[tuple[str, ...]]:
        """The configurations as tuples of region ids (sorted multisets when unlabelled)."""
        ids = self.region_ids
        return [tuple(ids[int(r)] for r in row) for row in self.rows()]

    def occupancies(self) -> list[dict[str, int]]:
        """The distinct occupancy vectors, as ``{region id: count}`` of the occupied regions."""
        ids = self.region_ids
        seen: dict[tuple[int, ...], None] = {}
        for row in self.counts().tolist():
            seen.setdefault(tuple(row), None)
        return [{ids[j]: c for j, c in enumerate(row) if c} for row in seen]

    def possible_regions(self, body: int | None = None) -> tuple[str, ...]:
        """Regions some body (or the given labelled body) may be in, in region order."""
        rows = self.rows()
        if body is not None:
            if not self.labelled:
                raise BeamfilterError("unlabelled bodies have no identity; omit the body index")
            if not 0 <= body < self.n_bodies:
                raise BeamfilterError(f"body {body} is out of range 0..{self.n_bodies - 1}")
            rows = rows[:, body]
        ids = self.region_ids
        return tuple(ids[int(r)] for r in np.unique(rows))

    def __contains__(self, item: object) -> bool:
        """An assignment (sequence of region ids or indices) or an occupancy (mapping)."""
        product = self.product
        try:
            if isinstance(item, Mapping):
                counts = _occupancy_counts(product, item, item)
                target = np.asarray(counts, dtype=np.int64)
                return bool((self.counts() == target).all(axis=1).any())
            if isinstance(item, str) or not isinstance(item, Sequence):
                return False
            row = [_region_index(product, r, item) for r in item]
            if len(row) != product.n_bodies:
                return False
            code = int(product.encode([row])[0])
        except BodiesSpecError:
            return False
        i = int(np.searchsorted(self.codes, code))
        return i < len(self.codes) and int(self.codes[i]) == code

    def to_json(self, limit: int | None = None) -> dict[str, Any]:
        """``{"labelled", "bodies", "size", "assignments" | "occupancies", "truncated"}``.

        Labelled states list assignments (one region id per body); unlabelled ones occupancies
        (``{region id: count}``). ``limit`` caps the list; ``truncated`` says whether it did.
        """
        shown = self.codes if limit is None else self.codes[:limit]
        sub = BodiesState(self.product, shown)
        doc: dict[str, Any] = {"labelled": self.labelled, "bodies": self.n_bodies,
                               "size": len(self)}
        if self.labelled:
            doc["assignments"] = [list(a) for a in sub.assignments()]
        else:
            ids = self.region_ids
            doc["occupancies"] = [{ids[j]: int(c) for j, c in enumerate(row) if c}
                                  for row in sub.counts()]
        doc["truncated"] = len(shown) < len(self)
        return doc


InitialSpec: TypeAlias = (
    str
    | BodiesState
    | Mapping[_Region, int]
    | Sequence[_Region]
    | Iterable[Sequence[_Region] | Mapping[_Region, int]]
)
"""What :meth:`BodiesFilter.initial` accepts (see the module docstring)."""


class BodiesFilter:
    """The filter of ``n_bodies`` bodies in the region graph ``graph`` (docs/bodies.md).

    Parameters
    ----------
    graph
        The region graph ``G``.
    n_bodies
        Number of bodies.
    labelled
        Track assignments (which body is where) instead of occupancy vectors.
    max_configurations
        Cap on the configurations one information state (or one step, before duplicates are
        merged) may hold; beyond it :class:`~beamfilter.errors.TooLargeError`.

    Raises
    ------
    TooLargeError
        When the configurations do not fit a 64-bit code (see ``docs/bodies.md`` for limits).

    Examples
    --------
    Two bodies together in room ``r1`` of the paper's Fig. 11 (``b`` separates ``r1`` from
    ``r2``, ``c`` separates ``r1`` from ``r3``, ``a`` separates ``r2`` from ``r3``):

    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate_bodies import ring_environment
    >>> bf = BodiesFilter(region_graph(decompose(ring_environment(3))), 2)
    >>> [str(s) for s in bf.run("b a", "r1,r1").states]
    ['{r1*2}', '{r1+r2}', '{r1+r3}']
    >>> str(bf.run("b b", "r1,r1").final)
    '{r1*2, r2*2}'
    >>> run = bf.run("a b", "r1,r1")  # a separates r2 from r3: it needs a body there
    >>> run.consistent, run.failed_at, str(run.last_state)
    (False, 0, '{r1*2}')
    >>> bf.final("b b", "r1,r1").occupancies()
    [{'r1': 2}, {'r2': 2}]
    """

    def __init__(self, graph: RegionGraph, n_bodies: int, *, labelled: bool = False,
                 max_configurations: int = DEFAULT_MAX_CONFIGURATIONS) -> None:
        self.graph = graph
        self.product = body_product(graph, n_bodies, labelled=labelled,
                                    max_configurations=max_configurations)
        self._alphabet = Alphabet.of(graph.decomposition.environment)

    def __repr__(self) -> str:
        kind = "labelled" if self.labelled else "unlabelled"
        return (f"BodiesFilter({self.n_bodies} {kind} bodies, {self.graph.n_regions} regions, "
                f"{self.product.size} configurations)")

    @property
    def labelled(self) -> bool:
        return self.product.labelled

    @property
    def n_bodies(self) -> int:
        return self.product.n_bodies

    @property
    def alphabet(self) -> tuple[Observation, ...]:
        """The observations of ``G``, in code order."""
        return self.graph.alphabet

    @property
    def symbols(self) -> tuple[str, ...]:
        """The observations as text (``"a"``, ``"a'"``), in code order."""
        return tuple(str(o) for o in self.graph.alphabet)

    # -- states ---------------------------------------------------------------------------------

    def state(self, codes: Iterable[int] | Codes) -> BodiesState:
        """The information state holding exactly the configurations with these codes."""
        return BodiesState(self.product, self.product.normalize(codes))

    def any(self) -> BodiesState:
        """Every configuration."""
        return BodiesState(self.product, self.product.all_codes())

    def together(self) -> BodiesState:
        """All bodies in one region, any region."""
        n = self.n_bodies
        rows = np.repeat(np.arange(self.graph.n_regions, dtype=np.int64)[:, None], n, axis=1)
        return self.state(self.product.encode(rows))

    def initial(self, spec: InitialSpec = ANY) -> BodiesState:
        """An information state from a spec (see the module docstring).

        Raises
        ------
        BodiesSpecError
            Naming the alternative and the region or count at fault.

        Examples
        --------
        >>> from beamfilter.geometry.decomposition import decompose
        >>> from beamfilter.graph.region_graph import region_graph
        >>> from beamfilter.simulate_bodies import ring_environment
        >>> g = region_graph(decompose(ring_environment(3)))
        >>> lab = BodiesFilter(g, 2, labelled=True)
        >>> len(lab.initial("any")), str(lab.initial("r1,r2;r3,r3")), str(lab.initial({"r1": 2}))
        (9, '{(r1, r2), (r3, r3)}', '{(r1, r1)}')
        >>> str(lab.initial({"r1": 1, "r2": 1}))
        '{(r1, r2), (r2, r1)}'
        >>> str(BodiesFilter(g, 2).initial("r2,r1;r1,r2"))
        '{r1+r2}'
        """
        product = self.product
        if isinstance(spec, BodiesState):
            if spec.product.graph is not self.graph or spec.labelled != self.labelled \
                    or spec.n_bodies != self.n_bodies:
                raise BodiesSpecError(spec, "belongs to a different bodies filter")
            state = spec
        elif isinstance(spec, str):
            state = self._from_text(spec)
        elif isinstance(spec, Mapping):
            state = self.state(self._occupancy_codes(spec, spec))
        else:
            items: list[Any] | None = list(spec) if isinstance(spec, Iterable) else None
            if items is None:
                raise BodiesSpecError(spec, "expected a spec string, an assignment, an occupancy "
                                            "or a collection of them")
            if items and all(isinstance(x, str | int) and not isinstance(x, bool)
                             for x in items):
                items = [items]  # one assignment
            codes: list[Codes] = []
            for item in items:
                if isinstance(item, Mapping):
                    codes.append(self._occupancy_codes(item, spec))
                elif isinstance(item, Sequence) and not isinstance(item, str):
                    codes.append(self._assignment_codes(item, spec))
                else:
                    raise BodiesSpecError(spec, f"{item!r} is neither an assignment nor an "
                                                "occupancy")
            state = self.state(np.concatenate(codes) if codes else np.zeros(0, np.int64))
        if len(state) == 0:
            raise BodiesSpecError(spec, "the initial state is empty")
        if len(state) > product.max_configurations:
            raise TooLargeError("the initial state", len(state), product.max_configurations)
        return state

    def _from_text(self, spec: str) -> BodiesState:
        text = spec.strip()
        if text.lower() == ANY:
            return self.any()
        if text.lower() == TOGETHER:
            return self.together()
        codes = []
        for k, alt in enumerate(text.split(";")):
            tokens = [t for t in alt.replace(",", " ").split() if t]
            if not tokens:
                raise BodiesSpecError(spec, f"alternative {k + 1} is empty")
            if len(tokens) != self.n_bodies:
                raise BodiesSpecError(
                    spec, f"alternative {k + 1} ({alt.strip()!r}) gives {len(tokens)} regions "
                          f"for {self.n_bodies} bodies")
            codes.append(self._assignment_codes(tokens, spec))
        return self.state(np.concatenate(codes))

    def _assignment_codes(self, item: Sequence[_Region], spec: object) -> Codes:
        row = [_region_index(self.product, r, spec) for r in item]
        if len(row) != self.n_bodies:
            raise BodiesSpecError(spec, f"assignment {list(item)!r} gives {len(row)} regions for "
                                        f"{self.n_bodies} bodies")
        return self.product.encode([row])

    def _occupancy_codes(self, item: Mapping[_Region, int], spec: object) -> Codes:
        counts = _occupancy_counts(self.product, item, spec)
        if isinstance(self.product, OccupancyProduct):
            return self.product.encode_counts([counts])
        # labelled: every assignment with these counts (a multinomial number of them)
        n = math.factorial(self.n_bodies)
        for c in counts:
            n //= math.factorial(c)
        if n > self.product.max_configurations:
            raise TooLargeError(f"the assignments of occupancy {dict(item)}", n,
                                      self.product.max_configurations)
        multiset = [r for r, c in enumerate(counts) for _ in range(c)]
        rows = np.array(list(_multiset_permutations(multiset)), dtype=np.int64)
        return self.product.encode(rows)

    # -- filtering ------------------------------------------------------------------------------

    def observation(self, observation: Observation | str | int) -> Observation:
        """Normalise one observation (an :class:`Observation`, its text, or its code)."""
        return self.graph.alphabet[self.product.observation_code(observation)]

    def parse_word(self, word: str | Iterable[Observation | str]) -> Word:
        """A word as observations: text (docs/filters.md) or an iterable of observations or
        tokens."""
        return parse_word(word, self._alphabet)

    def step(self, state: BodiesState, observation: Observation | str | int) -> BodiesState:
        """The next information state (empty when the observation is impossible).

        Only ``state`` and ``observation`` are needed: the filter is incremental.
        """
        return BodiesState(self.product, self.product.step(state.codes, observation))

    def run(self, word: str | Iterable[Observation | str], initial: InitialSpec = ANY, *,
            strict: bool = False) -> BodiesRun:
        """The information states before and after each observation.

        Like the single-body filter's run: an inconsistent word stops at the last non-empty
        state, with :attr:`BodiesRun.failed_at` the index of the first impossible observation.

        Parameters
        ----------
        word
            Text (docs/filters.md), observations or tokens.
        initial
            The initial state spec.
        strict
            Raise :class:`~beamfilter.errors.InconsistentWordError` for an inconsistent word
            instead of returning a run with ``consistent=False``.
        """
        obs = self.parse_word(word)
        state = self.initial(initial)
        states = [state]
        failed: int | None = None
        for i, y in enumerate(obs):
            nxt = self.step(state, y)
            if len(nxt) == 0:
                failed = i
                break
            states.append(nxt)
            state = nxt
        run = BodiesRun(obs, tuple(states), failed is None, failed)
        return run.check() if strict else run

    def final(self, word: str | Iterable[Observation | str],
              initial: InitialSpec = ANY) -> BodiesState:
        """The information state after ``word``, keeping only the current state in memory.

        Raises
        ------
        InconsistentWordError
            With the index of the first impossible observation and the last non-empty state.
        """
        tracker = self.tracker(initial)
        for y in self.parse_word(word):
            tracker.update(y)
        return tracker.state

    def tracker(self, initial: InitialSpec = ANY) -> BodiesTracker:
        """A mutable holder of the current state, updated one observation at a time."""
        return BodiesTracker(self, self.initial(initial))


@dataclass(frozen=True)
class BodiesRun:
    """The information states of a bodies filter over a word.

    ``states[0]`` is the initial state, ``states[i]`` the state after observation ``i - 1``. An
    inconsistent word's states stop at the last non-empty one: ``failed_at`` is the first
    impossible observation and ``len(states) == failed_at + 1``.
    """

    word: Word
    states: tuple[BodiesState, ...]
    consistent: bool
    failed_at: int | None

    @property
    def last_state(self) -> BodiesState:
        """The last non-empty state (the final state of a consistent word)."""
        return self.states[-1]

    @property
    def final(self) -> BodiesState:
        """The state after the whole word: empty when the word is inconsistent."""
        last = self.states[-1]
        return last if self.consistent else BodiesState(last.product, np.zeros(0, np.int64))

    def check(self) -> BodiesRun:
        """Return ``self``, or raise :class:`~beamfilter.errors.InconsistentWordError`."""
        if self.failed_at is not None:
            raise InconsistentWordError(self.failed_at, str(self.word[self.failed_at]),
                                        self.last_state)
        return self

    def to_json(self, limit: int | None = 100) -> dict[str, Any]:
        """``{"initial", "steps": [{"observation", "size"}], "final", "consistent", "failed_at",
        "last_state"}``; states as :meth:`BodiesState.to_json` (lists capped at ``limit``)."""
        steps = [{"observation": str(o), "size": len(s)}
                 for o, s in zip(self.word, self.states[1:], strict=False)]
        if self.failed_at is not None:
            steps.append({"observation": str(self.word[self.failed_at]), "size": 0})
        return {
            "initial": self.states[0].to_json(limit),
            "steps": steps,
            "final": self.final.to_json(limit),
            "consistent": self.consistent,
            "failed_at": self.failed_at,
            "last_state": {"after": len(self.states) - 1, **self.last_state.to_json(limit)},
        }


class BodiesTracker:
    """Incremental filtering: the current information state and how many observations it saw.

    An impossible observation raises :class:`~beamfilter.errors.InconsistentWordError` (with its
    index in the stream and the last non-empty state) and leaves the tracker unchanged, so a live
    source can report it and go on.

    Examples
    --------
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate_bodies import ring_environment
    >>> bf = BodiesFilter(region_graph(decompose(ring_environment(3))), 2)
    >>> t = bf.tracker("r1,r1")
    >>> for y in "bc":
    ...     _ = t.update(y)
    >>> str(t.state), t.index
    ('{r2+r3}', 2)
    >>> t = bf.tracker("r1,r1")
    >>> try:
    ...     t.update("a")  # a separates r2 from r3: no body is next to it
    ... except InconsistentWordError as exc:
    ...     print(exc.index, exc.last_state)
    0 {r1*2}
    """

    def __init__(self, bodies_filter: BodiesFilter, state: BodiesState) -> None:
        self.filter = bodies_filter
        self.state = state
        self.index = 0

    def update(self, observation: Observation | str | int) -> BodiesState:
        """Apply one observation and return the new state."""
        y = self.filter.observation(observation)
        nxt = self.filter.step(self.state, y)
        if len(nxt) == 0:
            raise InconsistentWordError(self.index, str(y), self.state)
        self.state = nxt
        self.index += 1
        return nxt


def _region_index(product: BodyProduct, region: object, spec: object) -> int:
    m = product.n_regions
    if isinstance(region, bool):
        raise BodiesSpecError(spec, f"{region!r} is not a region")
    if isinstance(region, int | np.integer):
        if 0 <= int(region) < m:
            return int(region)
        raise BodiesSpecError(spec, f"region index {region} is out of range 0..{m - 1}")
    if isinstance(region, str):
        token = region.strip()
        if token.startswith("r") and token[1:].isdigit() and 1 <= int(token[1:]) <= m:
            return int(token[1:]) - 1
        raise BodiesSpecError(spec, f"unknown region {token!r} (regions are r1..r{m})")
    raise BodiesSpecError(spec, f"{region!r} is not a region id")


def _occupancy_counts(product: BodyProduct, item: Mapping[Any, Any], spec: object) -> list[int]:
    counts = [0] * product.n_regions
    for region, count in item.items():
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
            raise BodiesSpecError(spec, f"count {count!r} of region {region!r} is not a "
                                        "non-negative integer")
        counts[_region_index(product, region, spec)] += int(count)
    if sum(counts) != product.n_bodies:
        raise BodiesSpecError(spec, f"occupancy {dict(item)} holds {sum(counts)} bodies, "
                                    f"not {product.n_bodies}")
    return counts


def _multiset_permutations(items: list[int]) -> Iterator[tuple[int, ...]]:
    """Distinct orderings of a sorted multiset, each once (unlike itertools.permutations)."""
    counts: dict[int, int] = {}
    for x in items:
        counts[x] = counts.get(x, 0) + 1
    values = sorted(counts)
    n = len(items)
    current: list[int] = []

    def rec() -> Iterator[tuple[int, ...]]:
        if len(current) == n:
            yield tuple(current)
            return
        for v in values:
            if counts[v]:
                counts[v] -= 1
                current.append(v)
                yield from rec()
                current.pop()
                counts[v] += 1

    return rec()
