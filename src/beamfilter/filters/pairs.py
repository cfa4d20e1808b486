"""Breadth-first search over pairs of states: the one engine behind "do these two agree?".

Two machines run side by side on every word at once when one follows the pairs of states they
can be in together, from the pair of initial states, without enumerating the words: a pair is
*checked* when it is first reached, and each *move* from a pair leads to the next pair on one
input, or to a problem (one machine cannot follow the other). The first problem ends the search
with a shortest word that shows it, traced back through the pairs. This one search serves
:meth:`~beamfilter.filters.automaton.QuestionFilter.counterexample`, the behavioural check of
:func:`~beamfilter.filters.reduction.verify_reduction` and of
:func:`~beamfilter.filters.reduction.verify_mealy`, and the relation between a machine and the
reduced machine of a cover (``cover.shrink`` in :mod:`beamfilter.filters.reduction`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ["PairSearch", "StatePair", "search_pairs", "traced_word"]

StatePair = tuple[int, int]
"""A state of each machine."""

L = TypeVar("L")
"""What labels a move: an observation, an input index, an input cube."""


def traced_word(parent: Mapping[StatePair, tuple[StatePair, L] | None],
                pair: StatePair) -> tuple[L, ...]:
    """The word that led a breadth-first search over pairs of states from its start to ``pair``;
    ``parent`` maps each pair reached to the pair and label it was reached from (``None`` for
    the start).

    Examples
    --------
    >>> traced_word({(0, 0): None, (1, 0): ((0, 0), "a"), (1, 1): ((1, 0), "b")}, (1, 1))
    ('a', 'b')
    """
    word: list[L] = []
    link = parent[pair]
    while link is not None:
        pair, y = link
        word.append(y)
        link = parent[pair]
    return tuple(reversed(word))


@dataclass(frozen=True)
class PairSearch(Generic[L]):
    """What :func:`search_pairs` found.

    Attributes
    ----------
    parent
        Every pair reached, in the order reached, with the pair and label it was first reached
        from (``None`` for the start).
    problem
        The first problem met (``None`` when there was none).
    word
        A shortest word that leads to the problem (``None`` when there was none): the word to
        the pair that failed its check, or to the pair a move failed from, plus that move's
        label.
    """

    parent: Mapping[StatePair, tuple[StatePair, L] | None]
    problem: str | None = None
    word: tuple[L, ...] | None = None

    @property
    def pairs(self) -> Iterable[StatePair]:
        """The pairs reached, in breadth-first order."""
        return self.parent.keys()


def search_pairs(
    start: StatePair,
    moves: Callable[[StatePair], Iterable[tuple[L, StatePair | str]]],
    *,
    check: Callable[[StatePair], str | None] | None = None,
    max_depth: int | None = None,
) -> PairSearch[L]:
    """Breadth-first over the pairs reachable from ``start``, until the first problem.

    Parameters
    ----------
    start
        The pair of initial states.
    moves
        ``moves(pair)``: the moves from a pair, in a fixed order, as ``(label, next pair)``, or
        ``(label, problem)`` when the move fails (the problem is a message).
    check
        ``check(pair)``: a problem with the pair itself (a message), or ``None``; called once per
        pair, when it is first reached (the start included).
    max_depth
        Pairs this many moves from the start are checked but not expanded (``None``: no bound,
        which makes the search complete for words of every length).

    Returns
    -------
    PairSearch
        The pairs reached and the first problem with a shortest word to it. A check runs when a
        pair is reached and a move fails when its pair is expanded, so both kinds of problem
        are found in the order of their words' lengths.

    Examples
    --------
    Two counters modulo 2 and modulo 3 on one input ``a``: their outputs "is zero?" first differ
    after two steps.

    >>> found = search_pairs((0, 0), lambda p: [("a", ((p[0] + 1) % 2, (p[1] + 1) % 3))],
    ...                      check=lambda p: None if (p[0] == 0) == (p[1] == 0) else "differ")
    >>> found.problem, found.word
    ('differ', ('a', 'a'))
    """
    parent: dict[StatePair, tuple[StatePair, L] | None] = {start: None}
    if check is not None and (problem := check(start)) is not None:
        return PairSearch(parent, problem, ())
    frontier = [start]
    depth = 0
    while frontier and (max_depth is None or depth < max_depth):
        next_frontier: list[StatePair] = []
        for pair in frontier:
            for label, nxt in moves(pair):
                if isinstance(nxt, str):
                    return PairSearch(parent, nxt, (*traced_word(parent, pair), label))
                if nxt in parent:
                    continue
                parent[nxt] = (pair, label)
                if check is not None and (problem := check(nxt)) is not None:
                    return PairSearch(parent, problem, traced_word(parent, nxt))
                next_frontier.append(nxt)
        frontier = next_frontier
        depth += 1
    return PairSearch(parent)
