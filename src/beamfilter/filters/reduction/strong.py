"""The exact search's second phase: a stronger encoding for the sizes the first cannot settle.

The first phase (:mod:`~beamfilter.filters.reduction.sat`) is quick on most machines, but on a
few a single unsatisfiable size takes minutes (MeMin, whose encoding it shares, gives up on them
too). Those sizes are asked again here, each of a fresh solver with the whole encoding and four
sound strengthenings that remove symmetric and redundant solutions:

(A) the unpinned classes come in non-increasing lexicographic order of their membership columns
    (state 0 most significant), which implies "ordered by their smallest member";
(B) an unpinned class that holds the pin of class ``i`` is lexicographically at most class ``i``;
(C) for each automorphism ``g`` of the machine that maps the pinned clique onto itself, the
    vector ``u[s, i]`` ("``s`` shares a class with pin ``i``") is lexicographically at most its
    image under ``g`` (a lex-leader constraint);
(D) where ``t`` can stand in for ``s`` (:func:`simulation`), every class holding ``t`` holds
    ``s``, and ``s`` needs no "in some class" clause of its own.

Why some minimum cover satisfies them all: take any closed cover with ``k`` classes and put it
in a canonical form, each step keeping it a closed cover with ``k`` classes and the pins in
their classes. (1) Close every class downwards under the relation: a state incompatible with
``s`` is incompatible with ``t``, and ``δ(down C, a) ⊆ down δ(C, a)``, so the classes stay
compatible and closed; now (D) holds. (2) Of its images under the automorphism
group (closed covers again, the pinned classes renumbered as ``g`` permutes the pins), take one
with the lexicographically least ``u``; ``u`` depends only on which states share a class with
which pin, so (C) holds whatever the order of the classes. (3) The pins are pairwise
incompatible, so a class holds at most one; swap class ``i`` with the greatest unpinned class
holding pin ``i`` (it holds only states compatible with that pin): (B). (4) Sort the unpinned
classes: (A). Steps 3 and 4 change neither ``u`` nor the classes as sets.

Measured on ring m=9 n=2 (46 states; a minimum of 13): proving that 12 classes do not suffice
takes a SAT solver about 50 s on the plain encoding and about 10 s on this one; the whole search
is in benchmarks/RESULTS.md. A fresh solver per size beats one incremental solver here (the
lex-leader clauses range over every class, so they would have to be rebuilt as classes are
added), and so does the whole encoding at once (these sizes need every closure clause).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from beamfilter.errors import ReductionError
from beamfilter.filters.reduction.compatibility import Spec
from beamfilter.filters.reduction.cover import Cover, successor_table
from beamfilter.filters.reduction.solving import check_time, fast_adder

__all__ = ["StrongSolver", "automorphisms", "simulation"]

_SOLVER: Final = "glucose4"
"""The most even on the hard sizes: CaDiCaL in stable mode proves ring m=9 n=2 a little sooner
but takes twice as long on the random machines."""
_BUDGET: Final = 2_000
"""Conflicts per solver call between two looks at the clock."""

AUTOMORPHISM_NODES: Final = 20_000
"""Search nodes the automorphism search may visit (it gives up, keeping what it found)."""

AUTOMORPHISM_SECONDS: Final = 1.0
"""CPU seconds it may take (each node follows the whole machine): fewer automorphisms only
leave more symmetric solutions, never a wrong answer."""


def simulation(spec: Spec) -> NDArray[np.bool_]:
    """``sim[s, t]``: ``t`` can stand in for ``s`` — they are compatible, every state
    incompatible with ``s`` is incompatible with ``t``, every input defined in ``s`` is defined
    in ``t``, and the successors are again related; the greatest such relation.

    On a Moore machine this is simulation (every word possible from ``s`` is possible from ``t``
    with the same outputs); it needs only the :class:`Spec`, so Mealy machines have it too.
    Adding ``s`` to a class that holds ``t`` keeps the class compatible and closed.

    Examples
    --------
    >>> import numpy as np
    >>> from beamfilter.filters.reduction.compatibility import Spec
    >>> spec = Spec(np.array([[1, -1]]), np.zeros((2, 2), dtype=bool), 0)
    >>> simulation(spec).astype(int)  # 1 has no move, 0 does
    array([[1, 0],
           [1, 1]])
    """
    inc = spec.inc.astype(np.int32)
    # inc[s] ⊆ inc[t]: no state incompatible with s but not with t
    sim = ~spec.inc & ((inc @ (1 - inc).T) == 0)
    for row in spec.delta:
        sim &= ~((row >= 0)[:, None] & (row < 0)[None, :])
    while True:
        new = sim.copy()
        for row in spec.delta:
            ds = np.nonzero(row >= 0)[0]
            new[np.ix_(ds, ds)] &= sim[np.ix_(row[ds], row[ds])]
        if np.array_equal(new, sim):
            return sim
        sim = new


def automorphisms(spec: Spec, limit: int = AUTOMORPHISM_NODES) -> list[NDArray[np.intp]]:
    """State permutations ``π`` (with some input permutation ``σ``) that fix the initial state,
    keep the incompatibility matrix and commute with the moves: ``δ(π s, σ y) = π δ(s, y)``.

    A backtracking search over ``σ`` (``π`` follows from it, every state being reachable from
    the initial one), visiting at most ``limit`` nodes. The identity is left out.

    Examples
    --------
    >>> import numpy as np
    >>> from beamfilter.filters.reduction.compatibility import Spec
    >>> # 0 -a-> 1, 0 -b-> 2: swapping a and b swaps 1 and 2
    >>> spec = Spec(np.array([[1, -1, -1], [2, -1, -1]]), np.zeros((3, 3), dtype=bool), 0)
    >>> [p.tolist() for p in automorphisms(spec)]
    [[0, 2, 1]]
    """
    n, n_y, delta = spec.n_states, spec.n_symbols, spec.delta
    moves = (delta >= 0).sum(axis=1)
    found: set[tuple[int, ...]] = set()
    nodes = 0

    def extend(sigma: list[int]) -> NDArray[np.intp] | int | None:
        """``π`` from ``σ``; ``None`` on a contradiction, an input to choose ``σ`` of next."""
        pi = np.full(n, -1, dtype=np.intp)
        pi[spec.initial] = spec.initial
        queue = deque([spec.initial])
        while queue:
            s = queue.popleft()
            for y in range(n_y):
                u = int(delta[y, s])
                if sigma[y] < 0:
                    if u >= 0:
                        return y
                    continue
                v = int(delta[sigma[y], pi[s]])
                if (u < 0) != (v < 0):
                    return None
                if u < 0:
                    continue
                if pi[u] < 0:
                    pi[u] = v
                    queue.append(u)
                elif pi[u] != v:
                    return None
        return pi

    # a stack rather than recursion: machines may have many inputs
    stack: list[list[int]] = [[-1] * n_y]
    stop = time.process_time() + AUTOMORPHISM_SECONDS
    while stack and nodes < limit and time.process_time() < stop:
        sigma = stack.pop()
        nodes += 1
        got = extend(sigma)
        if got is None:
            continue
        if isinstance(got, int):
            used = set(sigma)
            for other in range(n_y):
                if other not in used and moves[other] == moves[got]:
                    stack.append([*sigma[:got], other, *sigma[got + 1:]])
            continue
        pi = got
        if (pi < 0).any() or len(set(pi.tolist())) != n:
            continue
        if np.array_equal(spec.inc[np.ix_(pi, pi)], spec.inc) and (pi != np.arange(n)).any():
            found.add(tuple(pi.tolist()))
    return [np.asarray(p, dtype=np.intp) for p in sorted(found)]


class _Formula:
    """Variables and clauses (plain lists: CaDiCaL takes them one by one)."""

    def __init__(self) -> None:
        self.n_vars = 0
        self.clauses: list[list[int]] = []

    def new(self, count: int = 1) -> NDArray[np.int64]:
        first = self.n_vars + 1
        self.n_vars += count
        return np.arange(first, first + count, dtype=np.int64)

    def add(self, rows: NDArray[np.int64] | list[list[int]]) -> None:
        self.clauses.extend(rows.tolist() if isinstance(rows, np.ndarray) else rows)

    def lex_leq(self, a: list[int], b: list[int], guard: int = 0) -> None:
        """``a`` ≤ ``b`` lexicographically, for literal lists (0 is constant false), under
        ``guard`` (0: always)."""
        equal = guard  # "equal so far" (0: trivially true)
        last = len(a) - 1
        for j, (x, y) in enumerate(zip(a, b, strict=True)):
            if x == y:
                continue
            pre = [-equal] if equal else []
            if x == 0:
                nxt = int(self.new()[0])
                self.clauses.append([*pre, y, nxt])  # equal so far and y false: still equal
                equal = nxt
                continue
            if y == 0:
                self.clauses.append([*pre, -x])
                continue
            self.clauses.append([*pre, -x, y])
            if j == last:
                break
            nxt = int(self.new()[0])
            self.clauses.append([*pre, x, y, nxt])
            self.clauses.append([*pre, -x, -y, nxt])
            equal = nxt


class StrongSolver:
    """Closed covers with ``k`` classes, asked one ``k`` at a time of a fresh solver.

    Parameters
    ----------
    spec
        The machine.
    clique
        Pairwise incompatible states pinned to classes ``0, 1, …``; where the machine has
        automorphisms that do not map it onto itself, (C) is left out.
    deadline
        ``time.monotonic()`` value after which :meth:`solve` raises
        :class:`~beamfilter.filters.reduction.solving.Timeout`.
    """

    def __init__(self, spec: Spec, clique: Sequence[int], deadline: float | None) -> None:
        self.spec = spec
        self.pins = [int(s) for s in clique]
        self.deadline = deadline
        pinned = set(self.pins)
        self.autos = [pi for pi in automorphisms(spec)
                      if all(int(pi[q]) in pinned for q in self.pins)]
        sim = simulation(spec)
        np.fill_diagonal(sim, False)
        # of two states that stand in for each other (none after the Nerode quotient), the
        # smaller is kept undominated
        later = np.arange(len(sim))[None, :] > np.arange(len(sim))[:, None]
        s, t = np.nonzero(sim & ~(sim.T & later))
        self.dominated = list(zip(s.tolist(), t.tolist(), strict=True))

    def _build(self, k: int) -> tuple[_Formula, NDArray[np.int64]]:
        spec, pins = self.spec, self.pins
        n, p = spec.n_states, len(pins)
        f = _Formula()
        allowed = np.ones((n, k), dtype=bool)
        allowed[:, :p] = ~spec.inc[:, pins]
        x = np.zeros((n, k), dtype=np.int64)
        x.T[allowed.T] = f.new(int(allowed.sum()))  # class by class
        f.add(x[pins, np.arange(p)][:, None])
        covered = np.ones(n, dtype=bool)
        covered[[s for s, _ in self.dominated]] = False
        f.add([[v for v in row if v] for row in x[covered].tolist()])
        ii, jj = np.nonzero(np.triu(spec.inc, 1))
        cc, pp = np.nonzero((allowed[ii] & allowed[jj]).T)
        f.add(np.stack([-x[ii[pp], cc], -x[jj[pp], cc]], axis=1))
        for row in spec.delta:  # closure: t[c, d] ∧ x[s, c] → x[δ(s), d]
            src = np.nonzero(row >= 0)[0]
            cs = np.nonzero(allowed[src].any(axis=0))[0]
            if not len(cs):
                continue
            t = np.zeros((k, k), dtype=np.int64)
            t[cs] = f.new(len(cs) * k).reshape(len(cs), k)
            f.add(t[cs])
            si, ci = np.nonzero(allowed[src])
            s3 = np.repeat(src[si], k)
            c3 = np.repeat(ci, k)
            d3 = np.tile(np.arange(k), len(si))
            target = x[row[s3], d3]
            rows = np.stack([-x[s3, c3], -t[c3, d3], target], axis=1)
            ok = target != 0
            f.add(rows[ok])
            f.add(rows[~ok][:, :2])
        columns = x.T.tolist()
        for c in range(p + 1, k):  # (A)
            f.lex_leq(columns[c], columns[c - 1])
        for i, q in enumerate(pins):  # (B)
            for c in range(p, k):
                if x[q, c]:
                    f.lex_leq(columns[c], columns[i], int(x[q, c]))
        for s, t_ in self.dominated:  # (D)
            f.add([[-a, b] if b else [-a] for a, b in zip(x[t_].tolist(), x[s].tolist(),
                                                            strict=True) if a])
        if self.autos:  # (C)
            self._lex_leader(f, x, k)
        return f, x

    def _lex_leader(self, f: _Formula, x: NDArray[np.int64], k: int) -> None:
        """(C): ``u ≤ g·u`` for every automorphism ``g`` kept."""
        n, pins, p = self.spec.n_states, self.pins, len(self.pins)
        position = {q: i for i, q in enumerate(pins)}
        true = int(f.new()[0])
        f.clauses.append([true])
        u = np.zeros((n, p), dtype=np.int64)
        for i, q in enumerate(pins):
            for s in range(n):
                if not x[s, i]:
                    continue
                if s == q:
                    u[s, i] = true
                    continue
                us = int(f.new()[0])
                u[s, i] = us
                both = []
                for c in [i, *range(p, k)]:
                    if x[q, c] and x[s, c]:
                        z = int(f.new()[0])
                        both.append(z)
                        f.clauses += [[-z, int(x[q, c])], [-z, int(x[s, c])],
                                      [z, -int(x[q, c]), -int(x[s, c])], [-z, us]]
                f.clauses.append([-us, *both])
        for pi in self.autos:
            mine = u.ravel().tolist()
            image = [int(u[pi[s], position[int(pi[q])]]) for s in range(n) for q in pins]
            f.lex_leq(mine, image)

    def solve(self, k: int) -> Cover | None:
        """A closed cover with ``k`` classes, or ``None`` when there is none."""
        from pysat.solvers import Solver

        check_time(self.deadline)
        formula, x = self._build(k)
        solver: Any = Solver(name=_SOLVER)
        try:
            fast_adder(solver)(formula.clauses)
            while True:
                check_time(self.deadline)
                solver.conf_budget(_BUDGET)
                status = solver.solve_limited()
                if status is not None:
                    break
            if not status:
                return None
            model = np.zeros(formula.n_vars + 1, dtype=bool)
            lits = np.asarray(solver.get_model(), dtype=np.int64)
            model[lits[lits > 0]] = True
        finally:
            solver.delete()
        return cover_of(self.spec, model[x] & (x != 0))


def cover_of(spec: Spec, inside: NDArray[np.bool_]) -> Cover:
    """The cover whose class ``c`` holds the states ``s`` with ``inside[s, c]`` (must be closed).

    Each class's successor on an input is the first class holding all its members' successors.
    """
    succ, broken = successor_table(spec, inside)
    if broken.any():  # a bug; never expected
        y = int(np.nonzero(broken)[0][0])
        raise ReductionError(f"the solver's cover is not closed on input {y}")
    members = tuple(tuple(np.nonzero(column)[0].tolist()) for column in inside.T)
    initial = int(np.nonzero(inside[spec.initial])[0][0])
    return Cover(members, succ, initial)
