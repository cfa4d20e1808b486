"""Exact reduction: a SAT solver looks for a closed cover by ``k`` classes.

Variables ``x[s, c]`` (state ``s`` in class ``c``) and ``t[c, y, d]`` (class ``c`` goes to class
``d`` on input ``y``). Clauses: every state in some class; incompatible states never in one
class; ``t[c, y, d] ∧ x[s, c] → x[δ(s, y), d]``; some ``t[c, y, ·]`` for each ``(c, y)`` that a
member of ``c`` can need. This is the encoding of Abel & Reineke's MeMin (ICCAD 2015), with the
same "partial solution": a large clique of pairwise incompatible states is pinned to classes
``0, 1, …``, which removes symmetric solutions and, since a state incompatible with the pinned
member of a class can never join it, many variables before the solver starts.

What differs: one incremental solver serves every ``k`` (classes beyond the pinned ones carry an
enable literal, and a call for ``k`` assumes the classes ``k ..`` disabled), so what the solver
learns for one ``k`` carries over to the next; the classes beyond the pinned ones are used in
order (``e[c] → e[c - 1]``), which removes their symmetry; and the clauses are built as numpy
arrays, a whole class or transition at a time, because building them one by one in Python costs
more than solving on the machines of the benchmark.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Final

import numpy as np
from numpy.typing import NDArray

from beamfilter.filters.reduction.compatibility import Spec
from beamfilter.filters.reduction.cover import Cover, shrink

__all__ = ["MAX_CLAUSES", "CoverSolver", "Timeout", "exact_search"]

MAX_CLAUSES: Final = 6_000_000
"""Encodings estimated larger than this are not built (memory and build time, not solving)."""

_SOLVER: Final = "glucose4"  # supports interrupt(), which the time limit relies on


class Timeout(Exception):
    """The deadline passed before the search finished."""


def _check_time(deadline: float | None) -> None:
    # Building a big encoding takes seconds; honour the deadline while doing it.
    if deadline is not None and time.monotonic() >= deadline:
        raise Timeout


class CoverSolver:
    """Incremental SAT search for a closed cover, one class added at a time.

    It starts with the pinned classes of ``clique`` (so the first :meth:`solve` asks for
    ``len(clique)`` classes) and :meth:`add_class` adds one more, with only the clauses that
    mention it: every clause that would have to grow with the number of classes (every state in
    some class; some successor class for each class and input) carries the *activation literal*
    of its size and holds only when that size is assumed, so older ones fall away by themselves.
    Unpinned classes are ordered by their smallest member, which removes their symmetry.

    Parameters
    ----------
    spec
        The machine.
    clique
        Pairwise incompatible states, pinned to classes ``0, 1, …``.
    deadline
        ``time.monotonic()`` value after which building gives up with :class:`Timeout`.
    """

    def __init__(
        self, spec: Spec, clique: Sequence[int], *, deadline: float | None,
        solver: str = _SOLVER,
    ) -> None:
        from pysat.solvers import Solver

        self.spec = spec
        self.solver = Solver(name=solver)
        self.n_vars = 0
        self.n_clauses = 0
        self.pinned = len(clique)
        self._pairs = np.nonzero(np.triu(spec.inc, 1))
        self._succ = [(np.nonzero(row >= 0)[0], row) for row in spec.delta]
        self.allowed: list[NDArray[np.bool_]] = []
        self.x: list[NDArray[np.int64]] = []
        self.t: dict[tuple[int, int], list[tuple[int, int]]] = {}
        self._prefix: NDArray[np.int64] | None = None  # of the last unpinned class
        self._used: NDArray[np.int64] | None = None  # "in some class so far", per state
        self.partition_literal = int(self._new(1)[0])
        self.activation = 0
        for q in clique:
            self._add(~spec.inc[:, q], deadline)
            self._clauses(np.array([[self.x[-1][q]]]))
        self._activate()

    @property
    def n_classes(self) -> int:
        """Classes so far: the size the next :meth:`solve` asks for."""
        return len(self.x)

    def _new(self, count: int) -> NDArray[np.int64]:
        first = self.n_vars + 1
        self.n_vars += count
        return np.arange(first, first + count, dtype=np.int64)

    def _clauses(self, lits: NDArray[np.int64]) -> None:
        if len(lits):
            self.solver.append_formula(lits.tolist())
            self.n_clauses += len(lits)

    def _add(self, allowed: NDArray[np.bool_], deadline: float | None) -> None:
        spec, k = self.spec, len(self.x)
        m = spec.n_states
        x = np.zeros(m, dtype=np.int64)
        x[allowed] = self._new(int(allowed.sum()))
        self.allowed.append(allowed)
        self.x.append(x)
        ii, jj = self._pairs
        both = allowed[ii] & allowed[jj]
        self._clauses(np.stack([-x[ii[both]], -x[jj[both]]], axis=1))
        # at most one class per state, when the partition literal is assumed (sequential chain)
        used_before = self._used
        used = self._new(m)
        rows = [np.stack([-x[allowed], used[allowed]], axis=1)]
        if used_before is not None:
            rows.append(np.stack([-used_before, used], axis=1))
            rows.append(np.stack([np.full(int(allowed.sum()), -self.partition_literal),
                                  -used_before[allowed], -x[allowed]], axis=1))
            self._clauses(rows.pop())
        for r in rows:
            self._clauses(r)
        self._used = used
        _check_time(deadline)
        # closure: the new class as the source (to every class so far) and as the target
        xs = np.stack(self.x, axis=1)  # (states, classes)
        al = np.stack(self.allowed, axis=1)
        for y, (src, row) in enumerate(self._succ):
            here = src[allowed[src]]
            if len(here):
                self._closure_block(np.full(len(here), k), here, xs[row[here]], y,
                                    np.arange(k + 1))
            if k:
                s_idx, c_idx = np.nonzero(al[src, :k])
                sources = src[s_idx]
                self._closure_block(c_idx, sources, xs[row[sources], k:k + 1], y,
                                    np.array([k]))
        # unpinned classes in order of their smallest member
        if k >= self.pinned:
            prefix = self._new(m)  # prefix[s]: some state <= s in class k
            lits = [np.stack([-x[allowed], prefix[allowed]], axis=1),
                    np.stack([-prefix[:-1], prefix[1:]], axis=1)]
            back = np.where(allowed[1:], x[1:], 0)
            lits.append(np.stack([-prefix[1:], prefix[:-1], back], axis=1)[back != 0])
            no_back = np.nonzero(back == 0)[0]
            lits.append(np.stack([-prefix[1:][no_back], prefix[:-1][no_back]], axis=1))
            for lit in lits:
                self._clauses(lit)
            self._clauses(np.array([[-prefix[0], x[0]]] if allowed[0] else [[-prefix[0]]]))
            if self._prefix is not None:
                self._clauses(np.stack([-x[allowed], self._prefix[allowed]], axis=1))
            self._prefix = prefix
        _check_time(deadline)

    def _closure_block(self, c: NDArray[np.intp], s: NDArray[np.intp],
                       target: NDArray[np.int64], y: int, d: NDArray[np.intp]) -> None:
        """``-t[c, y, d] ∨ -x[s, c] ∨ x[δ(s, y), d]`` for the pairs ``(c[i], s[i])``.

        ``target[i, j]`` is the literal of ``x[δ(s[i], y), d[j]]`` (0 when not allowed). A
        ``t`` variable is made only for the ``(c, d)`` some member can actually move to.
        """
        if not len(s):
            return
        k = self.n_classes
        # which (c, d) get a t variable: some member of c has its successor allowed in d
        reach = np.zeros((k, len(d)), dtype=bool)
        np.logical_or.at(reach, c, target != 0)
        cc, dd = np.nonzero(reach)
        if not len(cc):
            return
        tv = np.zeros((k, len(d)), dtype=np.int64)
        tv[cc, dd] = self._new(len(cc))
        for ci, di, v in zip(cc.tolist(), dd.tolist(), tv[cc, dd].tolist(), strict=True):
            self.t.setdefault((ci, y), []).append((int(d[di]), v))
        t_lit = -tv[c]  # (pairs, len(d)); 0 where (c, d) has no t variable
        x_lit = np.broadcast_to(-self.x_of(c, s)[:, None], t_lit.shape)
        keep = t_lit != 0
        ok = keep & (target != 0)
        self._clauses(np.stack([t_lit[ok], x_lit[ok], target[ok]], axis=1))
        binary = keep & (target == 0)
        if binary.any():
            self._clauses(np.stack([t_lit[binary], x_lit[binary]], axis=1))

    def x_of(self, c: NDArray[np.intp], s: NDArray[np.intp]) -> NDArray[np.int64]:
        """The literals ``x[s[i], c[i]]``."""
        return np.stack(self.x, axis=1)[s, c]

    def _activate(self) -> None:
        """The clauses that hold for exactly the current number of classes."""
        a = int(self._new(1)[0])
        self.activation = a
        spec = self.spec
        clauses: list[list[int]] = []
        stacked = np.stack(self.x, axis=1)
        for s in range(spec.n_states):
            row = stacked[s]
            clauses.append([-a, *row[row != 0].tolist()])
        for c, x in enumerate(self.x):
            for y, (src, _) in enumerate(self._succ):
                targets = self.t.get((c, y))
                if targets:
                    clauses.append([-a, *(tv for _, tv in targets)])
                else:
                    here = src[self.allowed[c][src]]
                    clauses.extend([-a, -int(v)] for v in x[here])
        self.solver.append_formula(clauses)
        self.n_clauses += len(clauses)

    def add_class(self, deadline: float | None) -> None:
        """One more (unpinned) class."""
        self._add(np.ones(self.spec.n_states, dtype=bool), deadline)
        self._activate()

    def close(self) -> None:
        """Free the solver."""
        self.solver.delete()

    def solve(self, deadline: float | None, *, partition: bool = False) -> Cover | None:
        """A cover with at most :attr:`n_classes` classes, or ``None`` if there is none.

        ``partition``: also no state in two classes. Raises :class:`Timeout` when the deadline
        passes first.
        """
        assumptions = [self.activation] + ([self.partition_literal] if partition else [])
        _check_time(deadline)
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
            raise Timeout
        if not status:
            return None
        model = self.solver.get_model()
        assert model is not None
        value = np.zeros(self.n_vars + 1, dtype=bool)
        pos = np.asarray(model, dtype=np.int64)
        value[pos[pos > 0]] = True
        k = self.n_classes
        inside = np.stack([value[x] & a for x, a in zip(self.x, self.allowed, strict=True)],
                          axis=1)
        members = tuple(tuple(np.nonzero(inside[:, c])[0].tolist()) for c in range(k))
        succ = np.full((k, self.spec.n_symbols), -1, dtype=np.intp)
        for (c, y), targets in self.t.items():
            for d, tv in targets:
                if value[tv]:
                    succ[c, y] = d
                    break
        initial = int(np.nonzero(inside[self.spec.initial])[0][0])
        return Cover(members, succ, initial)


def estimate_clauses(spec: Spec, k: int) -> int:
    """An upper bound on the clauses of a :class:`CoverSolver` with capacity ``k``."""
    pairs = int(spec.inc.sum()) // 2
    transitions = int((spec.delta >= 0).sum())
    return pairs * k + transitions * k * k + spec.n_states + k * spec.n_symbols


def exact_search(
    spec: Spec,
    clique: Sequence[int],
    best: Cover,
    lower: int,
    deadline: float | None,
) -> tuple[Cover, int, bool]:
    """Improve ``best`` by SAT; returns (best cover, proven lower bound, proven minimal).

    The search goes *up* from the clique, as MeMin's does, but in one incremental solver: each
    unsatisfiable size raises the proven lower bound, and the first satisfiable one is the
    minimum. Reaching the size of ``best`` proves ``best`` minimal without another call. A
    time-out returns ``best`` with the bound proven so far.
    """
    if best.n_classes <= lower:
        return best, lower, True
    if estimate_clauses(spec, best.n_classes) > MAX_CLAUSES:
        return best, lower, False
    solver: CoverSolver | None = None
    try:
        solver = CoverSolver(spec, clique, deadline=deadline)
        while solver.n_classes < lower:
            solver.add_class(deadline)
        while solver.n_classes < best.n_classes:
            found = solver.solve(deadline)
            if found is not None:
                found = _partition_if_any(solver, found, deadline)
                return shrink(spec, found)[0], solver.n_classes, True
            lower = solver.n_classes + 1
            solver.add_class(deadline)
        return best, best.n_classes, True
    except Timeout:
        return best, lower, False
    finally:
        if solver is not None:
            solver.close()


def _partition_if_any(solver: CoverSolver, found: Cover, deadline: float | None) -> Cover:
    """A partition of the same size as ``found``, if ``found`` overlaps and one exists in time."""
    if shrink(solver.spec, found)[0].is_partition:
        return found
    try:
        return solver.solve(deadline, partition=True) or found
    except Timeout:
        return found
