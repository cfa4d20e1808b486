"""Reduction of question filters: :func:`reduce_filter` and its result :class:`Reduction`.

The question filter is a partial Moore machine: an observation that is impossible in an
information state has no transition. A *reduction* is a deterministic machine that gives the same
output as the original on every observation sequence the original accepts; on other sequences it
may do anything (the "improper" reduction of O'Kane & Shell, and Saberifar et al.). Finding the
smallest one is NP-hard: it is the minimisation of an incompletely specified machine
(docs/bodies.md, "Reduction").
"""

from __future__ import annotations

import time
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
from numpy.typing import NDArray

from beamfilter.errors import FilterError, MethodError
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.reduction.compatibility import Spec, propagate
from beamfilter.filters.reduction.cover import Cover, shrink
from beamfilter.filters.reduction.greedy import first_bounds, heuristic
from beamfilter.filters.reduction.sat import exact_search
from beamfilter.filters.reduction.verify import verify_reduction

__all__ = ["AUTO_EXACT_MAX_STATES", "DEFAULT_TIME_LIMIT", "Method", "Reduction", "reduce_filter"]

Method = Literal["auto", "exact", "heuristic"]

AUTO_EXACT_MAX_STATES: Final = 400
"""``method="auto"`` tries the exact search only when the Hopcroft quotient is at most this big."""

DEFAULT_TIME_LIMIT: Final = 10.0


def moore_quotient(f: QuestionFilter) -> tuple[Spec, NDArray[np.intp], NDArray[np.intp]]:
    """The reachable part of ``f`` with Nerode-equivalent states merged, as a :class:`Spec`.

    Impossible observations count as a move to a dead state (the equivalence of
    :func:`~beamfilter.filters.reduction.hopcroft_minimize`). Equivalent states are compatible
    with exactly the same states, so the quotient changes no answer and shrinks every later step.
    Refinement by signatures in numpy (``np.unique`` over the rows ``(block, block of each
    successor)``): a few vectorised rounds beat Hopcroft's per-state bookkeeping in Python here.

    Returns the spec, the block of each state of ``f`` (``-1`` if unreachable) and, per block,
    one of its states.
    """
    order = np.asarray(f.reachable_states(), dtype=np.intp)
    n = len(order)
    new = np.full(f.n_states, -1, dtype=np.intp)
    new[order] = np.arange(n)
    index = {y: i for i, y in enumerate(f.alphabet)}
    delta = np.full((len(f.alphabet), n), -1, dtype=np.intp)
    moves = len(f.transitions)
    src = np.fromiter((s for s, _ in f.transitions), dtype=np.intp, count=moves)
    sym = np.fromiter((index[y] for _, y in f.transitions), dtype=np.intp, count=moves)
    dst = np.fromiter(f.transitions.values(), dtype=np.intp, count=moves)
    kept = new[src] >= 0
    delta[sym[kept], new[src[kept]]] = new[dst[kept]]
    codes: dict[Hashable, int] = {}
    out = np.array([codes.setdefault(f.outputs[s], len(codes)) for s in order.tolist()],
                   dtype=np.intp)
    block, count = out, len(codes)
    while True:
        padded = np.append(block, -1)  # delta's -1 picks the dead state's block
        # the rank of each row (block, block of each successor) in lexicographic order: the
        # columns are packed into one integer while it fits in 62 bits, and ranked by 1-D
        # np.unique (many times quicker than np.unique(axis=0)) only when it would not
        inverse, bound = block, count
        for column in padded[delta]:
            if bound * (n + 1) >= 1 << 62:
                inverse = np.unique(inverse, return_inverse=True)[1].reshape(-1)
                bound = n
            inverse = inverse * (n + 1) + (column + 1)
            bound *= n + 1
        inverse = np.unique(inverse, return_inverse=True)[1].reshape(-1)
        new_count = int(inverse.max()) + 1 if n else 0
        block = inverse
        if new_count == count:
            break
        count = new_count
    # renumber blocks in order of first appearance, so block 0 holds the initial state
    first = np.full(count, n, dtype=np.intp)
    np.minimum.at(first, block, np.arange(n))
    rank = np.empty(count, dtype=np.intp)
    rank[np.argsort(first, kind="stable")] = np.arange(count)
    block = rank[block]
    rep = np.sort(first)
    padded = np.append(block, -1)
    delta_q = padded[delta[:, rep]]
    out_q = out[rep]
    inc = propagate(out_q[:, None] != out_q[None, :], delta_q)
    state_block = np.full(f.n_states, -1, dtype=np.intp)
    state_block[order] = block
    return Spec(delta_q, inc, 0), state_block, order[rep]


