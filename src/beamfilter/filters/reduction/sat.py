"""Exact reduction: a SAT solver looks for a closed cover by ``k`` classes.

Variables ``x[s, c]`` (state ``s`` in class ``c``) and ``t[c, y, d]`` (class ``c`` goes to class
``d`` on input ``y``). Clauses: every state in some class; incompatible states never in one
class; ``t[c, y, d] ∧ x[s, c] → x[δ(s, y), d]``; some ``t[c, y, ·]`` for each ``(c, y)`` that a
member of ``c`` can need. This is the encoding of Abel & Reineke's MeMin (ICCAD 2015), with the
same "partial solution": a large clique of pairwise incompatible states is pinned to classes
``0, 1, …``, which removes symmetric solutions and, since a state incompatible with the pinned
member of a class can never join it, many variables before the solver starts.

What differs, because clauses cost about a microsecond each to hand to the solver from Python
(more than solving, on most machines of the benchmark) while MeMin builds a whole formula per
``k`` in C++:

- *one* incremental solver for the whole search: classes are added one at a time as ``k`` goes
  up, and the clauses that depend on ``k`` (every state in one of the first ``k`` classes, some
  successor class among them) carry an activation literal of that ``k``, assumed when solving,
  so what the solver learns for one ``k`` carries over to the next;
- the closure clauses of the pinned classes go in with them (they hold few states), those of
  the other classes *lazily* (counterexample-guided): each model is checked for closure, the
  clauses of every violated (class, input) pair are added and the solver runs again. Most
  (class, input) pairs never need their clauses, and an unsatisfiable answer without them is
  already a proof;
- the classes beyond the pinned ones are ordered by their smallest member, which removes their
  symmetry;
- clauses are built as numpy arrays, a whole class or input at a time; on small machines the
  whole encoding goes in at once (:data:`EAGER_CLAUSES`).

A ``k`` that takes longer than :data:`HARD_AFTER` moves the search to its second phase
(:mod:`~beamfilter.filters.reduction.strong`): a fresh solver per ``k`` with symmetry breaking
this incremental design cannot hold.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Final

import numpy as np
from numpy.typing import NDArray

from beamfilter.filters.reduction.compatibility import Spec
from beamfilter.filters.reduction.cover import Cover, shrink, successor_table
from beamfilter.filters.reduction.solving import Timeout, check_time, fast_adder
from beamfilter.filters.reduction.strong import StrongSolver

__all__ = ["HARD_AFTER", "MAX_CLAUSES", "CoverSolver", "Hard", "Timeout", "exact_search"]

MAX_CLAUSES: Final = 6_000_000
"""Encodings estimated larger than this are not built (memory and build time, not solving)."""

_SOLVER: Final = "glucose4"  # supports conflict budgets, which the time limit relies on

_BUDGET: Final = 5_000
"""Conflicts per solver call between two looks at the clock."""

_EAGER_AFTER: Final = 3_000
"""Conflicts of lazy rounds for one ``k`` before all its closure clauses are added at once.

