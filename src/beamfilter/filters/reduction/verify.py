"""Checking a reduction: does the reduced filter reproduce the original on every accepted word?

Two independent checks (:func:`verify_reduction`): a structural one on the claimed state mapping
(a simulation relation) and a behavioural one, a breadth-first search over pairs of states that
covers every word the original accepts without enumerating the words. Every result of
:func:`~beamfilter.filters.reduction.reduce_filter` has passed both.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence

from beamfilter.errors import ReductionError
from beamfilter.filters.automaton import QuestionFilter, Symbol
from beamfilter.filters.pairs import StatePair, search_pairs

__all__ = ["verify_reduction"]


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
    reachable = original.reachable_states()
    for s in reachable:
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
    def moves(pair: StatePair) -> Iterator[tuple[Symbol, StatePair | str]]:
        rc = reduced.successors(pair[1])
        for y, s2 in original.successors(pair[0]).items():
            c2 = rc.get(y)
            if c2 is None:
                yield y, f"the reduced filter rejects an observation {y!r} the original accepts"
            else:
                yield y, (s2, c2)

    def check(pair: StatePair) -> str | None:
        want, got = original.outputs[pair[0]], reduced.outputs[pair[1]]
        return None if want == got else f"outputs differ: original {want!r}, reduced {got!r}"

    found = search_pairs((original.initial, reduced.initial), moves, check=check,
                         max_depth=max_length)
    if found.problem is not None:
        raise ReductionError(found.problem, found.word)
