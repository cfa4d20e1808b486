"""Incompletely specified Mealy machines, as KISS2 files describe them.

A :class:`MealyMachine` is a list of rows ``(input cube, state, next state, output cube)``:
inputs and outputs are strings over ``0``, ``1`` and ``-`` (don't care), a next state may be
unspecified (``None``). This is the model of the LGSynth91 KISS2 format that SIS, ABC, STAMINA
and MeMin read (:mod:`beamfilter.io.kiss2` reads and writes it). A question filter, a partial
Moore machine, becomes one with the same minimum through :func:`mealy_from_filter`
(docs/bodies.md, "KISS2").
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

from beamfilter.errors import InvalidFilterError
from beamfilter.filters.automaton import QuestionFilter, format_output

__all__ = ["MealyMachine", "Row", "cube_intersection", "cube_minus", "mealy_from_filter"]


@dataclass(frozen=True)
class Row:
    """One transition: on ``inputs`` in ``state``, go to ``next`` (``None``: unspecified)."""

    inputs: str
    state: int
    next: int | None
    outputs: str
    line: int | None = field(default=None, compare=False)
    """The 1-based line of the file it came from, if any (for error messages)."""


@dataclass(frozen=True)
class MealyMachine:
    """An incompletely specified Mealy machine.

    Attributes
    ----------
    n_inputs, n_outputs
        Input and output bits.
    states
        State names; states are numbered by their position.
    initial
        The reset state.
    rows
        The transitions, in file order.
    comments
        Free text kept with the machine (``#`` lines in KISS2).

    Examples
    --------
    >>> m = MealyMachine(1, 1, ("s0", "s1"), 0,
    ...                  (Row("0", 0, 1, "1"), Row("1", 1, None, "-")))
    >>> m.n_states, len(m.rows)
    (2, 2)
    """

    n_inputs: int
    n_outputs: int
    states: tuple[str, ...]
    initial: int
    rows: tuple[Row, ...]
    comments: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.states)
        if not 0 <= self.initial < max(n, 1):
            raise InvalidFilterError("initial", f"state {self.initial} is out of range")
        for r in self.rows:
            if len(r.inputs) != self.n_inputs or len(r.outputs) != self.n_outputs:
                raise InvalidFilterError("rows", f"row {r} does not match {self.n_inputs} "
                                         f"inputs and {self.n_outputs} outputs")
            if not 0 <= r.state < n or (r.next is not None and not 0 <= r.next < n):
                raise InvalidFilterError("rows", f"row {r} names a state out of range")

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.states)


def cube_intersection(a: str, b: str) -> str | None:
    """The common part of two cubes, ``None`` if they are disjoint.

    >>> cube_intersection("1-0", "-10"), cube_intersection("1--", "0--")
    ('110', None)
    """
    out = []
    for x, y in zip(a, b, strict=True):
        if x == "-":
            out.append(y)
        elif y == "-" or x == y:
            out.append(x)
        else:
            return None
    return "".join(out)


def cube_minus(a: str, b: str) -> list[str]:
    """``a`` without ``b``, as disjoint cubes.

    >>> cube_minus("--", "11")
    ['0-', '10']
    """
    if cube_intersection(a, b) is None:
        return [a]
    out = []
    cur = list(a)
    for i, y in enumerate(b):
        if y != "-" and cur[i] == "-":
            piece = cur.copy()
            piece[i] = "1" if y == "0" else "0"
            out.append("".join(piece))
            cur[i] = y
    return out


def _bits(value: int, width: int) -> str:
    return format(value, f"0{width}b") if width else ""


def mealy_from_filter(f: QuestionFilter,
                      answers: Sequence[Hashable] | None = None) -> MealyMachine:
    """A question filter as a KISS2 Mealy machine with the same minimum.

    Observation ``i`` becomes the input code ``i`` in binary and outputs don't care; one more
    input, the *query* (the next code), loops on every state and outputs the code of the state's
    answer (its position in ``answers``; default: the answers in order of first appearance).
    Comments record both codings.

    Examples
    --------
    >>> f = QuestionFilter(initial=0, alphabet=("a", "b"),
    ...                    transitions={(0, "a"): 1, (1, "b"): 0}, outputs=("no", "yes"))
    >>> [(r.inputs, r.state, r.next, r.outputs) for r in mealy_from_filter(f).rows]
    [('00', 0, 1, '-'), ('10', 0, 0, '0'), ('01', 1, 0, '-'), ('10', 1, 1, '1')]
    """
    codes: dict[Hashable, int] = {}
    for out in (*(answers or ()), *f.outputs):
        codes.setdefault(out, len(codes))
    i_bits = max(1, math.ceil(math.log2(len(f.alphabet) + 1)))
    o_bits = max(1, math.ceil(math.log2(max(len(codes), 1))))
    query = _bits(len(f.alphabet), i_bits)
    index = {y: i for i, y in enumerate(f.alphabet)}
    rows = []
    for s in range(f.n_states):
        for y, t in sorted(f.successors(s).items(), key=lambda kv: index[kv[0]]):
            rows.append(Row(_bits(index[y], i_bits), s, t, "-" * o_bits))
        rows.append(Row(query, s, s, _bits(codes[f.outputs[s]], o_bits)))
    comments = (
        "question filter in the query-input encoding (docs/bodies.md, KISS2)",
        *(f"input {_bits(i, i_bits)} = observation {y}" for i, y in enumerate(f.alphabet)),
        f"input {query} = query",
        *(f"output {_bits(code, o_bits)} = answer {format_output(a)}"
          for a, code in codes.items()),
    )
    return MealyMachine(
        n_inputs=i_bits, n_outputs=o_bits,
        states=tuple(f"s{s}" for s in range(f.n_states)),
        initial=f.initial, rows=tuple(rows), comments=comments,
    )