Counted in conflicts rather than seconds so that the search, and its time, do not depend on
how busy the machine is."""

HARD_AFTER: Final = 1.0
"""CPU seconds one ``k`` may take here before the search moves to the stronger encoding."""

Clauses = NDArray[np.int64] | list[list[int]]


class Hard(Exception):
    """This ``k`` took longer than :data:`HARD_AFTER`."""


class CoverSolver:
    """One incremental SAT search for closed covers with ``k`` classes, ``k`` growing on demand.

    Parameters
    ----------
    spec
        The machine.
    clique
        Pairwise incompatible states, pinned to classes ``0, 1, …``.
    deadline
        ``time.monotonic()`` value after which solving gives up with :class:`Timeout`.
    eager_after
        Conflicts one ``k`` may take in lazy rounds before every closure clause goes in
        (:meth:`complete`); ``None``: stay lazy (for sizes far above the minimum, where models
        are easy and the whole encoding is huge).
    """

    def __init__(self, spec: Spec, clique: Sequence[int], *, deadline: float | None,
                 eager_after: int | None = _EAGER_AFTER) -> None:
        from pysat.solvers import Solver

        self.spec = spec
        self.deadline = deadline
        self.eager_after = eager_after
        self.pins = np.asarray(clique, dtype=np.intp)
        self.solver = Solver(name=_SOLVER)
        self._add_raw = fast_adder(self.solver)
        self.n_vars = 0
        self.n_clauses = 0
        self.n_classes = 0
        m = spec.n_states
        # x[s, c]: 0 where state s can never be in class c (or c is not encoded yet)
        self.x = np.zeros((m, m), dtype=np.int64)
        self._prev_prefix: NDArray[np.int64] | None = None
        ii, jj = np.nonzero(np.triu(spec.inc, 1))
        self._pairs = (ii, jj)
        self._src = [np.nonzero(row >= 0)[0] for row in spec.delta]
        self._dst = [row[src] for row, src in zip(spec.delta, self._src, strict=True)]
        self._pending: dict[int, list[int]] = {}
        # per input: t[c, d], the literal "class c goes to d" of each added group (0: none),
        # and which groups (classes) have their closure clauses
        self.t = [np.zeros((m, m), dtype=np.int64) for _ in spec.delta]
        self.grouped = [np.zeros(m, dtype=bool) for _ in spec.delta]
        # linked[y][s, c]: the closure clauses of member s in group (c, y) are in the solver
        self.linked = [np.zeros((m, m), dtype=bool) for _ in spec.delta]
        self._activation: dict[int, int] = {}
        self._part: dict[int, int] = {}
        self._complete = False  # every closure clause of the classes so far is in
        self.hard_after: float | None = None
        """CPU seconds one call of :meth:`solve` may take before it raises :class:`Hard`."""
        self.conflict_limit: int | None = None
        """Solver conflicts (in all) after which solving gives up with :class:`Timeout`."""

    def _new(self, count: int) -> NDArray[np.int64]:
        first = self.n_vars + 1
        self.n_vars += count
        return np.arange(first, first + count, dtype=np.int64)

    def _add(self, clauses: Clauses) -> None:
        rows: list[list[int]] = clauses.tolist() if isinstance(clauses, np.ndarray) else clauses
        if rows:
            self._add_raw(rows)
            self.n_clauses += len(rows)

    # -- building -------------------------------------------------------------------------------

    def _add_pinned(self, stop: int, closure: bool) -> None:
        """Pinned classes ``n_classes .. stop - 1``: their variables, pins, incompatibilities,
        successor literals towards them, and (``closure``) all their closure clauses.

        A pinned class can only hold states compatible with its pin, a few on most machines, so
        its closure clauses are few, and nearly all of them are needed: with them in, an
        unsatisfiable size is usually proven in one call instead of several lazy rounds.
        """
        spec, start = self.spec, self.n_classes
        pins = self.pins[start:stop]
        allowed = ~spec.inc[:, pins]  # state x class
        block = self.x[:, start:stop]
        # numbered class by class, as one class at a time would
        block.T[allowed.T] = self._new(int(allowed.sum()))
        self.n_classes = stop
        self._complete = False
        self._add(block[pins, np.arange(len(pins))][:, None])
        ii, jj = self._pairs
        cc, pp = np.nonzero((allowed[ii] & allowed[jj]).T)
        self._add(np.stack([-block[ii[pp], cc], -block[jj[pp], cc]], axis=1))
        new = np.arange(start, stop)
        for y, grouped in enumerate(self.grouped):
            cs = np.nonzero(grouped[:start])[0]
            if len(cs):
                self._targets(y, cs, new)
            if not closure:
                continue
            src = self._src[y]
            ms, cc = np.nonzero(block[src] != 0)
            if len(ms):
                fresh = np.unique(new[cc])
                self._open(y, fresh[~grouped[fresh]])
                self._link(y, src[ms], new[cc])

    def _add_class(self) -> None:
        """Unpinned class number ``n_classes`` (the pinned ones come first, from
        :meth:`_add_pinned`): its variables, incompatibilities and symmetry."""
        spec, c = self.spec, self.n_classes
        m = spec.n_states
        assert c >= len(self.pins), "pinned classes are added by _add_pinned"
        col = self.x[:, c]
        col[:] = self._new(m)
        self.n_classes = c + 1
        self._complete = False
        ii, jj = self._pairs
        self._add(np.stack([-col[ii], -col[jj]], axis=1))
        if c - 1 >= len(self.pins):
            # unpinned classes ordered, min(c - 1) <= min(c): "some member of c - 1 at or
            # below s" for every member s of c
            pre = self._new(m)
            xp = self.x[:, c - 1]
            pairs = np.concatenate([np.stack([-xp, pre], axis=1),
                                    np.stack([-pre[:-1], pre[1:]], axis=1),
                                    np.stack([-col, pre], axis=1)])
            pairs = pairs[(pairs != 0).all(axis=1)]
            self._add([*pairs.tolist(), [-int(pre[0]), int(xp[0])]])
            self._add(np.stack([-pre[1:], pre[:-1], xp[1:]], axis=1))
        for y, grouped in enumerate(self.grouped):
            cs = np.nonzero(grouped[:c])[0]
            if len(cs):
                self._targets(y, cs, np.array([c], dtype=np.intp))

    def _targets(self, y: int, cs: NDArray[np.intp], ds: NDArray[np.intp]) -> None:
        """Literals ``t[c, y, d]`` for the groups ``(c, y)``, ``c`` in ``cs``, towards ``ds``.

        Only where some state that may be in ``c`` can move into ``d``; then the closure clauses
        of the members linked so far.
        """
        src, dst = self._src[y], self._dst[y]
        a = (self.x[src][:, cs] != 0).astype(np.int32)
        b = (self.x[dst][:, ds] != 0).astype(np.int32)
        ci, di = np.nonzero((a.T @ b) > 0)
        if not len(ci):
            return
        self.t[y][cs[ci], ds[di]] = self._new(len(ci))
        ss, cc = np.nonzero(self.linked[y][:, cs])
        if len(ss):
            self._member_clauses(y, ss, cs[cc], ds)

    def _member_clauses(self, y: int, ss: NDArray[np.intp], cs: NDArray[np.intp],
                        ds: NDArray[np.intp]) -> None:
        """``t[c, y, d] ∧ x[s, c] → x[δ(s, y), d]`` for the pairs ``(s, c)`` and each ``d``."""
        tv = self.t[y][cs][:, ds]
        i, j = np.nonzero(tv)
        if not len(i):
            return
        s, c, d = ss[i], cs[i], ds[j]
        target = self.x[self.spec.delta[y, s], d]
        rows = np.stack([-tv[i, j], -self.x[s, c], target], axis=1)
        ok = target != 0
        self._add(rows[ok])
        self._add(rows[~ok][:, :2])

    def _some_successor(self, y: int, cs: NDArray[np.intp], k: int, a: int) -> list[list[int]]:
        """Under activation ``a`` of ``k``: each group ``(c, y)`` goes to some class below ``k``."""
        out: list[list[int]] = []
        for c, row in zip(cs.tolist(), self.t[y][cs, :k].tolist(), strict=True):
            lits = [v for v in row if v]
            if lits:
                out.append([-a, *lits])
            else:  # no class below k can take the successors: no member may have one
                src = self._src[y]
                xs = self.x[src, c]
                out.extend([-a, -v] for v in xs[xs != 0].tolist())
        return out

    def _open(self, y: int, cs: NDArray[np.intp]) -> None:
        """Groups ``(c, y)`` for ``c`` in ``cs``: successor literals, "some successor" clauses."""
        self.grouped[y][cs] = True
        self._targets(y, cs, np.arange(self.n_classes))
        clauses: list[list[int]] = []
        for k, a in self._activation.items():
            clauses += self._some_successor(y, cs[cs < k], k, a)
        self._add(clauses)

    def _link(self, y: int, ss: NDArray[np.intp], cs: NDArray[np.intp]) -> None:
        """The closure clauses of member ``s`` in group ``(c, y)`` for the pairs given."""
        self.linked[y][ss, cs] = True
        self._member_clauses(y, ss, cs, np.arange(self.n_classes))

    def _activate(self, k: int, closure: bool = True) -> int:
        """The literal under which every state is in, and every group moves to, classes < k.

        ``closure``: new pinned classes get their closure clauses now (see :meth:`_add_pinned`).
        """
        a = self._activation.get(k)
        if a is not None:
            return a
        if self.n_classes < min(k, len(self.pins)):
            self._add_pinned(min(k, len(self.pins)), closure)
        while self.n_classes < k:
            self._add_class()
        a = self._activation[k] = int(self._new(1)[0])
        clauses = [[-a, *(v for v in row if v)] for row in self.x[:, :k].tolist()]
        for y, grouped in enumerate(self.grouped):
            clauses += self._some_successor(y, np.nonzero(grouped[:k])[0], k, a)
        self._add(clauses)
        return a

    # -- solving --------------------------------------------------------------------------------

    def prepare(self, k: int) -> None:
        """Every clause for up to ``k`` classes, at once (see :data:`EAGER_CLAUSES`)."""
        self._activate(k, closure=False)  # complete() adds every closure clause right after
        self.complete()

    def close(self) -> None:
        """Free the solver."""
        self.solver.delete()

    def _run(self, assumptions: list[int], started: float, first: int) -> bool:
        """Solve in slices of conflicts, checking the clock between slices.

        Slices rather than a timer thread that interrupts the solver: starting and joining a
        thread per search costs more than the whole search on small machines. While the
        closure clauses are lazy, slices are short, and once this ``k`` has taken
        :data:`_EAGER_AFTER` conflicts (counted from ``first``) all of them go in
        (:meth:`complete`).
        """
        while True:
            check_time(self.deadline)
            if self.hard_after is not None and time.process_time() - started > self.hard_after:
                raise Hard
            budget = _BUDGET if self._complete else _BUDGET // 10
            spent = self.solver.accum_stats()["conflicts"]
            if self.conflict_limit is not None:
                budget = min(budget, self.conflict_limit - spent)
                if budget <= 0:
                    raise Timeout
            if (not self._complete and self.eager_after is not None
                    and spent - first > self.eager_after):
                self.complete()
            self.solver.conf_budget(budget)
            status = self.solver.solve_limited(assumptions=assumptions)
            if status is not None:
                return bool(status)

    def _model(self, k: int) -> NDArray[np.bool_]:
        model = self.solver.get_model()
        assert model is not None
        value = np.zeros(self.n_vars + 1, dtype=bool)
        pos = np.asarray(model, dtype=np.int64)
        value[pos[pos > 0]] = True
        xs = self.x[:, :k]
        return value[xs] & (xs != 0)

    def _closure(self, inside: NDArray[np.bool_]) -> tuple[NDArray[np.intp], bool]:
        """Per class and input the first class holding all successors; adds violated groups.

        Returns the successor table and whether some group was violated (and is now added).
        """
        succ, broken = successor_table(self.spec, inside)
        violated = False
        for y, c in zip(*np.nonzero(broken), strict=True):
            violated = True
            self._pending.setdefault(int(y), []).append(int(c))
        for y, bad_list in self._pending.items():
            # Lazily: the group gets its successor literals, and the members it has in this
            # model their clauses; a later model may bring other members.
            bad = np.asarray(bad_list, dtype=np.intp)
            src = self._src[y]
            fresh = bad[~self.grouped[y][bad]]
            if len(fresh):
                self._open(y, fresh)
            ms, cs = np.nonzero(inside[src][:, bad] & ~self.linked[y][src][:, bad])
            self._link(y, src[ms], bad[cs])
        self._pending.clear()
        return succ, violated

    def complete(self) -> None:
        """Every closure clause for the classes encoded so far (the encoding MeMin builds).

        Lazy clauses win while models are quick to find; a hard unsatisfiable size needs all of
        them to propagate (on the hardest machines of the benchmark, a proof that takes seconds
        with them is not found in minutes without).
        """
        self._complete = True
        k = self.n_classes
        for y, src in enumerate(self._src):
            fresh = np.nonzero(~self.grouped[y][:k])[0]
            if len(fresh):
                self._open(y, fresh)
            ms, cs = np.nonzero((self.x[src, :k] != 0) & ~self.linked[y][src, :k])
            if len(ms):
                self._link(y, src[ms], cs)

    def solve(self, k: int, *, partition: bool = False) -> Cover | None:
        """A cover with at most ``k`` classes, or ``None`` if there is none.

        ``partition``: no state in two classes (to be asked right after a cover of this ``k``
        was found). Raises :class:`Timeout` when the deadline passes first.
        """
        assumptions = [self._activate(k)]
        q = 0
        if partition:
            q = self._part.setdefault(k, int(self._new(1)[0]))
            assumptions.append(q)
        started = time.process_time()
        first = self.solver.accum_stats()["conflicts"]
        while True:
            if not self._run(assumptions, started, first):
                return None
            before = self.n_clauses
            inside = self._model(k)
            succ, violated = self._closure(inside)
            if partition:
                twice = np.nonzero(inside.sum(axis=1) > 1)[0].tolist()
                for s in twice:
                    self._one_class(s, k, q)
                violated = violated or bool(twice)
            if violated:
                # every round adds clauses the model breaks, so the loop ends
                assert self.n_clauses > before, "a closure check added nothing"
                continue
            members = tuple(tuple(np.nonzero(inside[:, c])[0].tolist()) for c in range(k))
            initial = int(np.nonzero(inside[self.spec.initial])[0][0])
            return Cover(members, succ, initial)

    def _one_class(self, s: int, k: int, q: int) -> None:
        """Under ``q``: state ``s`` in at most one class below ``k``."""
        lits = self.x[s, :k]
        lits = lits[lits != 0]
        i, j = np.triu_indices(len(lits), 1)
        self._add(np.stack([np.full(len(i), -q), -lits[i], -lits[j]], axis=1))


def estimate_clauses(spec: Spec, k: int) -> int:
    """An upper bound on the clauses of a :class:`CoverSolver` with ``k`` classes."""
    pairs = int(spec.inc.sum()) // 2
    transitions = int((spec.delta >= 0).sum())
    return pairs * k + transitions * k * k + spec.n_states + k * spec.n_symbols


EAGER_CLAUSES: Final = 20_000
"""Up to this many clauses (estimated), the whole encoding goes in before the first call.

