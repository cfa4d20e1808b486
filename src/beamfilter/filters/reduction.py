"""Reduction of question filters (SPEC §7, "Filter reduction").

The question filter of SPEC §7 is a partial Moore machine: an observation that is impossible in an
information state has no transition. A *reduction* is a deterministic machine that gives the same
output as the original on every observation sequence the original accepts; on other sequences it
may do anything (the "improper" reduction of O'Kane & Shell, *Concise planning and filtering:
hardness and algorithms*, and Saberifar et al.). Finding the smallest one is NP-hard; it is the
minimisation of an incompletely specified machine.

What this module offers:

- :func:`hopcroft_minimize`, the classic baseline: complete the machine with a dead state whose
  output is :data:`~beamfilter.filters.automaton.IMPOSSIBLE` and minimise it. Impossible
  observations are then treated as meaningful, so the result is usually larger than necessary.
- :func:`reduce_filter`, which treats them as "don't care":

  1. two states are *compatible* when no sequence accepted from both leads to different outputs
     (:func:`incompatibility_matrix`, a fixpoint over pairs);
  2. the *heuristic* merges compatible classes greedily, closing every merge under successors
     (merging two states forces merging their successors on each common observation), starting
     from the Hopcroft partition, so it is never worse than Hopcroft without its dead state;
  3. the *exact* method asks a SAT solver for a closed cover by ``k`` classes: ``x[s, c]``
     (state ``s`` in class ``c``), every state in at least one class, incompatible states never
     in one class, and for each class ``c`` and observation ``y`` one class ``c'`` holding all
     ``y``-successors of the members of ``c``. ``k`` goes down from the heuristic's size until
     the formula is unsatisfiable, which proves the last machine minimal; the lower bound is a
     clique of pairwise incompatible states. Classes may overlap: incompletely specified
     machines can need that to reach the minimum (Paull & Unger; random filters with many
     impossible observations often do), and then an original state stands for several reduced
     states. When a partition of the same size exists it is preferred.

Every result is checked by :func:`verify_reduction` before it is returned.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Final, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from beamfilter.errors import BeamfilterError
from beamfilter.filters.automaton import (
    IMPOSSIBLE,
    QuestionFilter,
    StatePair,
    Symbol,
    traced_word,
)

__all__ = [
    "IMPOSSIBLE",
    "HopcroftResult",
    "Reduction",
    "ReductionError",
    "hopcroft_minimize",
    "incompatibility_matrix",
    "reduce_filter",
    "verify_reduction",
]

Method = Literal["auto", "exact", "heuristic"]

AUTO_EXACT_MAX_STATES: Final = 400
"""``method="auto"`` tries the exact search only when the Hopcroft quotient is at most this big."""

MAX_CLAUSES: Final = 6_000_000
"""Encodings estimated larger than this are not built (memory and build time, not solving)."""

DEFAULT_TIME_LIMIT: Final = 10.0

_SOLVER: Final = "glucose4"  # supports interrupt(), which the time limit relies on


class ReductionError(BeamfilterError, ValueError):
    """A claimed reduction does not reproduce the original filter.

    Attributes
    ----------
    problem
        What is wrong.
    word
        A shortest observation sequence, accepted by the original, on which the reduction goes
        wrong (``None`` for purely structural problems such as a malformed mapping).
    """

    def __init__(self, problem: str, word: tuple[Symbol, ...] | None = None) -> None:
        self.problem = problem
        self.word = word
        where = f" (word: {' '.join(word) or 'empty'})" if word is not None else ""
        super().__init__(f"{problem}{where}")


# -- Hopcroft ------------------------------------------------------------------------------------


class HopcroftResult(NamedTuple):
    """What :func:`hopcroft_minimize` returns: unpacks as ``(n_states, filter)``."""

    n_states: int
    """States of the minimal complete machine, the dead state included."""
    filter: QuestionFilter
    """The minimal complete machine (its dead state, if any, outputs ``IMPOSSIBLE``)."""

    @property
    def dead_state(self) -> int | None:
        """The dead state of :attr:`filter`, or ``None`` when the original was complete.

        Examples
        --------
        >>> from beamfilter.filters.automaton import QuestionFilter
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={(0, "a"): 0},
        ...                    outputs=(1,))
        >>> hopcroft_minimize(f).dead_state
        1
        """
        for s, out in enumerate(self.filter.outputs):
            if out is IMPOSSIBLE:
                return s
        return None

    def without_dead(self) -> QuestionFilter:
        """The machine with the dead state removed, transitions into it becoming impossible.

        This is itself a valid reduction of the original filter.

        Examples
        --------
        >>> from beamfilter.filters.automaton import QuestionFilter
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={(0, "a"): 0},
        ...                    outputs=(1,))
        >>> dict(hopcroft_minimize(f).without_dead().transitions)
        {(0, 'a'): 0}
        """
        dead = self.dead_state
        if dead is None:
            return self.filter
        return self.filter.renumbered([s for s in range(self.filter.n_states) if s != dead])


def _hopcroft_partition(f: QuestionFilter) -> tuple[list[int], int, bool]:
    """Hopcroft refinement of the reachable part of ``f`` completed with a dead state.

    ``f`` must have all states reachable. Returns the block of each state (the dead state, when
    added, is state ``f.n_states``), the number of blocks and whether a dead state was added.
    """
    n = f.n_states
    symbols = f.alphabet
    needs_dead = len(f.transitions) < n * len(symbols)
    total = n + 1 if needs_dead else n
    dead = n
    delta = [[f.successors(s).get(y, dead) for s in range(n)] for y in symbols]
    if needs_dead:
        for row in delta:
            row.append(dead)
    inverse: list[list[list[int]]] = [[[] for _ in range(total)] for _ in symbols]
    for yi, row in enumerate(delta):
        for s, t in enumerate(row):
            inverse[yi][t].append(s)

    by_output: dict[Hashable, int] = {}
    block_of = [0] * total
    blocks: list[set[int]] = []
    for s in range(total):
        out = f.outputs[s] if s < n else IMPOSSIBLE
        b = by_output.get(out)
        if b is None:
            b = by_output[out] = len(blocks)
            blocks.append(set())
        blocks[b].add(s)
        block_of[s] = b

    pending = [(b, yi) for b in range(len(blocks)) for yi in range(len(symbols))]
    queued = set(pending)
    while pending:
        splitter = pending.pop()
        queued.discard(splitter)
        b, yi = splitter
        preimage: dict[int, list[int]] = {}
        for t in blocks[b]:
            for s in inverse[yi][t]:
                preimage.setdefault(block_of[s], []).append(s)
        for target, hit in preimage.items():
            if len(hit) == len(blocks[target]):
                continue
            new = len(blocks)
            moved = set(hit)
            blocks[target] -= moved
            blocks.append(moved)
            for s in moved:
                block_of[s] = new
            for zi in range(len(symbols)):
                # Hopcroft's trick: if (target, z) is still pending both halves must be; otherwise
                # the smaller half suffices, which is what makes the algorithm n log n.
                if (target, zi) in queued:
                    add = (new, zi)
                else:
                    add = (new, zi) if len(moved) <= len(blocks[target]) else (target, zi)
                if add not in queued:
                    queued.add(add)
                    pending.append(add)
    return block_of, len(blocks), needs_dead


def hopcroft_minimize(f: QuestionFilter) -> HopcroftResult:
    """Classic minimisation, treating impossible observations as a dead state.

    The reachable part of ``f`` is completed with a dead state (output
    :data:`~beamfilter.filters.automaton.IMPOSSIBLE`, every observation loops) and minimised with
    Hopcroft's partition refinement. This is the baseline: it keeps apart states that differ only
    in which observations are impossible, so it usually has more states than
    :func:`reduce_filter` finds.

    Returns
    -------
    HopcroftResult
        ``(n_states, filter)``: the number of states of the minimal complete machine (dead state
        included) and that machine, numbered breadth-first from its initial state.

    Examples
    --------
    >>> from beamfilter.filters.automaton import QuestionFilter
    >>> f = QuestionFilter(initial=0, alphabet=("a", "b"),
    ...                    transitions={(0, "a"): 1, (1, "b"): 0}, outputs=("x", "x"))
    >>> n, m = hopcroft_minimize(f)
    >>> n, m.outputs
    (3, ('x', 'x', IMPOSSIBLE))
    >>> hopcroft_minimize(f).without_dead().n_states
    2
    """
    trimmed = f.reachable()
    block_of, n_blocks, needs_dead = _hopcroft_partition(trimmed)
    n = trimmed.n_states
    total = n + 1 if needs_dead else n
    rep: dict[int, int] = {}
    for s in range(total):
        rep.setdefault(block_of[s], s)
    transitions: dict[tuple[int, Symbol], int] = {}
    outputs: list[Hashable] = [None] * n_blocks
    for b, s in rep.items():
        outputs[b] = trimmed.outputs[s] if s < n else IMPOSSIBLE
        for y in trimmed.alphabet:
            t = trimmed.successors(s).get(y) if s < n else None
            transitions[(b, y)] = block_of[t] if t is not None else block_of[n]
    machine = QuestionFilter(
        initial=block_of[trimmed.initial],
        alphabet=trimmed.alphabet,
        transitions=transitions,
        outputs=tuple(outputs),
    ).reachable()
    return HopcroftResult(machine.n_states, machine)


# -- compatibility -------------------------------------------------------------------------------


def _delta_arrays(f: QuestionFilter) -> list[NDArray[np.intp]]:
    arrays = []
    for y in f.alphabet:
        row = np.full(f.n_states, -1, dtype=np.intp)
        for s in range(f.n_states):
            t = f.successors(s).get(y)
            if t is not None:
                row[s] = t
        arrays.append(row)
    return arrays


def incompatibility_matrix(f: QuestionFilter) -> NDArray[np.bool_]:
    """Which pairs of states are incompatible, as an ``n × n`` boolean matrix.

    States ``p`` and ``q`` are incompatible when some observation sequence possible from both
    leads to different outputs; the matrix is the least fixpoint of "outputs differ, or some
    observation possible in both leads to an incompatible pair". Pairs are updated a whole
    observation at a time with numpy, which is why this is fast enough for thousands of states.

    Examples
    --------
    >>> from beamfilter.filters.automaton import QuestionFilter
    >>> f = QuestionFilter(initial=0, alphabet=("a",),
    ...                    transitions={(0, "a"): 2, (1, "a"): 3}, outputs=(0, 0, 1, 2))
    >>> incompatibility_matrix(f).astype(int)
    array([[0, 1, 1, 1],
           [1, 0, 1, 1],
           [1, 1, 0, 1],
           [1, 1, 1, 0]])
    """
    codes: dict[Hashable, int] = {}
    out = np.array([codes.setdefault(v, len(codes)) for v in f.outputs], dtype=np.intp)
    inc = out[:, None] != out[None, :]
    moves = []
    for row in _delta_arrays(f):
        idx = np.nonzero(row >= 0)[0]
        if len(idx) > 1:
            moves.append((np.ix_(idx, idx), np.ix_(row[idx], row[idx])))
    count = int(inc.sum())
    while True:
        for here, there in moves:
            inc[here] |= inc[there]
        new_count = int(inc.sum())
        if new_count == count:
            return inc
        count = new_count


def _greedy_clique(inc: NDArray[np.bool_], tries: int = 32) -> list[int]:
    """A large set of pairwise incompatible states: a lower bound and the SAT symmetry breaker."""
    m = inc.shape[0]
    degree = inc.sum(axis=1)
    order = np.argsort(-degree, kind="stable")
    best: list[int] = []
    for start in order[: min(m, tries)]:
        clique = [int(start)]
        candidates = inc[start].copy()
        for v in order:
            if candidates[v]:
                clique.append(int(v))
                candidates &= inc[v]
        if len(clique) > len(best):
            best = clique
    return best


# -- heuristic -----------------------------------------------------------------------------------


class _Merger:
    """Union-find over states with class-level incompatibility and successor closure.

    ``try_merge`` either merges two classes together with everything the merge forces (the
    successors on each common observation, recursively) or, if that would put two incompatible
    states into one class, undoes every change and reports failure.
    """

    def __init__(self, f: QuestionFilter, inc: NDArray[np.bool_]) -> None:
        m = f.n_states
        self.parent = list(range(m))
        self.size = [1] * m
        self.conflict = inc.copy()  # rows/columns of roots: class-level incompatibility
        self.succ: list[dict[Symbol, int]] = [dict(f.successors(s)) for s in range(m)]

    def find(self, s: int) -> int:
        while self.parent[s] != s:
            s = self.parent[s]
        return s

    def try_merge(self, a: int, b: int) -> list[tuple[int, int]] | None:
        """Merge the classes of ``a`` and ``b`` and all that follows, or change nothing.

        Returns the unions made, as ``(kept root, absorbed root)``, or ``None`` on failure.
        """
        undo: list[tuple[int, int, NDArray[np.bool_], NDArray[np.bool_], dict[Symbol, int]]] = []
        pending = [(a, b)]
        conflict = self.conflict
        while pending:
            x, y = pending.pop()
            rx, ry = self.find(x), self.find(y)
            if rx == ry:
                continue
            if conflict[rx, ry]:
                for keep, gone, row, col, succ in reversed(undo):
                    self.parent[gone] = gone
                    self.size[keep] -= self.size[gone]
                    conflict[keep, :] = row
                    conflict[:, keep] = col
                    self.succ[keep] = succ
                return None
            if self.size[rx] < self.size[ry]:
                rx, ry = ry, rx
            undo.append((rx, ry, conflict[rx, :].copy(), conflict[:, rx].copy(), self.succ[rx]))
            self.parent[ry] = rx
            self.size[rx] += self.size[ry]
            conflict[rx, :] |= conflict[ry, :]
            conflict[:, rx] |= conflict[:, ry]
            merged = dict(self.succ[rx])
            for sym, t in self.succ[ry].items():
                other = merged.get(sym)
                if other is None:
                    merged[sym] = t
                else:
                    pending.append((other, t))
            self.succ[rx] = merged
        return [(keep, gone) for keep, gone, *_ in undo]


def _greedy_partition(
    f: QuestionFilter, inc: NDArray[np.bool_], order: Sequence[int]
) -> list[int]:
    """One greedy pass: each state in ``order`` joins the first earlier class it can merge with."""
    merger = _Merger(f, inc)
    m = f.n_states
    # Roots of the classes already placed, and for each the earliest position of a placed member
    # (so that candidates are tried "earliest class first").
    placed = np.zeros(m, dtype=bool)
    position = np.empty(m, dtype=np.intp)
    position[np.asarray(order, dtype=np.intp)] = np.arange(m)
    for q in order:
        if merger.find(q) != q:
            # Swallowed by an earlier forced merge; its class is handled through its root.
            continue
        candidates = np.nonzero(placed & ~merger.conflict[q])[0]
        candidates = candidates[np.argsort(position[candidates], kind="stable")]
        unions: list[tuple[int, int]] | None = None
        for p in candidates:
            unions = merger.try_merge(int(p), q)
            if unions is not None:
                break
        if unions is None:
            placed[q] = True
            continue
        for keep, gone in unions:
            if placed[gone]:
                placed[gone] = False
                if placed[keep]:
                    position[keep] = min(position[keep], position[gone])
                else:
                    placed[keep] = True
                    position[keep] = position[gone]
        placed[merger.find(q)] = True
    return [merger.find(s) for s in range(m)]


def _partition_machine(f: QuestionFilter, block: Sequence[int]) -> QuestionFilter:
    """The quotient of ``f`` by a closed partition (``block[s]`` any class id)."""
    ids: dict[int, int] = {}
    for s in range(f.n_states):
        ids.setdefault(block[s], len(ids))
    outputs: list[Hashable] = [None] * len(ids)
    filled = [False] * len(ids)
    transitions: dict[tuple[int, Symbol], int] = {}
    for s in range(f.n_states):
        c = ids[block[s]]
        if not filled[c]:
            outputs[c] = f.outputs[s]
            filled[c] = True
        for y, t in f.successors(s).items():
            transitions[(c, y)] = ids[block[t]]
    return QuestionFilter(
        initial=ids[block[f.initial]],
        alphabet=f.alphabet,
        transitions=transitions,
        outputs=tuple(outputs),
    )


def _heuristic(
    f: QuestionFilter, inc: NDArray[np.bool_], deadline: float | None
) -> QuestionFilter:
    """Best greedy partition over a few state orders (the first one always runs to the end)."""
    m = f.n_states
    degree = inc.sum(axis=1)
    orders: list[Sequence[int]] = [
        range(m),  # breadth-first from the initial state: f is numbered that way
        [int(s) for s in np.argsort(-degree, kind="stable")],  # most constrained first
        range(m - 1, -1, -1),
    ]
    best: QuestionFilter | None = None
    for order in orders:
        if best is not None and deadline is not None and time.monotonic() > deadline:
            break
        candidate = _partition_machine(f, _greedy_partition(f, inc, order))
        if best is None or candidate.n_states < best.n_states:
            best = candidate
    assert best is not None
    return best


# -- exact (SAT) ---------------------------------------------------------------------------------


class _Timeout(Exception):
    pass


class _CoverSolver:
    """Incremental SAT search for closed covers with at most ``k`` classes, any ``k <= capacity``.

    One encoding with ``capacity`` classes serves every ``k``: class ``c`` may hold states only if
    its enable literal ``e[c]`` is true, and a call for ``k`` assumes the classes ``k ..`` are
    disabled. The solver then keeps what it learnt from one ``k`` to the next.

    Variables: ``x[s, c]`` (state ``s`` in class ``c``) and ``t[c, y, d]`` (class ``c`` goes to
    class ``d`` on ``y``). Clauses: each state in some class; incompatible states never together;
    ``t[c, y, d] ∧ x[s, c] → x[δ(s, y), d]``; some ``t[c, y, ·]`` for each ``(c, y)``. The clique
    members are pinned to classes ``0, 1, …`` (they are pairwise incompatible), which removes
    symmetric solutions and, since a state incompatible with the member of a class can never
    join it, removes many variables before the solver starts.
    """

    def __init__(
        self,
        f: QuestionFilter,
        inc: NDArray[np.bool_],
        capacity: int,
        clique: Sequence[int],
        *,
        partition: bool,
        deadline: float | None,
    ) -> None:
        from pysat.solvers import Solver

        self.f = f
        self.capacity = capacity
        self.pinned = len(clique)
        m = f.n_states
        symbols = f.alphabet
        sym_index = {y: i for i, y in enumerate(symbols)}
        pinned = list(clique)
        allowed: list[list[int]] = []
        for s in range(m):
            allowed.append(
                [c for c in range(len(pinned)) if not inc[s, pinned[c]]]
                + list(range(len(pinned), capacity))
            )
        next_var = 1
        xvar: dict[tuple[int, int], int] = {}
        for s in range(m):
            for c in allowed[s]:
                xvar[(s, c)] = next_var
                next_var += 1
        self.enable = {c: next_var + i for i, c in enumerate(range(len(pinned), capacity))}
        next_var += len(self.enable)
        tbase = next_var
        n_sym = len(symbols)

        def t(c: int, yi: int, d: int) -> int:
            return tbase + (c * n_sym + yi) * capacity + d

        clauses: list[list[int]] = []

        def check_time() -> None:
            # Building a big encoding takes seconds; honour the deadline while doing it.
            if deadline is not None and time.monotonic() >= deadline:
                raise _Timeout

        for s in range(m):
            clauses.append([xvar[(s, c)] for c in allowed[s]])
            for c in allowed[s]:
                e = self.enable.get(c)
                if e is not None:
                    clauses.append([-xvar[(s, c)], e])
            if partition:
                cs = allowed[s]
                for i, c in enumerate(cs):
                    for d in cs[i + 1 :]:
                        clauses.append([-xvar[(s, c)], -xvar[(s, d)]])
        for i, q in enumerate(pinned):
            clauses.append([xvar[(q, i)]])
        members: list[list[int]] = [[] for _ in range(capacity)]
        for s in range(m):
            for c in allowed[s]:
                members[c].append(s)
        for c in range(capacity):
            ms = np.asarray(members[c], dtype=np.intp)
            if len(ms) < 2:
                continue
            sub = np.triu(inc[np.ix_(ms, ms)], 1)
            rows, cols = np.nonzero(sub)
            for i, j in zip(ms[rows].tolist(), ms[cols].tolist(), strict=True):
                clauses.append([-xvar[(i, c)], -xvar[(j, c)]])
            check_time()
        for c in range(capacity):
            for yi in range(n_sym):
                clauses.append([t(c, yi, d) for d in range(capacity)])
        for count, ((s, y), s2) in enumerate(f.transitions.items()):
            yi = sym_index[y]
            for c in allowed[s]:
                xs = -xvar[(s, c)]
                for d in range(capacity):
                    x2 = xvar.get((s2, d))
                    if x2 is None:
                        clauses.append([-t(c, yi, d), xs])
                    else:
                        clauses.append([-t(c, yi, d), xs, x2])
            if count % 64 == 63:
                check_time()
        check_time()
        self.xvar = xvar
        self.t = t
        self.n_clauses = len(clauses)
        self.solver = Solver(name=_SOLVER, bootstrap_with=clauses)

    def close(self) -> None:
        self.solver.delete()

    def solve(self, k: int, deadline: float | None) -> QuestionFilter | None:
        """A machine with at most ``k`` states from a closed cover, or ``None`` if there is none.

        Raises :class:`_Timeout` when the deadline passes first.
        """
        assumptions = [-e for c, e in self.enable.items() if c >= k]
        if deadline is not None and time.monotonic() >= deadline:
            raise _Timeout
        # A timer of the previous call may have fired just after that call returned.
        self.solver.clear_interrupt()
        timer = None
        if deadline is not None:
            timer = threading.Timer(max(0.0, deadline - time.monotonic()), self.solver.interrupt)
            timer.daemon = True
            timer.start()
        try:
            status = self.solver.solve_limited(assumptions=assumptions, expect_interrupt=True)
        finally:
            if timer is not None:
                timer.cancel()
                timer.join()  # never let it interrupt a solver that close() has deleted
        if status is None:
            raise _Timeout
        if not status:
            return None
        model = self.solver.get_model()
        assert model is not None
        true = {v for v in model if v > 0}
        f = self.f
        k = self.capacity
        members = [
            [s for s in range(f.n_states) if self.xvar.get((s, c), 0) in true] for c in range(k)
        ]
        outputs: list[Hashable] = [f.outputs[ms[0]] if ms else None for ms in members]
        transitions: dict[tuple[int, Symbol], int] = {}
        for c in range(k):
            for yi, y in enumerate(f.alphabet):
                if any(y in f.successors(s) for s in members[c]):
                    transitions[(c, y)] = next(d for d in range(k) if self.t(c, yi, d) in true)
        initial = next(c for c in range(k) if self.xvar.get((f.initial, c), 0) in true)
        return QuestionFilter(
            initial=initial, alphabet=f.alphabet, transitions=transitions, outputs=tuple(outputs)
        )


def _estimate_clauses(f: QuestionFilter, inc: NDArray[np.bool_], k: int) -> int:
    pairs = int(inc.sum()) // 2
    return pairs * k + len(f.transitions) * k * k + f.n_states + k * len(f.alphabet)


def _exact_search(
    quotient: QuestionFilter,
    inc: NDArray[np.bool_],
    clique: Sequence[int],
    best: QuestionFilter,
    lower: int,
    deadline: float | None,
) -> tuple[QuestionFilter, int, bool]:
    """Improve ``best`` by SAT; returns (best machine, proven lower bound, proven minimal).

    The search goes *down* from the heuristic's size: each satisfiable call yields a machine,
    often smaller than asked for (classes may stay empty), and the first unsatisfiable one proves
    minimality. Going down rather than up from the lower bound means a time-out still returns
    the best machine found so far, and the solver's learnt clauses carry over between sizes.
    """
    if best.n_states <= lower:
        return best, lower, True
    capacity = best.n_states - 1
    if _estimate_clauses(quotient, inc, capacity) > MAX_CLAUSES:
        return best, lower, False
    cover: _CoverSolver | None = None
    try:
        cover = _CoverSolver(quotient, inc, capacity, clique, partition=False, deadline=deadline)
        k = capacity
        while k >= lower:
            found = cover.solve(k, deadline)
            if found is None:
                return best, k + 1, True
            best, _ = _restrict(quotient, found)
            k = best.n_states - 1
        return best, lower, True
    except _Timeout:
        return best, lower, False
    finally:
        if cover is not None:
            cover.close()


def _prefer_partition(
    quotient: QuestionFilter,
    inc: NDArray[np.bool_],
    clique: Sequence[int],
    best: QuestionFilter,
    deadline: float | None,
) -> QuestionFilter:
    """A partition-based machine of the same size as ``best``, if one exists in time."""
    related = _relation(quotient, best)
    if related is None or all(len(cs) == 1 for cs in related.values()):
        return best
    k = best.n_states
    part: _CoverSolver | None = None
    try:
        part = _CoverSolver(quotient, inc, k, clique, partition=True, deadline=deadline)
        found = part.solve(k, deadline)
    except _Timeout:
        found = None
    finally:
        if part is not None:
            part.close()
    if found is None:
        return best
    machine, _ = _restrict(quotient, found)
    return machine if machine.n_states <= k else best


# -- relation and verification -------------------------------------------------------------------


def _relation(original: QuestionFilter, machine: QuestionFilter) -> dict[int, set[int]] | None:
    """Pairs (original state, machine state) reachable together on words the original accepts."""
    start = (original.initial, machine.initial)
    seen = {start}
    queue = deque([start])
    related: dict[int, set[int]] = {}
    while queue:
        s, c = queue.popleft()
        related.setdefault(s, set()).add(c)
        mc = machine.successors(c)
        for y, s2 in original.successors(s).items():
            c2 = mc.get(y)
            if c2 is None:
                return None
            pair = (s2, c2)
            if pair not in seen:
                seen.add(pair)
                queue.append(pair)
    return related


def _restrict(
    original: QuestionFilter, machine: QuestionFilter
) -> tuple[QuestionFilter, dict[int, set[int]]]:
    """Keep only what words accepted by the original use, renumbered breadth-first.

    A machine state keeps a transition on ``y`` only if some original state related to it has
    one, and only machine states related to some original state survive. Labels come from the
    original: the label of the lowest related original state, with the number of others.
    """
    related = _relation(original, machine)
    if related is None:
        raise ReductionError("internal error: candidate machine misses a transition")
    members: dict[int, list[int]] = {}
    for s, cs in related.items():
        for c in cs:
            members.setdefault(c, []).append(s)
    transitions: dict[tuple[int, Symbol], int] = {}
    for c, ss in members.items():
        for s in ss:
            for y in original.successors(s):
                transitions[(c, y)] = machine.successors(c)[y]
    outputs = list(machine.outputs)
    for c, ss in members.items():
        outputs[c] = original.outputs[min(ss)]
    labels = None
    if original.state_labels is not None:
        labels_list = ["" for _ in range(machine.n_states)]
        for c, ss in members.items():
            first = original.label(min(ss))
            labels_list[c] = first if len(ss) == 1 else f"{first} (+{len(ss) - 1})"
        labels = tuple(labels_list)
    pruned = QuestionFilter(
        initial=machine.initial,
        alphabet=machine.alphabet,
        transitions=transitions,
        outputs=tuple(outputs),
        state_labels=labels,
    )
    order = pruned.reachable_states()
    new = {old: i for i, old in enumerate(order)}
    result = pruned.renumbered(order)
    return result, {s: {new[c] for c in cs} for s, cs in related.items()}


def _normalise_mapping(
    mapping: Mapping[int, int | Iterable[int] | None] | Sequence[int | Iterable[int] | None],
) -> dict[int, frozenset[int]]:
    items = list(mapping.items()) if isinstance(mapping, Mapping) else list(enumerate(mapping))
    out: dict[int, frozenset[int]] = {}
    for s, value in items:
        if value is None:
            continue
        if isinstance(value, int):
            out[int(s)] = frozenset({value})
        else:
            out[int(s)] = frozenset(int(v) for v in value)
    return out


def verify_reduction(
    original: QuestionFilter,
    reduced: QuestionFilter,
    mapping: Mapping[int, int | Iterable[int] | None]
    | Sequence[int | Iterable[int] | None]
    | None = None,
    *,
    max_length: int | None = None,
) -> None:
    """Check that ``reduced`` reproduces ``original`` on every word the original accepts.

    Two independent checks:

    1. *Structural*: ``mapping`` must be a simulation. It gives, for each reachable original
       state, the reduced state (an ``int``) or the set of reduced states (an iterable, for
       overlapping covers) that stand for it. The initial states must correspond; corresponding
       states must have equal outputs; and for every transition ``s -y-> s'`` and every ``c``
       standing for ``s``, ``reduced`` must have ``c -y-> c'`` with ``c'`` standing for ``s'``.
    2. *Behavioural*: a breadth-first search over pairs (original state, reduced state), which
       covers every word accepted by the original (of length at most ``max_length``; all lengths
       when ``None``, which is a complete proof) without enumerating the words.

    Parameters
    ----------
    original, reduced
        The filter and its claimed reduction.
    mapping
        A sequence indexed by original state, or a mapping keyed by it; ``None`` entries (for
        unreachable states) are ignored. ``None``: skip check 1.
    max_length
        Bound on the word length for check 2.

    Raises
    ------
    ReductionError
        Saying what failed, with a shortest failing word when there is one.

    Examples
    --------
    >>> from beamfilter.filters.automaton import QuestionFilter
    >>> f = QuestionFilter(initial=0, alphabet=("a", "b"),
    ...                    transitions={(0, "a"): 1, (1, "b"): 0}, outputs=("x", "x"))
    >>> g = QuestionFilter(initial=0, alphabet=("a", "b"),
    ...                    transitions={(0, "a"): 0, (0, "b"): 0}, outputs=("x",))
    >>> verify_reduction(f, g, [0, 0])
    >>> try:
    ...     verify_reduction(f, g, [0, 1])
    ... except ReductionError as exc:
    ...     print(exc.problem)
    original state 1 maps to reduced state 1, out of range 0..0
    """
    if mapping is not None:
        _check_simulation(original, reduced, _normalise_mapping(mapping))
    _check_behaviour(original, reduced, max_length)


def _check_simulation(
    original: QuestionFilter, reduced: QuestionFilter, rel: Mapping[int, frozenset[int]]
) -> None:
    n_red = reduced.n_states
    for s in original.reachable_states():
        cs = rel.get(s)
        if not cs:
            raise ReductionError(f"reachable original state {s} is not mapped")
        for c in sorted(cs):
            if not 0 <= c < n_red:
                raise ReductionError(
                    f"original state {s} maps to reduced state {c}, "
                    f"out of range 0..{n_red - 1}"
                )
    if reduced.initial not in rel[original.initial]:
        raise ReductionError(
            f"the reduced initial state {reduced.initial} does not stand for the original "
            f"initial state {original.initial} (mapped to {sorted(rel[original.initial])})"
        )
    reachable = original.reachable_states()
    for s in reachable:
        for c in sorted(rel[s]):
            if original.outputs[s] != reduced.outputs[c]:
                raise ReductionError(
                    f"original state {s} (output {original.outputs[s]!r}) maps to reduced state "
                    f"{c} (output {reduced.outputs[c]!r})"
                )
    for s in reachable:
        for c in sorted(rel[s]):
            rc = reduced.successors(c)
            for y, s2 in original.successors(s).items():
                c2 = rc.get(y)
                if c2 is None:
                    raise ReductionError(
                        f"original state {s} -{y}-> {s2}, but reduced state {c} (standing for "
                        f"{s}) has no {y!r} transition"
                    )
                if c2 not in rel[s2]:
                    raise ReductionError(
                        f"original state {s} -{y}-> {s2} and reduced state {c} -{y}-> {c2}, but "
                        f"reduced state {c2} does not stand for original state {s2} (which maps "
                        f"to {sorted(rel[s2])})"
                    )



def _check_behaviour(
    original: QuestionFilter, reduced: QuestionFilter, max_length: int | None
) -> None:
    # Deliberately ignores the mapping, so that a wrong mapping cannot hide a wrong machine.
    start = (original.initial, reduced.initial)
    parent: dict[StatePair, tuple[StatePair, Symbol] | None] = {start: None}
    frontier = [start]
    depth = 0

    while frontier:
        next_frontier: list[tuple[int, int]] = []
        for pair in frontier:
            s, c = pair
            if original.outputs[s] != reduced.outputs[c]:
                raise ReductionError(
                    f"outputs differ: original {original.outputs[s]!r}, reduced "
                    f"{reduced.outputs[c]!r}",
                    traced_word(parent, pair),
                )
            if max_length is not None and depth >= max_length:
                continue
            rc = reduced.successors(c)
            for y, s2 in original.successors(s).items():
                c2 = rc.get(y)
                if c2 is None:
                    raise ReductionError(
                        f"the reduced filter rejects an observation {y!r} the original accepts",
                        (*traced_word(parent, pair), y),
                    )
                nxt = (s2, c2)
                if nxt not in parent:
                    parent[nxt] = (pair, y)
                    next_frontier.append(nxt)
        frontier = next_frontier
        depth += 1


# -- reduce_filter -------------------------------------------------------------------------------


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
    ``f``, with any outputs on them (SPEC §7).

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
        raise ValueError(f"unknown method {method!r}; use 'auto', 'exact' or 'heuristic'")
    if time_limit is not None and time_limit < 0:
        raise ValueError(f"time_limit must be non-negative, got {time_limit!r}")
    deadline = time.monotonic() + time_limit if time_limit is not None else None

    # Nerode-equivalent states are compatible with exactly the same states, so working on the
    # Hopcroft quotient changes no answer and shrinks every later step.
    hop = hopcroft_minimize(f)
    quotient = hop.without_dead().reachable()
    inc = incompatibility_matrix(quotient)
    clique = _greedy_clique(inc)
    lower = max(len(clique), 1)

    best = _heuristic(quotient, inc, deadline)
    minimal = best.n_states <= lower
    used: Literal["exact", "heuristic"] = "heuristic"

    want_exact = method == "exact" or (
        method == "auto" and quotient.n_states <= AUTO_EXACT_MAX_STATES
    )
    if want_exact and not minimal:
        best, lower, minimal = _exact_search(quotient, inc, clique, best, lower, deadline)
        if minimal:
            best = _prefer_partition(quotient, inc, clique, best, deadline)
    if method != "heuristic" and minimal:
        used = "exact"

    machine, related = _restrict(f, best)
    relation = tuple(frozenset(related.get(s, ())) for s in range(f.n_states))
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
