"""Exact reduction: a SAT solver looks for a closed cover by ``k`` classes.

Variables ``x[s, c]`` (state ``s`` in class ``c``) and ``t[c, y, d]`` (class ``c`` goes to class
``d`` on input ``y``). Clauses: every state in some class; incompatible states never in one
class; ``t[c, y, d] ∧ x[s, c] → x[δ(s, y), d]``; some ``t[c, y, ·]`` for each ``(c, y)`` that a
member of ``c`` can need. This is the encoding of Abel & Reineke's MeMin (ICCAD 2015), with the
same "partial solution": a large clique of pairwise incompatible states is pinned to classes
``0, 1, …``, which removes symmetric solutions and, since a state incompatible with the pinned
member of a class can never join it, many variables before the solver starts.

What differs: an incremental solver serves a range of ``k`` (the clauses that depend on ``k``
carry an activation literal, and the classes from ``k`` on are switched off by assumption), so
what it learns for one ``k`` carries over to the next; the classes beyond the pinned ones are
ordered by their smallest member, which removes their symmetry; and the clauses are built as
numpy arrays, a whole input at a time, because building them one by one in Python costs more
than solving on most machines of the benchmark.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from beamfilter.filters.reduction.compatibility import Spec
from beamfilter.filters.reduction.cover import Cover, shrink

__all__ = ["MAX_CLAUSES", "CoverSolver", "Timeout", "exact_search"]

MAX_CLAUSES: Final = 6_000_000
"""Encodings estimated larger than this are not built (memory and build time, not solving)."""

_SOLVER: Final = "glucose4"  # supports conflict budgets, which the time limit relies on

_BUDGET: Final = 5_000
"""Conflicts per solver call between two looks at the clock."""


def _fast_adder(solver: Any) -> Callable[[list[int]], object]:
    """Glucose's own clause adder, without python-sat's per-clause wrapper when it is there.

    Adding clauses one by one through the wrapper costs about as much as building them; the
    module-level function it calls takes the same arguments. Falls back to ``add_clause``.
    """
    handle = getattr(getattr(solver, "solver", None), "glucose", None)
    try:
        import pysolvers  # type: ignore[import-not-found]  # python-sat's C extension

        raw = pysolvers.glucose41_add_cl
    except (ImportError, AttributeError):
        return solver.add_clause
    if handle is None:
        return solver.add_clause
    return lambda clause: raw(handle, clause)


class Timeout(Exception):
    """The deadline passed before the search finished."""


def _check_time(deadline: float | None) -> None:
    # Building a big encoding takes seconds; honour the deadline while doing it.
    if deadline is not None and time.monotonic() >= deadline:
        raise Timeout


class CoverSolver:
    """Incremental SAT search for closed covers with ``k`` classes, any ``k <= capacity``.

    The whole encoding for ``capacity`` classes is built at once, as numpy arrays. The clauses
    that depend on ``k`` (every state in one of the first ``k`` classes; for each class and
    input, some successor class among the first ``k``) are added when ``k`` is first asked for
    and carry an *activation literal* of that ``k``, so that they hold only when it is assumed;
    classes from ``k`` on are switched off by assuming their enable literals false. Unpinned
    classes are ordered by their smallest member, which removes their symmetry.

    Parameters
    ----------
    spec
        The machine.
    clique
        Pairwise incompatible states, pinned to classes ``0, 1, …``.
    capacity
        The most classes any call may ask for (at least ``len(clique)``).
    deadline
        ``time.monotonic()`` value after which building and solving give up with
        :class:`Timeout`.
    """

    def __init__(self, spec: Spec, clique: Sequence[int], capacity: int, *,
                 deadline: float | None) -> None:
        from pysat.solvers import Solver

        self.spec = spec
        self.deadline = deadline
        self.capacity = cap = max(capacity, len(clique))
        self.pinned = p = len(clique)
        self.solver = Solver(name=_SOLVER)
        self.n_vars = 0
        self.n_clauses = 0
        self._add_clause = _fast_adder(self.solver)
        m = spec.n_states
        pinned = np.asarray(clique, dtype=np.intp)
        allowed = np.ones((m, cap), dtype=bool)
        allowed[:, :p] = ~spec.inc[:, pinned]
        x = np.zeros((m, cap), dtype=np.int64)
        x[allowed] = self._new(int(allowed.sum()))
        self.x = x
        blocks: list[NDArray[np.int64]] = [x[pinned, np.arange(p)][:, None]]
        # incompatible states never in one class
        ii, jj = np.nonzero(np.triu(spec.inc, 1))
        pair, cls = np.nonzero(allowed[ii] & allowed[jj])
        blocks.append(np.stack([-x[ii[pair], cls], -x[jj[pair], cls]], axis=1))
        # unpinned classes: enabled to hold states, and ordered by their smallest member
        self.enable = self._new(cap - p)
        s_idx, c_idx = np.nonzero(allowed[:, p:])
        blocks.append(np.stack([-x[s_idx, p + c_idx], self.enable[c_idx]], axis=1))
        if cap - p > 1:
            prefix = self._new(m * (cap - p)).reshape(m, cap - p)  # some state <= s in class
            xu = x[:, p:]
            blocks.append(np.stack([-xu.ravel(), prefix.ravel()], axis=1))
            blocks.append(np.stack([-prefix[:-1].ravel(), prefix[1:].ravel()], axis=1))
            blocks.append(np.stack([-prefix[1:].ravel(), prefix[:-1].ravel(),
                                    xu[1:].ravel()], axis=1))
            blocks.append(np.stack([-prefix[0], xu[0]], axis=1))
            blocks.append(np.stack([-xu[:, 1:].ravel(), prefix[:, :-1].ravel()], axis=1))
        # closure, t[c, y, d] ∧ x[s, c] → x[δ(s, y), d], with t only where some member of c
        # can move to d
        self.t: list[NDArray[np.int64]] = []  # per input, (cap, cap); 0 where no variable
        self._members: list[tuple[NDArray[np.intp], NDArray[np.intp]]] = []
        for row in spec.delta:
            src = np.nonzero(row >= 0)[0]
            a_src = allowed[src].astype(np.int32)
            a_dst = allowed[row[src]].astype(np.int32)
            reach = (a_src.T @ a_dst) > 0
            tv = np.zeros((cap, cap), dtype=np.int64)
            tv[reach] = self._new(int(reach.sum()))
            self.t.append(tv)
            ci, si = np.nonzero(allowed[src].T)  # sorted by class
            self._members.append((src[si], ci))
        for y, tv in enumerate(self.t):
            blocks.extend(self._closure(y, np.argwhere(tv != 0)))
        for block in blocks:
            self._add(block.tolist())
        self._activation: dict[int, int] = {}
        self._part: int | None = None
        _check_time(deadline)

    def _new(self, count: int) -> NDArray[np.int64]:
        first = self.n_vars + 1
        self.n_vars += count
        return np.arange(first, first + count, dtype=np.int64)

    def _activate(self, k: int) -> int:
        """The literal under which every state is in, and every class moves to, classes < k."""
        a = self._activation.get(k)
        if a is not None:
            return a
        a = self._activation[k] = int(self._new(1)[0])
        clauses: list[list[int]] = []
        xs = self.x[:, :k]
        for row in xs:
            clauses.append([-a, *row[row != 0].tolist()])
        for tv, (ms, cs) in zip(self.t, self._members, strict=True):
            for c in range(k):
                targets = tv[c, :k]
                targets = targets[targets != 0]
                if len(targets):
                    clauses.append([-a, *targets.tolist()])
                else:
                    clauses.extend([-a, -int(v)] for v in self.x[ms[cs == c], c].tolist())
        self._add(clauses)
        return a

    def _partition_literal(self) -> int:
        """A literal that, assumed, keeps every state in one class (made on first use).

        A sequential chain per state, "in some class so far", over all classes; its clauses
        carry the literal's negation, so without the assumption they are void.
        """
        if self._part is not None:
            return self._part
        p = self._part = int(self._new(1)[0])
        x = self.x
        m, cap = x.shape
        used = self._new(m * cap).reshape(m, cap)
        allowed = x != 0
        blocks = [np.stack([-x[allowed], used[allowed]], axis=1),
                  np.stack([-used[:, :-1].ravel(), used[:, 1:].ravel()], axis=1)]
        later = allowed[:, 1:]
        blocks.append(np.stack([np.full(int(later.sum()), -p), -used[:, :-1][later],
                                -x[:, 1:][later]], axis=1))
        for block in blocks:
            self._add(block.tolist())
        return p

    def close(self) -> None:
        """Free the solver."""
        self.solver.delete()

    def _add(self, clauses: list[list[int]]) -> None:
        add = self._add_clause
        for i, clause in enumerate(clauses):
            add(clause)
            if i % 65536 == 65535:
                _check_time(self.deadline)  # a big encoding takes seconds to add
        self.n_clauses += len(clauses)

    def _run(self, assumptions: list[int]) -> bool | None:
        """Solve in slices of :data:`_BUDGET` conflicts, checking the clock between slices.

        Slices rather than a timer thread that interrupts the solver: starting and joining a
        thread per search costs more than the whole search on small machines.
        """
        while True:
            _check_time(self.deadline)
            self.solver.conf_budget(_BUDGET)
            status = self.solver.solve_limited(assumptions=assumptions)
            if status is not None:
                return bool(status)

    def solve(self, k: int, *, partition: bool = False) -> Cover | None:
        """A cover with at most ``k`` classes, or ``None`` if there is none.

        ``partition``: no state in two classes. Raises :class:`Timeout` when the deadline passes
        first.
        """
        assumptions = [self._activate(k)]
        assumptions += (-self.enable[max(0, k - self.pinned):]).tolist()
        if partition:
            assumptions.append(self._partition_literal())
        if not self._run(assumptions):
            return None
        model = self.solver.get_model()
        assert model is not None
        value = np.zeros(self.n_vars + 1, dtype=bool)
        pos = np.asarray(model, dtype=np.int64)
        value[pos[pos > 0]] = True
        xs = self.x[:, :k]
        inside = value[xs] & (xs != 0)
        succ = np.full((k, self.spec.n_symbols), -1, dtype=np.intp)
        for y, tv in enumerate(self.t):
            chosen = value[tv[:k, :k]] & (tv[:k, :k] != 0)
            has = chosen.any(axis=1)
            succ[has, y] = np.argmax(chosen[has], axis=1)
        members = tuple(tuple(np.nonzero(inside[:, c])[0].tolist()) for c in range(k))
        initial = int(np.nonzero(inside[self.spec.initial])[0][0])
        return Cover(members, succ, initial)

    def _closure(self, y: int, pairs: NDArray[np.intp]) -> list[NDArray[np.int64]]:
        """The closure clauses of input ``y`` for the ``(c, d)`` rows of ``pairs``."""
        if not len(pairs):
            return []
        x, row = self.x, self.spec.delta[y]
        ms, cs = self._members[y]
        # every member s of c, against every d of c among the pairs
        order = np.argsort(pairs[:, 0], kind="stable")
        pairs = pairs[order]
        start = np.searchsorted(cs, pairs[:, 0], side="left")
        stop = np.searchsorted(cs, pairs[:, 0], side="right")
        counts = stop - start
        rep = np.repeat(np.arange(len(pairs)), counts)
        offsets = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        member = start[rep] + offsets
        s, c, d = ms[member], pairs[rep, 0], pairs[rep, 1]
        tv = self.t[y][c, d]
        target = x[row[s], d]
        ok = target != 0
        lits = np.stack([-tv, -x[s, c], target], axis=1)
        return [lits[ok], lits[~ok][:, :2]]


def estimate_clauses(spec: Spec, k: int) -> int:
    """An upper bound on the clauses of a :class:`CoverSolver` with capacity ``k``."""
    pairs = int(spec.inc.sum()) // 2
    transitions = int((spec.delta >= 0).sum())
    return pairs * k + transitions * k * k + spec.n_states + k * spec.n_symbols


UPWARD_SHARE: Final = 0.75
"""Of a limited time, the share the upward search gets before the downward improvement."""


def exact_search(
    spec: Spec,
    clique: Sequence[int],
    best: Cover,
    lower: int,
    deadline: float | None,
) -> tuple[Cover, int, bool]:
    """Improve ``best`` by SAT; returns (best cover, proven lower bound, proven minimal).

    The search goes *up* from the clique, as MeMin's does, but with incremental solvers that
    serve several sizes each: each unsatisfiable size raises the proven lower bound, and the
    first satisfiable one is the minimum. Reaching the size of ``best`` proves ``best`` minimal
    without another call. With a time limit, the upward search gets :data:`UPWARD_SHARE` of it;
    if that runs out, the rest goes *down* from ``best`` (satisfiable calls well above the
    minimum are quick), so that a time-out still returns a better machine than the heuristic's,
    with the lower bound proven on the way up.
    """
    if best.n_classes <= lower:
        return best, lower, True
    if estimate_clauses(spec, best.n_classes) > MAX_CLAUSES:
        return best, lower, False
    upward_deadline = None
    if deadline is not None:
        now = time.monotonic()
        upward_deadline = now + UPWARD_SHARE * max(0.0, deadline - now)
    solver: CoverSolver | None = None
    try:
        k = lower
        while k < best.n_classes:
            # Encodings grow with the square of their capacity and the minimum is usually near
            # the clique, so capacity grows in steps: a new solver when one is used up.
            step = max(2, k // 16)
            if solver is not None:
                solver.close()
            solver = CoverSolver(spec, clique, min(best.n_classes - 1, k + step),
                                 deadline=upward_deadline)
            while k <= solver.capacity:
                found = solver.solve(k)
                if found is None:
                    lower = k = k + 1
                    continue
                return _prefer_partition(solver, spec, found, k), k, True
        return best, best.n_classes, True
    except Timeout:
        pass
    finally:
        if solver is not None:
            solver.close()
    best, proven = _downward(spec, clique, best, lower, deadline)
    return best, best.n_classes if proven else lower, proven


def _prefer_partition(solver: CoverSolver, spec: Spec, found: Cover, k: int) -> Cover:
    """``found`` shrunk, or a partition of the same size when it overlaps and one is found."""
    shrunk = shrink(spec, found)[0]
    if shrunk.is_partition:
        return shrunk
    try:
        part = solver.solve(k, partition=True)
    except Timeout:
        part = None
    return shrink(spec, part)[0] if part is not None else shrunk


def _downward(spec: Spec, clique: Sequence[int], best: Cover, lower: int,
              deadline: float | None) -> tuple[Cover, bool]:
    """Smaller covers than ``best`` until the deadline; and whether the last is proven minimal.

    An unsatisfiable call one below the best size proves it minimal, as does reaching ``lower``.
    """
    solver: CoverSolver | None = None
    try:
        solver = CoverSolver(spec, clique, best.n_classes - 1, deadline=deadline)
        while best.n_classes > lower:
            found = solver.solve(best.n_classes - 1)
            if found is None:
                return best, True
            best = shrink(spec, found)[0]
        return best, True
    except Timeout:
        return best, False
    finally:
        if solver is not None:
            solver.close()
