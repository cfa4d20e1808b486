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

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from beamfilter.errors import BodiesSpecError, InconsistentWordError, TooLargeError
from beamfilter.filters.bodies_state import (
    ANY,
    TOGETHER,
    BodiesRun,
    BodiesState,
    InitialSpec,
    RegionSpec,
    multiset_permutations,
    occupancy_counts,
    spec_region_index,
)
from beamfilter.graph.products import (
    DEFAULT_MAX_CONFIGURATIONS,
    Codes,
    OccupancyProduct,
    body_product,
)
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.observation import Observation, Word
from beamfilter.words import Alphabet, parse_word, tokenize

__all__ = ["BodiesFilter", "BodiesTracker"]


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

    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
    >>> [str(s) for s in bodies.run("b a", "r1,r1").states]
    ['{r1*2}', '{r1+r2}', '{r1+r3}']
    >>> str(bodies.run("b b", "r1,r1").final)
    '{r1*2, r2*2}'
    >>> run = bodies.run("a b", "r1,r1")  # a separates r2 from r3: it needs a body there
    >>> run.consistent, run.failed_at, str(run.last_state)
    (False, 0, '{r1*2}')
    >>> bodies.final("b b", "r1,r1").occupancies()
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
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph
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
            tokens = tokenize(alt)  # regions are separated as the observations of a word are
            if not tokens:
                raise BodiesSpecError(spec, f"alternative {k + 1} is empty")
            if len(tokens) != self.n_bodies:
                raise BodiesSpecError(
                    spec, f"alternative {k + 1} ({alt.strip()!r}) gives {len(tokens)} regions "
                          f"for {self.n_bodies} bodies")
            codes.append(self._assignment_codes(tokens, spec))
        return self.state(np.concatenate(codes))

    def _assignment_codes(self, item: Sequence[RegionSpec], spec: object) -> Codes:
        row = [spec_region_index(self.product, r, spec) for r in item]
        if len(row) != self.n_bodies:
            raise BodiesSpecError(spec, f"assignment {list(item)!r} gives {len(row)} regions for "
                                        f"{self.n_bodies} bodies")
        return self.product.encode([row])

    def _occupancy_codes(self, item: Mapping[RegionSpec, int], spec: object) -> Codes:
        counts = occupancy_counts(self.product, item, spec)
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
        rows = np.array(list(multiset_permutations(multiset)), dtype=np.int64)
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


class BodiesTracker:
    """Incremental filtering: the current information state and how many observations it saw.

    An impossible observation raises :class:`~beamfilter.errors.InconsistentWordError` (with its
    index in the stream and the last non-empty state) and leaves the tracker unchanged, so a live
    source can report it and go on.

    Examples
    --------
    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
    >>> t = bodies.tracker("r1,r1")
    >>> for y in "bc":
    ...     _ = t.update(y)
    >>> str(t.state), t.index
    ('{r2+r3}', 2)
    >>> t = bodies.tracker("r1,r1")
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