def _bfs_classes(cover: Cover) -> list[int]:
    """Classes in breadth-first order from the initial class, successors in input order."""
    succ = cover.succ.tolist()
    order = [cover.initial]
    seen = {cover.initial}
    for c in order:  # grows while iterating: a breadth-first queue
        for d in succ[c]:
            if d >= 0 and d not in seen:
                seen.add(d)
                order.append(d)
    return order


def _reduced_filter(
    f: QuestionFilter, cover: Cover, related: dict[int, set[int]], state_block: NDArray[np.intp]
) -> tuple[QuestionFilter, tuple[frozenset[int], ...]]:
    """The reduced filter of a shrunk cover of the quotient, and each original state's classes."""
    order = _bfs_classes(cover)
    new = {c: i for i, c in enumerate(order)}
    relation = tuple(
        frozenset(new[c] for c in related.get(int(b), ())) if b >= 0 else frozenset()
        for b in state_block.tolist()
    )
    stands: list[list[int]] = [[] for _ in order]
    for s, cs in enumerate(relation):
        for c in cs:
            stands[c].append(s)
    # Built here rather than by ``f.quotient``, whose checks repeat what verify_reduction checks
    # right after (each class's members share an output, its successors hold theirs); on the
    # machines where the SAT search is quick they cost a third of the whole reduction.
    succ = cover.succ.tolist()
    transitions = {(c, f.alphabet[y]): new[d]
                   for c, c_old in enumerate(order) for y, d in enumerate(succ[c_old]) if d >= 0}
    labels = None
    if f.state_labels is not None:
        labels = tuple(f.state_labels[ms[0]] + (f" (+{len(ms) - 1})" if len(ms) > 1 else "")
                       for ms in stands)
    machine = QuestionFilter(initial=0, alphabet=f.alphabet, transitions=transitions,
                             outputs=tuple(f.outputs[ms[0]] for ms in stands),
                             state_labels=labels)
    return machine, relation


@dataclass(frozen=True)
class Reduction:
    """The result of :func:`reduce_filter`.

    Attributes
    ----------
    filter
        The reduced filter (all states reachable, numbered breadth-first).
    states_before
        States of the original filter, unreachable ones included.
    states_after
        States of :attr:`filter`.
    minimal
        ``True`` when no smaller filter can give the same outputs (proven by the SAT search or
        because the size meets the lower bound).
    method
        ``"exact"`` when the exact search was allowed and the result is proven minimal (by the
        SAT search or because the heuristic already met the lower bound), else ``"heuristic"``.
    mapping
        Per original state, the reduced state that stands for it (``None`` if unreachable). When
        an original state is split over several reduced states (:attr:`is_partition` is
        ``False``), the lowest one; :attr:`relation` has them all.
    relation
        Per original state, every reduced state that stands for it; a simulation relation, what
        :func:`verify_reduction` checks.
    lower_bound
        The best proven lower bound on the size of any reduction.
    """

    filter: QuestionFilter
    states_before: int
    states_after: int
    minimal: bool
    method: Literal["exact", "heuristic"]
    mapping: tuple[int | None, ...]
    relation: tuple[frozenset[int], ...]
    lower_bound: int

    @property
    def is_partition(self) -> bool:
        """Whether every original state corresponds to exactly one reduced state.

        Examples
        --------
        >>> from beamfilter.filters.automaton import QuestionFilter
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1},
        ...                    outputs=("x", "x"))
        >>> r = reduce_filter(f)
        >>> r.is_partition, r.mapping
        (True, (0, 0))
        """
        return all(len(cs) <= 1 for cs in self.relation)


