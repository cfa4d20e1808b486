"""Closed covers: the classes of states a reduced machine is made of.

A *cover* of a machine is a family of classes of pairwise compatible states such that every state
is in some class, the initial state's class is named, and for every class and input there is one
class holding all successors of its members (*closure*). Each class becomes one state of the
reduced machine. Classes may overlap: incompletely specified machines can need that to reach
the minimum (Paull & Unger), and then an original state stands for several reduced states.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from beamfilter.errors import ReductionError
from beamfilter.filters.pairs import StatePair, search_pairs
from beamfilter.filters.reduction.compatibility import Spec

__all__ = ["Cover", "partition_cover", "shrink", "successor_table"]


@dataclass(frozen=True, eq=False)
class Cover:
    """A closed cover of a :class:`~beamfilter.filters.reduction.compatibility.Spec`.

    Attributes
    ----------
    members
        The states of each class, sorted.
    succ
        ``succ[c, y]``: the class that holds the ``y``-successors of class ``c``'s members, ``-1``
        when no member has one (shape ``(n_classes, n_symbols)``).
    initial
        A class holding the initial state.
    """

    members: tuple[tuple[int, ...], ...]
    succ: NDArray[np.intp]
    initial: int

    @property
    def n_classes(self) -> int:
        """Number of classes (states of the reduced machine)."""
        return len(self.members)

    @property
    def is_partition(self) -> bool:
        """Whether no state is in two classes."""
        return sum(len(m) for m in self.members) == len({s for m in self.members for s in m})


def successor_table(spec: Spec, inside: NDArray[np.bool_]
                    ) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """For classes ``inside[:, c]``: each one's successor on each input, and where it has none.

    The successor of class ``c`` on input ``y`` is the first class holding the ``y``-successors
    of all its members (``-1`` when no member has one). Returns that table (shape
    ``(n_classes, n_symbols)``) and ``broken[y, c]``: some member has a ``y``-successor but no
    class holds them all, so the classes are not closed there.
    """
    k = inside.shape[1]
    ys, src = np.nonzero(spec.delta >= 0)
    # every input at once: per input, class x move times move x "successor not in d"
    by_input = np.zeros((spec.n_symbols, len(src), k), dtype=np.float32)
    by_input[ys, np.arange(len(src))] = inside[src]
    miss = by_input.transpose(0, 2, 1) @ ~inside[spec.delta[ys, src]]  # (input, c, d)
    has = by_input.any(axis=1)
    ok = miss == 0
    fine = ok.any(axis=2)
    succ = np.where(has & fine, np.argmax(ok, axis=2), -1).T.astype(np.intp)
    return succ, has & ~fine


def partition_cover(spec: Spec, block: Sequence[int]) -> Cover:
    """The cover by the blocks of a closed partition (``block[s]`` any class id)."""
    ids: dict[int, int] = {}
    for b in block:
        ids.setdefault(b, len(ids))
    cls = np.array([ids[b] for b in block], dtype=np.intp)
    succ = np.full((len(ids), spec.n_symbols), -1, dtype=np.intp)
    for y, row in enumerate(spec.delta):
        defined = np.nonzero(row >= 0)[0]
        succ[cls[defined], y] = cls[row[defined]]
    members: list[list[int]] = [[] for _ in ids]
    for s, c in enumerate(cls.tolist()):
        members[c].append(s)
    return Cover(tuple(tuple(m) for m in members), succ, int(cls[spec.initial]))


def shrink(spec: Spec, cover: Cover) -> tuple[Cover, dict[int, set[int]]]:
    """Keep what the words from the initial state use, classes numbered breadth-first.

    A breadth-first search over pairs (state, class) from (initial state, initial class): a class
    keeps only the states it is reached with, and a successor only where one of those has one.
    Returns the smaller cover and, per state, the classes that stand for it.

    Raises
    ------
    ValueError
        If ``cover`` is not closed (a class misses a successor one of its states needs).
    """
    delta = spec.delta.T.tolist()
    succ = cover.succ.tolist()

    def moves(pair: StatePair) -> Iterator[tuple[int, StatePair | str]]:
        s, c = pair
        for y, s2 in enumerate(delta[s]):
            if s2 >= 0:
                c2 = succ[c][y]
                yield y, ((s2, c2) if c2 >= 0 else
                          f"cover is not closed: class {c} has no successor on input {y}")

    found = search_pairs((spec.initial, cover.initial), moves)
    if found.problem is not None:
        raise ReductionError(found.problem)
    seen = found.pairs
    order: dict[int, int] = {}
    for _, c in seen:  # classes in the order the pairs reach them
        order.setdefault(c, len(order))
    members: list[list[int]] = [[] for _ in order]
    related: dict[int, set[int]] = {}
    for s, c in seen:
        members[order[c]].append(s)
        related.setdefault(s, set()).add(order[c])
    new_succ = np.full((len(order), spec.n_symbols), -1, dtype=np.intp)
    for c_old, c in order.items():
        for s in members[c]:
            for y, s2 in enumerate(delta[s]):
                if s2 >= 0:
                    new_succ[c, y] = order[succ[c_old][y]]
    return Cover(tuple(tuple(sorted(m)) for m in members), new_succ, 0), related
