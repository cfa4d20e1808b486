"""Questions about several bodies, and the filter that answers one (docs/bodies.md).

A *question* maps an information state of a :class:`~beamfilter.filters.bodies.BodiesFilter` to
an answer. The built-ins ask something of every configuration and answer with the *set* of
answers the state allows (a frozenset: ``{True}``, ``{False}`` or ``{False, True}`` for
"together"):

========================  =====================================================================
``together``              are all bodies in one region? (``bool``)
``count:rK``              how many bodies are in region ``rK``? (``int``)
``parity``                the parity of the count in each region (``tuple`` of 0/1, region order)
``occupied``              which regions hold a body? (``frozenset`` of region ids)
========================  =====================================================================

Any other question is a callable: ``question_filter(..., question=fn)`` with ``fn`` taking the
:class:`~beamfilter.filters.bodies_state.BodiesState` and returning any hashable answer (used as the
output as it is), or :func:`per_configuration` for a function of one configuration whose
answers are collected into a frozenset like the built-ins.

:func:`question_filter` builds the question's filter from a known initial state: the deterministic
automaton (:class:`~beamfilter.filters.automaton.QuestionFilter`) whose states are the reachable
information states, found breadth-first, with the question's answer as output. Reduce it with
:func:`beamfilter.filters.reduction.reduce_filter`.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Final

import numpy as np

from beamfilter.errors import InvalidFilterError, QuestionError, TooLargeError
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.bodies_state import ANY, BodiesState, InitialSpec

__all__ = [
    "BUILTIN_QUESTIONS",
    "DEFAULT_MAX_STATES",
    "Question",
    "QuestionExploration",
    "answer",
    "explore_question",
    "parse_question",
    "per_configuration",
    "question_filter",
]

DEFAULT_MAX_STATES: Final = 20_000
"""Default cap on the reachable information states of a question filter."""

BUILTIN_QUESTIONS: Final = ("together", "count:rK", "parity", "occupied")

_LABEL_CHARS: Final = 48


@dataclass(frozen=True)
class Question:
    """A named question: ``output(state)`` is the filter's output in an information state.

    Examples
    --------
    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
    >>> q = parse_question("count:r2", bodies)
    >>> q.name, sorted(q(bodies.initial("r1,r2;r2,r2;r3,r1")))
    ('count:r2', [0, 1, 2])
    """

    name: str
    output: Callable[[BodiesState], Hashable]

    def __call__(self, state: BodiesState) -> Hashable:
        return self.output(state)


def _together(state: BodiesState) -> frozenset[bool]:
    rows = state.rows()
    same = (rows == rows[:, :1]).all(axis=1)
    return frozenset(v for v, present in ((True, same.any()), (False, not same.all()))
                     if present)


def _count(region: int) -> Callable[[BodiesState], frozenset[int]]:
    def count(state: BodiesState) -> frozenset[int]:
        seen = np.bincount(state.counts()[:, region], minlength=state.n_bodies + 1)
        return frozenset(int(v) for v in np.flatnonzero(seen))

    return count


def _distinct_bit_rows(bits: np.ndarray) -> list[tuple[int, ...]]:
    """The distinct rows of a 0/1 matrix, without numpy's slow row-wise unique when they fit."""
    m = bits.shape[1]
    if m > 62:
        return [tuple(int(b) for b in row) for row in np.unique(bits, axis=0)]
    packed = np.sort(bits.astype(np.int64) @ (np.int64(1) << np.arange(m, dtype=np.int64)))
    keep = np.ones(len(packed), dtype=bool)
    keep[1:] = packed[1:] != packed[:-1]
    return [tuple((int(v) >> j) & 1 for j in range(m)) for v in packed[keep]]


def _parity(state: BodiesState) -> frozenset[tuple[int, ...]]:
    return frozenset(_distinct_bit_rows(state.counts() % 2))


def _occupied(state: BodiesState) -> frozenset[frozenset[str]]:
    ids = state.region_ids
    rows = _distinct_bit_rows((state.counts() > 0).astype(np.int64))
    return frozenset(frozenset(ids[j] for j, b in enumerate(row) if b) for row in rows)


def parse_question(text: str, bodies_filter: BodiesFilter) -> Question:
    """A built-in question by name: ``together``, ``count:rK``, ``parity`` or ``occupied``.

    Raises
    ------
    QuestionError
        For an unknown name or region.

    Examples
    --------
    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
    >>> s = bodies.initial("r1,r1;r1,r2")
    >>> [sorted(parse_question(q, bodies)(s), key=str) for q in ("together", "parity")]
    [[False, True], [(0, 0, 0), (1, 1, 0)]]
    >>> try:
    ...     parse_question("count:r9", bodies)
    ... except QuestionError as exc:
    ...     print(exc)
    question 'count:r9': unknown region 'r9' (regions are r1..r3)
    """
    name = text.strip()
    key = name.lower()
    m = bodies_filter.graph.n_regions
    if key == "together":
        return Question("together", _together)
    if key == "parity":
        return Question("parity", _parity)
    if key == "occupied":
        return Question("occupied", _occupied)
    if key.startswith("count:"):
        region = name.split(":", 1)[1].strip()
        if region.startswith("r") and region[1:].isdigit() and 1 <= int(region[1:]) <= m:
            return Question(f"count:{region}", _count(int(region[1:]) - 1))
        raise QuestionError(f"question {name!r}: unknown region {region!r} "
                            f"(regions are r1..r{m})")
    raise QuestionError(f"unknown question {name!r}; use together, count:rK (K in 1..{m}), "
                        "parity or occupied")


