"""Hopcroft minimisation with a dead state: the classic baseline for filter reduction.

Impossible observations go to a dead state whose output is
:data:`~beamfilter.filters.automaton.IMPOSSIBLE`, so states that differ only in what is impossible
stay apart; :func:`~beamfilter.filters.reduction.reduce_filter` treats those as "don't care" and
usually finds fewer states (docs/bodies.md, "Reduction").
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import NamedTuple

from beamfilter.filters.automaton import IMPOSSIBLE, QuestionFilter

__all__ = ["HopcroftResult", "hopcroft_minimize"]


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
    complete = _completed(trimmed, needs_dead)
    blocks: list[list[int]] = [[] for _ in range(n_blocks)]
    for s, b in enumerate(block_of):
        blocks[b].append(s)
    machine = complete.quotient(blocks).reachable()
    return HopcroftResult(machine.n_states, machine)


def _completed(f: QuestionFilter, dead_state: bool) -> QuestionFilter:
    """``f`` without labels and, with ``dead_state``, one more state where impossible moves go.

    The dead state outputs ``IMPOSSIBLE`` and loops on every observation.
    """
    if not dead_state:
        return QuestionFilter(initial=f.initial, alphabet=f.alphabet,
                              transitions=f.transitions, outputs=f.outputs)
    dead = f.n_states
    transitions = {(s, y): f.successors(s).get(y, dead) for s in range(dead) for y in f.alphabet}
    transitions.update({(dead, y): dead for y in f.alphabet})
    return QuestionFilter(initial=f.initial, alphabet=f.alphabet, transitions=transitions,
                          outputs=(*f.outputs, IMPOSSIBLE))