On small machines the lazy rounds cost more in Python than the clauses they save: one build
for the largest ``k`` the search can ask for, then each ``k`` is one solver call.
"""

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

    The search goes *up* from the clique, as MeMin's does, with one incremental solver: each
    unsatisfiable size raises the proven lower bound, and the first satisfiable one is the
    minimum. Reaching the size of ``best`` proves ``best`` minimal without another call. With a
    time limit, the upward search gets :data:`UPWARD_SHARE` of it; if that runs out, the rest goes
    *down* from ``best`` (satisfiable calls well above the minimum are quick), so that a time-out
    still returns a better machine than the heuristic's, with the lower bound proven on the way up.
    """
    if best.n_classes <= lower:
        return best, lower, True
    if estimate_clauses(spec, best.n_classes) > MAX_CLAUSES:
        return best, lower, False
    solver = CoverSolver(spec, clique, deadline=deadline)
    try:
        if deadline is not None:
            now = time.monotonic()
            solver.deadline = now + UPWARD_SHARE * max(0.0, deadline - now)
        k = lower
        if estimate_clauses(spec, best.n_classes - 1) <= EAGER_CLAUSES:
            solver.prepare(best.n_classes - 1)
        solver.hard_after = HARD_AFTER
        strong: StrongSolver | None = None
        while k < best.n_classes:
            if strong is not None:
                found = strong.solve(k)
            else:
                try:
                    found = solver.solve(k)
                except Hard:
                    # this k and those after it go to a fresh solver per k (strong.py)
                    strong = StrongSolver(spec, clique, deadline=solver.deadline)
                    continue
            if found is None:
                lower = k = k + 1
                continue
            if strong is not None:
                return shrink(spec, found)[0], k, True
            return _prefer_partition(solver, spec, found, k), k, True
        return best, best.n_classes, True
    except Timeout:
        pass
    finally:
        solver.close()
    # Down from the best: a fresh solver that stays lazy, since the sizes it asks for are easy
    # and their whole encoding would be large.
    solver = CoverSolver(spec, clique, deadline=deadline, eager_after=None)
    try:
        while best.n_classes > lower:
            found = solver.solve(best.n_classes - 1)
            if found is None:
                return best, best.n_classes, True
            best = shrink(spec, found)[0]
        return best, best.n_classes, True
    except Timeout:
        return best, lower, False
    finally:
        solver.close()


PARTITION_CONFLICTS: Final = 100
"""A partition of the minimum size is looked for only after a search this easy (conflicts).

A partition reads better (each original state has one reduced state), but where the minimum
needs overlapping classes, proving that no partition has its size can cost as much as the whole
search; after an easy search the attempt is cheap (a few ms on random machines of 30–80 states,
where it finds a partition about one time in three).
"""


def _prefer_partition(solver: CoverSolver, spec: Spec, found: Cover, k: int) -> Cover:
    """``found`` shrunk, or a partition of the same size when it overlaps and one is found."""
    shrunk = shrink(spec, found)[0]
    spent = solver.solver.accum_stats()["conflicts"]
    if shrunk.is_partition or spent > PARTITION_CONFLICTS:
        return shrunk
    solver.conflict_limit = 2 * PARTITION_CONFLICTS
    try:
        part = solver.solve(k, partition=True)
    except (Timeout, Hard):  # the cover found stands
        part = None
    return shrink(spec, part)[0] if part is not None else shrunk
