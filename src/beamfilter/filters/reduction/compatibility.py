"""Compatible states, and what the greedy and exact searches need to know of a machine.

Two states are *incompatible* when some input sequence defined from both leads to different
outputs. Both kinds of machine the reduction handles, question filters (partial Moore machines)
and incompletely specified Mealy machines, come down to the same :class:`Spec`: the successor
arrays, the incompatibility matrix and the initial state. Everything after that (greedy merging,
SAT, covers) is shared.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from beamfilter.filters.automaton import QuestionFilter

__all__ = ["Spec", "delta_of_filter", "greedy_clique", "incompatibility_matrix", "propagate"]


@dataclass(frozen=True, eq=False)
class Spec:
    """A machine as the searches see it.

    Attributes
    ----------
    delta
        ``delta[y, s]``: the successor of state ``s`` on input ``y``, ``-1`` where undefined
        (shape ``(n_symbols, n_states)``).
    inc
        The symmetric incompatibility matrix (``n_states × n_states``).
    initial
        The initial state.
    """

    delta: NDArray[np.intp]
    inc: NDArray[np.bool_]
    initial: int

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.inc.shape[0])

    @property
    def n_symbols(self) -> int:
        """Number of inputs."""
        return int(self.delta.shape[0])


def delta_of_filter(f: QuestionFilter) -> NDArray[np.intp]:
    """The successor arrays of a question filter, ``-1`` where an observation is impossible."""
    delta = np.full((len(f.alphabet), f.n_states), -1, dtype=np.intp)
    index = {y: i for i, y in enumerate(f.alphabet)}
    for (s, y), t in f.transitions.items():
        delta[index[y], s] = t
    return delta


_FLAT_PAIRS_MAX = 8_000_000
"""Up to this many (state pair, input) moves, :func:`propagate` keeps them all as flat indices."""


def propagate(inc: NDArray[np.bool_], delta: NDArray[np.intp]) -> NDArray[np.bool_]:
    """The least fixpoint of "``inc``, or some input defined in both leads to an incompatible pair".

    Every move ``(p, q) -y-> (δ(p, y), δ(q, y))`` from a pair ``p < q`` not yet incompatible,
    between two different states, is kept as an index into those pairs and a flat index into the
    (symmetric) matrix, all inputs at once; each round drops the moves whose source pair has
    become incompatible: after the first round few are left, so later rounds cost little. On
    machines too big for that list, the rounds go a whole input at a time over the matrix instead.
    """
    n = inc.shape[0]
    p, q = np.nonzero(np.triu(~inc, 1))
    if len(p) * len(delta) > _FLAT_PAIRS_MAX:
        return _propagate_dense(inc, delta)
    dp, dq = delta[:, p], delta[:, q]
    ys, here = np.nonzero((dp >= 0) & (dq >= 0) & (dp != dq))
    there = dp[ys, here] * n + dq[ys, here]
    pq, qp = p * n + q, q * n + p
    flat = inc.copy().ravel()
    while len(here):
        hit = flat[there]
        if not hit.any():
            break
        new = here[hit]
        flat[pq[new]] = True
        flat[qp[new]] = True
        keep = ~flat[pq[here]]
        here, there = here[keep], there[keep]
    return flat.reshape(n, n)


def _propagate_dense(inc: NDArray[np.bool_], delta: NDArray[np.intp]) -> NDArray[np.bool_]:
    inc = inc.copy()
    defined = [np.nonzero(row >= 0)[0] for row in delta]
    moves = [(np.ix_(idx, idx), np.ix_(row[idx], row[idx]))
             for row, idx in zip(delta, defined, strict=True) if len(idx) > 1]
    count = int(inc.sum())
    while True:
        for here, there in moves:
            inc[here] |= inc[there]
        new_count = int(inc.sum())
        if new_count == count:
            return inc
        count = new_count


def incompatibility_matrix(f: QuestionFilter) -> NDArray[np.bool_]:
    """Which pairs of states of a question filter are incompatible, as an ``n × n`` matrix.

    States ``p`` and ``q`` are incompatible when some observation sequence possible from both
    leads to different outputs.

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
    return propagate(out[:, None] != out[None, :], delta_of_filter(f))


def greedy_clique(inc: NDArray[np.bool_], tries: int = 6, target: int | None = None,
                  peeled: list[int] | None = None) -> list[int]:
    """A large set of pairwise incompatible states: a lower bound and the SAT symmetry breaker.

    The first try *peels*: it drops the state with the fewest incompatibilities among those left
    until the rest are pairwise incompatible, which takes few steps on the dense graphs of most
    machines (where nearly every pair is incompatible). Each further try grows a clique from one
    of the most incompatible states: each step adds the candidate with the most
    incompatibilities among the remaining candidates, so that many survive (the scores are
    updated by what each step removes, so a try costs ``O(n²)`` in all). Stops early at
    ``target`` states (when a clique that large settles the question). ``peeled``: the first
    try's result, from an earlier call.

    Examples
    --------
    >>> import numpy as np
    >>> inc = np.array([[0, 1, 1, 0], [1, 0, 1, 0], [1, 1, 0, 1], [0, 0, 1, 0]], dtype=bool)
    >>> sorted(greedy_clique(inc))
    [0, 1, 2]
    """
    m = inc.shape[0]
    if m == 0:
        return []
    if peeled is None:
        peeled = _peel(inc)
    if tries <= 1 or (target is not None and len(peeled) >= target):
        return peeled
    # Grown cliques win ties: their states have many incompatibilities, so pinning them to
    # classes leaves the SAT search fewer variables (on the benchmark's random machines the
    # search takes up to twice as long with the peeled clique of the same size).
    best: list[int] = []
    weights = inc.astype(np.int32)
    degree = weights.sum(axis=1)
    order = np.argsort(-degree, kind="stable")
    for start in order[:tries - 1].tolist():
        if degree[start] + 1 <= max(len(best), len(peeled) + 1) or (
                target is not None and len(best) >= target):
            break
        clique = [start]
        cand = inc[start].copy()
        scores = weights[:, cand].sum(axis=1)
        while cand.any():
            top = int(np.argmax(np.where(cand, scores, -1)))
            clique.append(top)
            removed = cand & ~inc[top]
            cand &= inc[top]
            scores -= weights[:, removed].sum(axis=1)
        if len(clique) > len(best):
            best = clique
    return best if len(best) >= len(peeled) else peeled


def _peel(inc: NDArray[np.bool_]) -> list[int]:
    """A clique left by dropping, one at a time, the state with the fewest incompatibilities."""
    m = inc.shape[0]
    alive = np.ones(m, dtype=bool)
    degree = inc.sum(axis=1).astype(np.int64)
    size = m
    while True:
        left = np.where(alive, degree, m + 1)
        v = int(np.argmin(left))
        if left[v] >= size - 1:  # every state left is incompatible with all the others
            return np.nonzero(alive)[0].tolist()
        alive[v] = False
        size -= 1
        degree -= inc[v]
