"""Reduction of incompletely specified Mealy machines (what KISS2 files hold).

The machine's input cubes are first split into *atoms*, the coarsest disjoint pieces of the input
space that every cube is a union of, so that each state has at most one transition per atom.
Outputs are cubes too: two states conflict on an atom when both specify a bit differently. From
there the search is the one of question filters (:mod:`~beamfilter.filters.reduction.cover`,
:mod:`~beamfilter.filters.reduction.greedy`, :mod:`~beamfilter.filters.reduction.sat`), and every
result passes :func:`verify_mealy`, a breadth-first search over pairs of states on the atoms of
both machines. See docs/bodies.md, "KISS2".
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from beamfilter.errors import Kiss2Error, MethodError, ReductionError
from beamfilter.filters.mealy import MealyMachine, Row, cube_intersection, cube_minus
from beamfilter.filters.pairs import StatePair, search_pairs
from beamfilter.filters.reduction.compatibility import Spec, propagate
from beamfilter.filters.reduction.cover import Cover, shrink
from beamfilter.filters.reduction.greedy import first_bounds, heuristic
from beamfilter.filters.reduction.questions import AUTO_EXACT_MAX_STATES, DEFAULT_TIME_LIMIT
from beamfilter.filters.reduction.sat import exact_search

__all__ = ["MealyReduction", "input_atoms", "reduce_mealy", "verify_mealy"]

Atom = tuple[str, ...]
"""Disjoint input cubes whose union is one atom."""


def input_atoms(cubes: Iterable[str], width: int) -> list[Atom]:
    """The atoms of a set of input cubes: disjoint pieces, each inside or outside every cube.

    Pieces outside every cube are dropped (no transition uses them).

    Examples
    --------
    >>> input_atoms(["1-", "-1"], 2)
    [('11',), ('10',), ('01',)]
    """
    distinct = list(dict.fromkeys(cubes))
    regions: list[list[str]] = [["-" * width]]
    for cube in distinct:
        refined: list[list[str]] = []
        for region in regions:
            inside = [p for p in (cube_intersection(q, cube) for q in region) if p is not None]
            outside = [p for q in region for p in cube_minus(q, cube)]
            refined.extend(r for r in (inside, outside) if r)
        regions = refined
    return [
        tuple(r) for r in regions
        if any(cube_intersection(r[0], c) == r[0] for c in distinct)
    ]


def _row_text(m: MealyMachine, r: Row) -> str:
    nxt = m.states[r.next] if r.next is not None else "*"
    return f"{r.inputs} {m.states[r.state]} {nxt} {r.outputs}".strip()


def _table(
    m: MealyMachine, atoms: Sequence[Atom]
) -> tuple[NDArray[np.intp], list[list[str | None]]]:
    """Per atom and state: the next state (``-1`` unspecified) and the output (``None``: no row).

    Raises
    ------
    Kiss2Error
        When two rows of one state overlap with different next states or outputs.
    """
    n = m.n_states
    nxt = np.full((len(atoms), n), -1, dtype=np.intp)
    out: list[list[str | None]] = [[None] * n for _ in atoms]
    source: dict[tuple[int, int], Row] = {}
    for r in m.rows:
        for a, atom in enumerate(atoms):
            if cube_intersection(atom[0], r.inputs) != atom[0]:
                continue
            prev = source.get((a, r.state))
            if prev is None:
                source[(a, r.state)] = r
                out[a][r.state] = r.outputs
                nxt[a, r.state] = -1 if r.next is None else r.next
                continue
            merged = cube_intersection(out[a][r.state] or "", r.outputs)
            clash_next = r.next is not None and nxt[a, r.state] not in (-1, r.next)
            if merged is None or clash_next:
                what = "next states" if clash_next else "outputs"
                where = f"line {prev.line}" if prev.line is not None else _row_text(m, prev)
                raise Kiss2Error(
                    r.line, _row_text(m, r),
                    f"overlaps {where} on input {atom[0]} in state {m.states[r.state]} with "
                    f"different {what} (the machine is not deterministic)",
                )
            out[a][r.state] = merged
            if r.next is not None:
                nxt[a, r.state] = r.next
    return nxt, out


def _conflicts(out: list[list[str | None]], n: int, width: int) -> NDArray[np.bool_]:
    """States that specify some output bit differently on some atom."""
    inc = np.zeros((n, n), dtype=bool)
    for row in out:
        care = np.zeros((n, width), dtype=bool)
        value = np.zeros((n, width), dtype=bool)
        for s, cube in enumerate(row):
            if cube is not None:
                bits = np.frombuffer(cube.encode(), dtype=np.uint8)
                care[s] = bits != ord("-")
                value[s] = bits == ord("1")
        for b in range(width):
            ones = care[:, b] & value[:, b]
            zeros = care[:, b] & ~value[:, b]
            inc |= ones[:, None] & zeros[None, :]
            inc |= zeros[:, None] & ones[None, :]
    return inc


def _reachable(m: MealyMachine) -> list[int]:
    succ: list[set[int]] = [set() for _ in m.states]
    for r in m.rows:
        if r.next is not None:
            succ[r.state].add(r.next)
    order = [m.initial]
    seen = {m.initial}
    for s in order:  # grows while iterating: a breadth-first queue
        for t in sorted(succ[s]):
            if t not in seen:
                seen.add(t)
                order.append(t)
    return order


@dataclass(frozen=True)
class MealyReduction:
    """The result of :func:`reduce_mealy`.

    Attributes
    ----------
    machine
        The reduced machine (reachable states only).
    states_before, states_after
        States of the original (unreachable ones included) and of :attr:`machine`.
    minimal
        Proven minimal (by the SAT search, or because the size meets the lower bound).
    method
        ``"exact"`` when the exact search was allowed and the result is proven minimal.
    lower_bound
        The best proven lower bound on the size of any reduction.
    relation
        Per original state, the reduced states that stand for it (empty if unreachable).
    """

    machine: MealyMachine
    states_before: int
    states_after: int
    minimal: bool
    method: Literal["exact", "heuristic"]
    lower_bound: int
    relation: tuple[frozenset[int], ...]


def reduce_mealy(
    m: MealyMachine,
    method: Literal["auto", "exact", "heuristic"] = "auto",
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> MealyReduction:
    """The smallest (or a small) machine with the same outputs wherever ``m`` specifies them.

    On every input sequence ``m`` defines (from its reset state), the result defines the same
    transitions and, on every output bit ``m`` specifies, the same output; elsewhere it may do
    anything. ``method`` and ``time_limit`` as for
    :func:`~beamfilter.filters.reduction.reduce_filter`.

    Raises
    ------
    Kiss2Error
        When two rows of one state overlap with different next states or outputs.

    Examples
    --------
    Two states that differ only where one of them does not care merge into one:

    >>> from beamfilter.io.kiss2 import parse_kiss2
    >>> m = parse_kiss2(".i 1\\n.o 1\\n0 a b 1\\n1 a a 0\\n0 b a -\\n1 b b 0\\n")
    >>> r = reduce_mealy(m)
    >>> r.states_after, r.minimal
    (1, True)
    """
    if method not in ("auto", "exact", "heuristic"):
        raise MethodError(method, known=("auto", "exact", "heuristic"))
    deadline = time.monotonic() + time_limit if time_limit is not None else None
    order = _reachable(m)
    new = {s: i for i, s in enumerate(order)}
    atoms = input_atoms((r.inputs for r in m.rows), m.n_inputs)
    nxt, out = _table(m, atoms)
    sub = np.asarray(order, dtype=np.intp)
    remap = np.full(m.n_states + 1, -1, dtype=np.intp)
    remap[sub] = np.arange(len(order))
    delta = remap[nxt[:, sub]]  # -1 stays -1 through remap's last entry
    out_sub = [[row[s] for s in order] for row in out]
    inc = propagate(_conflicts(out_sub, len(order), m.n_outputs), delta)
    spec = Spec(delta, inc, 0)

    want_exact = method == "exact" or (method == "auto" and len(order) <= AUTO_EXACT_MAX_STATES)
    # the exact search needs the bound less than a good start: one greedy order will do
    best, clique = first_bounds(spec, deadline, orders=1 if want_exact else 3)
    lower = max(len(clique), 1)
    minimal = best.n_classes <= lower
    if want_exact and not minimal:
        best, lower, minimal = exact_search(spec, clique, best, lower, deadline)
        if not minimal:  # out of time: the other greedy orders are cheap and may do better
            other = heuristic(spec, None, lower=lower)
            best = other if other.n_classes < best.n_classes else best
    shrunk, related = shrink(spec, best)
    machine = _machine(m, order, atoms, out_sub, shrunk)
    verify_mealy(m, machine)
    relation = tuple(
        frozenset(related.get(new[s], ())) if s in new else frozenset()
        for s in range(m.n_states)
    )
    return MealyReduction(
        machine=machine, states_before=m.n_states, states_after=machine.n_states,
        minimal=minimal or machine.n_states <= lower,
        method="exact" if method != "heuristic" and minimal else "heuristic",
        lower_bound=min(lower, machine.n_states), relation=relation,
    )


def _machine(m: MealyMachine, order: Sequence[int], atoms: Sequence[Atom],
             out: list[list[str | None]], cover: Cover) -> MealyMachine:
    """The reduced machine of a shrunk cover (classes numbered breadth-first from 0)."""
    names: list[str] = []
    taken: set[str] = set()
    for members in cover.members:
        base = m.states[order[members[0]]]
        name, j = base, 1
        while name in taken:
            j += 1
            name = f"{base}.{j}"
        taken.add(name)
        names.append(name)
    rows: list[Row] = []
    for c, members in enumerate(cover.members):
        for a, atom in enumerate(atoms):
            cubes = [o for s in members if (o := out[a][s]) is not None]
            if not cubes:
                continue
            merged = cubes[0]
            for cube in cubes[1:]:
                merged = cube_intersection(merged, cube) or merged  # compatible: never None
            d = int(cover.succ[c, a])
            rows.extend(Row(piece, c, d if d >= 0 else None, merged) for piece in atom)
    return MealyMachine(m.n_inputs, m.n_outputs, tuple(names), cover.initial, tuple(rows),
                        comments=m.comments)


def verify_mealy(original: MealyMachine, reduced: MealyMachine) -> None:
    """Check that ``reduced`` does what ``original`` specifies on every sequence it defines.

    A breadth-first search over pairs (original state, reduced state) from the reset states, on
    the atoms of both machines' input cubes together, so that it depends on neither machine's
    own splitting.

    Raises
    ------
    ReductionError
        Naming the failure, with a shortest failing input sequence (one cube per input).
    """
    if (original.n_inputs, original.n_outputs) != (reduced.n_inputs, reduced.n_outputs):
        raise ReductionError("the machines have different numbers of input or output bits")
    atoms = input_atoms([r.inputs for r in (*original.rows, *reduced.rows)], original.n_inputs)
    n1, o1 = _table(original, atoms)
    n2, o2 = _table(reduced, atoms)

    def moves(pair: StatePair) -> Iterator[tuple[str, StatePair | str]]:
        s, c = pair
        for a, atom in enumerate(atoms):
            want = o1[a][s]
            if want is None:
                continue
            got = o2[a][c]
            if got is None:
                yield atom[0], (f"the reduced machine has no transition from "
                                f"{reduced.states[c]} on {atom[0]}, which "
                                f"{original.states[s]} has")
                return
            if any(w != "-" and w != g for w, g in zip(want, got, strict=True)):
                yield atom[0], f"outputs differ: original {want}, reduced {got}"
                return
            t = int(n1[a, s])
            if t < 0:
                continue
            d = int(n2[a, c])
            if d < 0:
                yield atom[0], (f"the reduced machine leaves the next state of "
                                f"{reduced.states[c]} on {atom[0]} unspecified")
                return
            yield atom[0], (t, d)

    found = search_pairs((original.initial, reduced.initial), moves)
    if found.problem is not None:
        raise ReductionError(found.problem, found.word)