def per_configuration(fn: Callable[[tuple[str, ...]], Hashable],
                      name: str | None = None) -> Question:
    """A question from a function of one configuration; the output is the set of its answers.

    ``fn`` receives a tuple of region ids: one per body for labelled bodies, the sorted multiset
    of the bodies' regions for unlabelled ones. It is called once per configuration, so keep
    states small or prefer a vectorised callable on the whole state.

    Examples
    --------
    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2, labelled=True)
    >>> first = per_configuration(lambda a: a[0], "where is body 0")
    >>> sorted(first(bodies.initial("r1,r2;r3,r3")))
    ['r1', 'r3']
    """
    label = name or str(getattr(fn, "__name__", "question"))

    def output(state: BodiesState) -> frozenset[Hashable]:
        return frozenset(fn(a) for a in state.assignments())

    return Question(label, output)


def _as_question(question: str | Question | Callable[[BodiesState], Hashable],
                 bodies_filter: BodiesFilter) -> Question:
    if isinstance(question, Question):
        return question
    if isinstance(question, str):
        return parse_question(question, bodies_filter)
    if callable(question):
        return Question(getattr(question, "__name__", "question"), question)
    raise QuestionError(f"{question!r} is not a question (a name or a callable)")


def _label(state: BodiesState) -> str:
    text = str(state)
    return text if len(text) <= _LABEL_CHARS else text[: _LABEL_CHARS - 1] + "…"


@dataclass(frozen=True)
class QuestionExploration:
    """A question filter together with the information state behind each of its states."""

    filter: QuestionFilter
    states: tuple[BodiesState, ...]
    question: Question


def explore_question(bodies_filter: BodiesFilter, initial: InitialSpec,
                     question: str | Question | Callable[[BodiesState], Hashable], *,
                     max_states: int | None = DEFAULT_MAX_STATES,
                     labels: bool = True) -> QuestionExploration:
    """Like :func:`question_filter`, also returning the information state of every filter state.

    Examples
    --------
    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
    >>> ex = explore_question(bodies, "r1,r1", "together")
    >>> [str(s) for s in ex.states[:3]]
    ['{r1*2}', '{r1+r2}', '{r1+r3}']
    """
    q = _as_question(question, bodies_filter)
    start = bodies_filter.initial(initial)
    symbols = bodies_filter.symbols
    codes = {y: bodies_filter.product.observation_code(y) for y in symbols}

    def step(state: BodiesState, symbol: str) -> BodiesState | None:
        nxt = bodies_filter.step(state, codes[symbol])
        return nxt if len(nxt) else None

    try:
        f, infos = QuestionFilter.explore(start, symbols, step, q.output,
                                          label=_label if labels else None,
                                          max_states=max_states)
    except InvalidFilterError as exc:
        if exc.where == "explore" and max_states is not None:
            kind = "labelled" if bodies_filter.labelled else "unlabelled"
            raise TooLargeError(
                f"question {q.name!r} for {bodies_filter.n_bodies} {kind} bodies in "
                f"{bodies_filter.graph.n_regions} regions", None, max_states,
                unit="reachable information states",
                hint="start from a smaller initial state"
                + (", use unlabelled bodies" if bodies_filter.labelled else "")
                + " or raise the limit (--max-states)") from None
        raise
    return QuestionExploration(f, tuple(infos), q)


def question_filter(bodies_filter: BodiesFilter, initial: InitialSpec,
                    question: str | Question | Callable[[BodiesState], Hashable], *,
                    max_states: int | None = DEFAULT_MAX_STATES,
                    labels: bool = True) -> QuestionFilter:
    """The filter of ``question`` from ``initial``: reachable information states, their answers.

    States are numbered breadth-first (observations in alphabet order) from the initial state 0;
    a transition is missing exactly when its observation is impossible in that state.

    Parameters
    ----------
    bodies_filter
        The bodies (labelled or not) and the region graph.
    initial
        The known initial information state (any spec of
        :meth:`~beamfilter.filters.bodies.BodiesFilter.initial`).
    question
        A built-in name, a :class:`Question`, or a callable on information states.
    max_states
        Stop with :class:`TooLargeError` beyond this many states (``None``: no cap).
    labels
        Label each state with its information state (shortened).

    Examples
    --------
    The paper's Fig. 11: two bodies start together in room ``r1``; are they together?

    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
    >>> f = question_filter(bodies, "r1,r1", "together")
    >>> f.n_states, [sorted(o) for o in f.run("b b c")]
    (7, [[True], [False], [True], [False]])
    """
    return explore_question(bodies_filter, initial, question, max_states=max_states,
                            labels=labels).filter


def answer(bodies_filter: BodiesFilter, word: str, initial: InitialSpec = ANY,
           question: str | Question | Callable[[BodiesState], Hashable] = "together"
           ) -> Hashable:
    """The answer to ``question`` after ``word``, without building the whole filter.

    Raises
    ------
    InconsistentWordError
        When the word is impossible from ``initial``.

    Examples
    --------
    >>> import beamfilter as bf
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 3)
    >>> [sorted(regions) for regions in answer(bodies, "b", "r1,r1,r1", "occupied")]
    [['r1', 'r2']]
    """
    q = _as_question(question, bodies_filter)
    return q(bodies_filter.final(word, initial))
