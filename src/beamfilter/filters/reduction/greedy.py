"""Greedy reduction: merge compatible classes, closing every merge under successors.

Merging two states forces merging their successors on each common input. Starting from the
states one by one (in a few orders), each joins the first earlier class it can merge with; the
best partition found is kept. Fast on large machines; no guarantee of minimality.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Final

import numpy as np
from numpy.typing import NDArray

from beamfilter.filters.reduction.compatibility import Spec, greedy_clique
from beamfilter.filters.reduction.cover import Cover, partition_cover

__all__ = ["first_bounds", "greedy_partition", "heuristic"]


class _Merger:
    """Union-find over states with class-level incompatibility and successor closure.

    ``try_merge`` either merges two classes together with everything the merge forces (the
    successors on each common observation, recursively) or, if that would put two incompatible
    states into one class, undoes every change and reports failure.
    """

    def __init__(self, spec: Spec) -> None:
        m = spec.n_states
        inc = spec.inc
        self.parent = list(range(m))
        self.size = [1] * m
        self.conflict = inc.copy()  # rows/columns of roots: class-level incompatibility
        self.succ: list[dict[int, int]] = [
            {y: int(t) for y, t in enumerate(spec.delta[:, s]) if t >= 0} for s in range(m)
        ]

    def find(self, s: int) -> int:
        while self.parent[s] != s:
            s = self.parent[s]
        return s

    def try_merge(self, a: int, b: int) -> list[tuple[int, int]] | None:
        """Merge the classes of ``a`` and ``b`` and all that follows, or change nothing.

        Returns the unions made, as ``(kept root, absorbed root)``, or ``None`` on failure.
        """
        undo: list[tuple[int, int, NDArray[np.bool_], NDArray[np.bool_], dict[int, int]]] = []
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


def greedy_partition(spec: Spec, order: Sequence[int]) -> list[int]:
    """One greedy pass: each state in ``order`` joins the first earlier class it can merge with."""
    merger = _Merger(spec)
    m = spec.n_states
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


def heuristic(spec: Spec, deadline: float | None, lower: int = 1, orders: int = 3,
              start: Cover | None = None) -> Cover:
    """Best greedy partition over up to ``orders`` state orders (the first always runs through).

    Stops as soon as one has ``lower`` classes (a proven lower bound), or at the deadline.
    ``start``: the result of the first order, already computed.
    """
    m = spec.n_states
    degree = spec.inc.sum(axis=1)
    tried: list[Sequence[int]] = [
        range(m),  # breadth-first from the initial state, for machines numbered that way
        [int(s) for s in np.argsort(-degree, kind="stable")],  # most constrained first
        range(m - 1, -1, -1),
    ]
    best: Cover | None = start
    for order in tried[1 if start is not None else 0:orders]:
        if best is not None and (best.n_classes <= lower or (
                deadline is not None and time.monotonic() > deadline)):
            break
        candidate = partition_cover(spec, greedy_partition(spec, order))
        if best is None or candidate.n_classes < best.n_classes:
            best = candidate
    assert best is not None
    return best


CLOSE: Final = 2
"""When the first greedy order ends this close to the clique, the other orders are tried too."""


def first_bounds(spec: Spec, deadline: float | None,
                 orders: int = 3) -> tuple[Cover, list[int]]:
    """The heuristic's cover and a large clique, each search stopping when the other meets it.

    One quick clique first: when it holds every state (or the first greedy order meets it), the
    answer is known and the remaining orders and clique tries are skipped. With ``orders=1``
    (for the exact search, which needs a good lower bound more than a good start), the other
    orders still run when the first ends within :data:`CLOSE` of the clique: they may meet it
    and save the whole search.
    """
    clique = greedy_clique(spec.inc, tries=1)
    if len(clique) == spec.n_states:  # every pair incompatible: nothing can merge
        return partition_cover(spec, range(spec.n_states)), clique
    best = heuristic(spec, deadline, lower=len(clique), orders=1)
    if len(clique) < best.n_classes and (orders > 1 or best.n_classes <= len(clique) + CLOSE):
        best = heuristic(spec, deadline, lower=len(clique), orders=max(orders, 3), start=best)
    if best.n_classes > len(clique):
        # a larger clique pins more classes and saves unsatisfiable rounds of the SAT search,
        # which is worth many greedy tries on the larger machines
        tries = 4 if spec.n_states <= 120 else 64
        more = greedy_clique(spec.inc, tries=tries, target=best.n_classes, peeled=clique)
        clique = more if len(more) >= len(clique) else clique
    return best, clique
