"""The exact search's second phase (``reduction/strong.py``): a fresh solver per size with
symmetry breaking, automorphisms and simulation.

The phase only starts when one size has taken a second of the first phase, which no small
machine does; these tests start it at once (``strong_phase_only``) and hold its minima against
the plain exhaustive searches of ``test_reduction`` and ``test_kiss2``, which share no code with
the solver.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Iterator
from contextlib import contextmanager
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from test_kiss2 import random_machine, smallest_machine
from test_reduction import (
    OVERLAP_JSON,
    exists_smaller,
    fig11_filter,
    in_room,
    partial_moore,
    random_filter,
)

import beamfilter.filters.reduction.sat as sat_module
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.reduction import reduce_filter, reduce_mealy, verify_mealy
from beamfilter.filters.reduction.compatibility import Spec
from beamfilter.filters.reduction.greedy import first_bounds
from beamfilter.filters.reduction.questions import moore_quotient
from beamfilter.filters.reduction.strong import StrongSolver, automorphisms, simulation


@contextmanager
def strong_phase_only() -> Iterator[list[int]]:
    """Every size the exact search asks goes to the second phase; yields the sizes asked."""
    asked: list[int] = []
    solve = StrongSolver.solve

    def counted(self: StrongSolver, k: int) -> object:
        asked.append(k)
        return solve(self, k)

    with mock.patch.object(sat_module, "HARD_AFTER", -1.0), \
            mock.patch.object(StrongSolver, "solve", counted):
        yield asked


def ring(m: int, n: int) -> QuestionFilter:
    """"Are all n bodies together?" in a ring of m rooms, bodies starting in room 0."""
    beams = {chr(ord("a") + i): (i, (i + 1) % m) for i in range(m)}

    def step(info: frozenset[tuple[int, ...]], y: str) -> frozenset[tuple[int, ...]] | None:
        u, w = beams[y]
        out = set()
        for v in info:
            for src, dst in ((u, w), (w, u)):
                if v[src]:
                    x = list(v)
                    x[src] -= 1
                    x[dst] += 1
                    out.add(tuple(x))
        return frozenset(out) or None

    start = frozenset({tuple(n if r == 0 else 0 for r in range(m))})
    f, _ = QuestionFilter.explore(start, tuple(beams), step,
                                  lambda info: frozenset(max(v) == n for v in info))
    return f


# -- the minimum is unchanged --------------------------------------------------------------------


@given(partial_moore(max_states=5, alphabets=(("a",), ("a", "b"))))
@settings(max_examples=80, deadline=None)
def test_second_phase_is_minimal_by_exhaustive_search(f: QuestionFilter) -> None:
    with strong_phase_only():
        r = reduce_filter(f, "exact", time_limit=None)
    assert r.minimal and r.lower_bound == r.states_after
    assert exists_smaller(f, r.states_after)
    if r.states_after > 1:
        assert not exists_smaller(f, r.states_after - 1)


def test_second_phase_on_searched_machines_matches_exhaustive_search() -> None:
    # Seeded machines with three observations, kept only where the heuristic does not meet the
    # clique, so the phase has sizes to answer.
    rng = np.random.default_rng(5)
    searched = 0
    for _ in range(3000):
        f = random_filter(rng, int(rng.integers(5, 8)), ("a", "b", "c"), 0.35, 2)
        best, clique = first_bounds(moore_quotient(f)[0], None, orders=1)
        if best.n_classes <= len(clique):
            continue
        with strong_phase_only() as asked:
            r = reduce_filter(f, "exact", time_limit=None)
        assert asked and r.minimal
        assert exists_smaller(f, r.states_after)
        assert not exists_smaller(f, r.states_after - 1)
        searched += 1
        if searched == 25:
            break
    assert searched == 25


def test_rings_keep_their_minimum_with_automorphisms() -> None:
    # Ring filters have a reflection (it fixes room 0), so the lex-leader clauses are in play;
    # the first phase, without them, gives the minimum to compare with.
    searched = 0
    for m, n in [(3, 2), (4, 2), (5, 2), (6, 2), (4, 3)]:
        f = ring(m, n)
        assert automorphisms(moore_quotient(f)[0]), (m, n)
        plain = reduce_filter(f, "exact", time_limit=None)
        with strong_phase_only() as asked:
            strong = reduce_filter(f, "exact", time_limit=None)
        assert strong.minimal and plain.minimal
        assert strong.states_after == plain.states_after, (m, n)
        searched += len(asked)
    assert searched >= 4


def mirrored(g: QuestionFilter) -> QuestionFilter:
    """A root whose ``a`` leads to a copy of ``g`` and ``b`` to a copy with ``a``, ``b`` swapped.

    Swapping the copies (and ``a`` with ``b``) is an automorphism that fixes the root.
    """
    n = g.n_states
    swap = {"a": "b", "b": "a", "c": "c"}
    t = {(0, "a"): 1 + g.initial, (0, "b"): 1 + n + g.initial}
    for (s, y), u in g.transitions.items():
        t[(1 + s, y)] = 1 + u
        t[(1 + n + s, swap[y])] = 1 + n + u
    return QuestionFilter(initial=0, alphabet=("a", "b", "c"), transitions=t,
                          outputs=(2, *g.outputs, *g.outputs))


def test_mirrored_machines_keep_their_minimum() -> None:
    # Machines with an automorphism where the search has work to do: the lex-leader clauses
    # must keep a minimum cover (a strict "u < g·u" loses it on some of these).
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(2000):
        f = mirrored(random_filter(rng, int(rng.integers(3, 5)), ("a", "b", "c"), 0.35, 2))
        spec = moore_quotient(f)[0]
        best, clique = first_bounds(spec, None, orders=1)
        if best.n_classes <= len(clique) or not automorphisms(spec):
            continue
        plain = reduce_filter(f, "exact", time_limit=None)
        with strong_phase_only() as asked:
            strong = reduce_filter(f, "exact", time_limit=None)
        assert asked and strong.minimal and plain.minimal
        assert strong.states_after == plain.states_after
        checked += 1
        if checked == 40:
            break
    assert checked == 40


def test_fig11_minimum_with_the_second_phase() -> None:
    f, _ = fig11_filter(in_room(0))
    with strong_phase_only():
        r = reduce_filter(f, "exact", time_limit=None)
    assert (r.states_after, r.minimal) == (4, True)


def test_mealy_machines_keep_their_minimum() -> None:
    # Mealy machines carry their outputs on transitions: (D) comes from the incompatibilities.
    rng = random.Random(7)
    for _ in range(40):
        m = random_machine(rng)
        with strong_phase_only():
            r = reduce_mealy(m, "exact", time_limit=None)
        assert r.minimal and smallest_machine(m) == r.states_after
        verify_mealy(m, r.machine)


# -- the machine facts it relies on -------------------------------------------------------------


def commutes(spec: Spec, pi: list[int]) -> bool:
    """Some input permutation makes ``pi`` commute with the moves (by trying them all)."""
    d = spec.delta
    for sigma in itertools.permutations(range(spec.n_symbols)):
        if all((d[y, s] < 0 and d[sigma[y], pi[s]] < 0)
               or (d[y, s] >= 0 and d[sigma[y], pi[s]] == pi[d[y, s]])
               for y in range(spec.n_symbols) for s in range(spec.n_states)):
            return True
    return False


@given(partial_moore(max_states=6))
@settings(max_examples=60, deadline=None)
def test_automorphisms_are_exactly_those_of_a_brute_force(f: QuestionFilter) -> None:
    spec = moore_quotient(f)[0]
    n = spec.n_states
    found = {tuple(p.tolist()) for p in automorphisms(spec)}
    truth = set()
    for pi in itertools.permutations(range(n)):
        if pi[spec.initial] != spec.initial or pi == tuple(range(n)):
            continue
        if (spec.inc[np.ix_(pi, pi)] == spec.inc).all() and commutes(spec, list(pi)):
            truth.add(pi)
    assert found == truth


def test_a_ring_has_its_reflection() -> None:
    spec = moore_quotient(ring(5, 2))[0]
    autos = automorphisms(spec)
    assert len(autos) == 1 and commutes(spec, autos[0].tolist())


def simulated_by_pairs(f: QuestionFilter, s: int, t: int) -> bool:
    """Does every word defined from ``s`` run from ``t`` too, with the same outputs?

    A forward search over the pairs the common words reach, checking each pair locally.
    """
    seen = {(s, t)}
    todo = [(s, t)]
    while todo:
        p, q = todo.pop()
        if f.outputs[p] != f.outputs[q]:
            return False
        for y, p2 in f.successors(p).items():
            q2 = f.successors(q).get(y)
            if q2 is None:
                return False
            if (p2, q2) not in seen:
                seen.add((p2, q2))
                todo.append((p2, q2))
    return True


@given(partial_moore(max_states=6))
@settings(max_examples=80, deadline=None)
def test_simulation_is_inclusion_of_behaviours(f: QuestionFilter) -> None:
    spec, _, rep = moore_quotient(f)
    sim = simulation(spec)
    states = rep.tolist()
    for i, j in itertools.product(range(len(states)), repeat=2):
        assert sim[i, j] == simulated_by_pairs(f, states[i], states[j]), (i, j)


@pytest.mark.slow
def test_ring_of_nine_rooms_is_proven_minimal() -> None:
    # The instance the first phase (and MeMin) cannot settle: 46 states after the quotient, a
    # clique of 9, a minimum of 13. That 12 classes do not suffice was also shown by the plain
    # encoding alone, whole, given to CaDiCaL (about 50 s), independently of these clauses.
    with strong_phase_only() as asked:
        r = reduce_filter(ring(9, 2), "exact", time_limit=None)
    assert (r.states_after, r.minimal, r.lower_bound) == (13, True, 13)
    assert 12 in asked


def test_a_partition_attempt_that_runs_long_keeps_the_cover() -> None:
    # After an easy search a partition of the minimum size is looked for; if that attempt runs
    # past the first phase's time for one size, the overlapping cover found stands (it used to
    # escape as an error).
    f = QuestionFilter.from_json(OVERLAP_JSON)
    solve = sat_module.CoverSolver.solve

    def slow_partitions(self: sat_module.CoverSolver, k: int, *, partition: bool = False
                        ) -> object:
        if partition:
            raise sat_module.Hard
        return solve(self, k, partition=partition)

    with mock.patch.object(sat_module.CoverSolver, "solve", slow_partitions):
        r = reduce_filter(f, "exact")
    assert (r.states_after, r.minimal, r.is_partition) == (7, True, False)