def reduce_filter(
    f: QuestionFilter,
    method: Method = "auto",
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> Reduction:
    """The smallest (or a small) filter agreeing with ``f`` on every word ``f`` accepts.

    Observations impossible in a state are "don't care": the result may accept more words than
    ``f``, with any outputs on them (docs/bodies.md).

    Parameters
    ----------
    f
        The question filter.
    method
        ``"exact"``: the heuristic, then a SAT search for the minimum (module docstring).
        ``"heuristic"``: greedy merging, fast on large filters, no guarantee of minimality.
        ``"auto"``: the heuristic, then the exact search when the filter is small enough
        (at most :data:`AUTO_EXACT_MAX_STATES` states after Hopcroft) and the heuristic does not
        already meet the lower bound.
    time_limit
        Seconds for the whole exact search (``None``: no limit). When it runs out, the best
        machine found so far is returned with ``minimal=False`` (unless it meets the bound).

    Returns
    -------
    Reduction
        The reduced filter, its size, whether it is proven minimal and the state mapping. It has
        passed :func:`verify_reduction`.

    Raises
    ------
    ValueError
        For an unknown ``method``.
    ReductionError
        If verification fails (a bug; never expected).

    Examples
    --------
    "Has there been an odd number of crossings?", where ``b`` is possible only in some states.
    Hopcroft needs 4 states plus the dead state; ignoring impossible observations, 2 suffice:

    >>> from beamfilter.filters.automaton import QuestionFilter
    >>> from beamfilter.filters.reduction import hopcroft_minimize
    >>> f = QuestionFilter(
    ...     initial=0, alphabet=("a", "b"),
    ...     transitions={(0, "a"): 1, (1, "a"): 2, (1, "b"): 2, (2, "a"): 3, (2, "b"): 3,
    ...                  (3, "a"): 0},
    ...     outputs=("even", "odd", "even", "odd"))
    >>> hopcroft_minimize(f).n_states
    5
    >>> r = reduce_filter(f, "exact")
    >>> r.states_after, r.minimal, r.mapping
    (2, True, (0, 1, 0, 1))
    """
    if method not in ("auto", "exact", "heuristic"):
        raise MethodError(method, known=("auto", "exact", "heuristic"))
    if time_limit is not None and time_limit < 0:
        raise FilterError(f"time_limit must be non-negative, got {time_limit!r}",
                          where="time_limit")
    deadline = time.monotonic() + time_limit if time_limit is not None else None

    spec, state_block, _ = moore_quotient(f)
    want_exact = method == "exact" or (
        method == "auto" and spec.n_states <= AUTO_EXACT_MAX_STATES
    )
    # the exact search needs the bound less than a good start: one greedy order will do
    best, clique = first_bounds(spec, deadline, orders=1 if want_exact else 3)
    lower = max(len(clique), 1)
    minimal = best.n_classes <= lower
    used: Literal["exact", "heuristic"] = "heuristic"
    if want_exact and not minimal:
        best, lower, minimal = exact_search(spec, clique, best, lower, deadline)
        if not minimal:  # out of time: the other greedy orders are cheap and may do better
            other = heuristic(spec, None, lower=lower)
            best = other if other.n_classes < best.n_classes else best
    if method != "heuristic" and minimal:
        used = "exact"

    shrunk, related = shrink(spec, best)
    machine, relation = _reduced_filter(f, shrunk, related, state_block)
    mapping = tuple(min(cs) if cs else None for cs in relation)
    verify_reduction(f, machine, relation)
    return Reduction(
        filter=machine,
        states_before=f.n_states,
        states_after=machine.n_states,
        minimal=minimal or machine.n_states <= lower,
        method=used,
        mapping=mapping,
        relation=relation,
        lower_bound=min(lower, machine.n_states),
    )
