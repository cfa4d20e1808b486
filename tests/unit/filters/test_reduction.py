"""Filter reduction: Hopcroft baseline, exact (SAT) and heuristic reduction, verification.

The paper's Fig. 11 question filter is built here from first principles (no geometry): a ring of
three rooms r1, r2, r3 split by three undirected beams, a between r1 and r2, b between r2 and r3,
c between r3 and r1; two unlabelled bodies start together; the information state is the set of
possible occupancy vectors and the output the set of possible answers to "together?".
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from collections.abc import Hashable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamfilter.errors import ReductionError
from beamfilter.filters.automaton import IMPOSSIBLE, QuestionFilter
from beamfilter.filters.reduction import (
    Reduction,
    hopcroft_minimize,
    incompatibility_matrix,
    reduce_filter,
    verify_reduction,
)
from beamfilter.filters.reduction.questions import moore_quotient

T = frozenset({True})
F = frozenset({False})

# -- the paper's Fig. 11, from first principles -------------------------------------------------

ROOMS = ("r1", "r2", "r3")
BEAMS = {"a": (0, 1), "b": (1, 2), "c": (2, 0)}

Occupancy = tuple[int, ...]
Info = frozenset[Occupancy]


def crossings(v: Occupancy, beam: str) -> set[Occupancy]:
    """Occupancies after one body crosses ``beam`` (either way: the beam is undirected)."""
    out = set()
    for src, dst in (BEAMS[beam], BEAMS[beam][::-1]):
        if v[src]:
            w = list(v)
            w[src] -= 1
            w[dst] += 1
            out.add(tuple(w))
    return out


def together(info: Info) -> frozenset[bool]:
    return frozenset(max(v) == 2 for v in info)


def fig11_filter(start: Info) -> tuple[QuestionFilter, list[Info]]:
    """Breadth-first over the information states reachable from ``start``."""
    index = {start: 0}
    infos = [start]
    transitions = {}
    queue = deque([start])
    while queue:
        info = queue.popleft()
        for y in BEAMS:
            nxt = frozenset(w for v in info for w in crossings(v, y))
            if not nxt:
                continue  # impossible observation: no transition
            if nxt not in index:
                index[nxt] = len(infos)
                infos.append(nxt)
                queue.append(nxt)
            transitions[(index[info], y)] = index[nxt]
    f = QuestionFilter(
        initial=0,
        alphabet=tuple(BEAMS),
        transitions=transitions,
        outputs=tuple(together(i) for i in infos),
        state_labels=tuple(
            "{" + ", ".join("+".join(f"{ROOMS[r]}*{v[r]}" for r in range(3) if v[r])
                            for v in sorted(i)) + "}"
            for i in infos
        ),
    )
    return f, infos


def in_room(r: int) -> Info:
    return frozenset({tuple(2 if k == r else 0 for k in range(3))})


SOMEWHERE_TOGETHER: Info = frozenset().union(*(in_room(r) for r in range(3)))


def paper_fig11b() -> QuestionFilter:
    """Fig. 11(b): T -x-> D_x, D_x -x-> T, D_x -y-> D_z with z the third beam."""
    beams = tuple(BEAMS)
    t = {(0, x): 1 + i for i, x in enumerate(beams)}
    for i, x in enumerate(beams):
        t[(1 + i, x)] = 0
        for y in beams:
            if y != x:
                (z,) = set(beams) - {x, y}
                t[(1 + i, y)] = 1 + beams.index(z)
    return QuestionFilter(initial=0, alphabet=beams, transitions=t, outputs=(T, F, F, F))


def beam_between(v: Occupancy) -> str:
    rooms = {r for r in range(3) if v[r]}
    (beam,) = (y for y, ends in BEAMS.items() if set(ends) == rooms)
    return beam


@pytest.mark.parametrize("room", [0, 1, 2])
def test_fig11_known_room_reduces_to_four_states(room: int) -> None:
    f, infos = fig11_filter(in_room(room))
    assert f.n_states == 7
    r = reduce_filter(f, "exact")
    assert (r.states_after, r.minimal, r.method) == (4, True, "exact")
    assert r.lower_bound == 4 and r.states_before == 7 and r.is_partition
    # The baseline keeps states that differ only in which beams are possible.
    n_hop, hop = hopcroft_minimize(f)
    assert n_hop > 4 and hop.outputs.count(IMPOSSIBLE) == 1
    assert hopcroft_minimize(f).without_dead().n_states > 4
    # The reduced filter is the paper's Fig. 11(b), up to renaming.
    assert r.filter.is_equivalent(paper_fig11b())
    # And its states mean what the paper says: T, or apart with beam x between the bodies.
    reduced = r.filter
    assert reduced.outputs[reduced.initial] == T
    for s, info in enumerate(infos):
        c = r.mapping[s]
        assert c is not None
        if together(info) == T:
            assert c == reduced.initial
        else:
            (beam,) = {beam_between(v) for v in info}
            assert c == reduced.step(reduced.initial, beam)
    assert reduce_filter(f).states_after == 4  # "auto" too


def test_fig11_together_somewhere_is_already_minimal_for_hopcroft() -> None:
    f, _ = fig11_filter(SOMEWHERE_TOGETHER)
    hop = hopcroft_minimize(f)
    assert hop.dead_state is None and hop.n_states == 4
    r = reduce_filter(f, "exact")
    assert r.states_after == 4 and r.minimal
    assert r.filter.is_equivalent(paper_fig11b())


def test_fig11_heuristic_is_enough_and_labels_are_kept() -> None:
    f, _ = fig11_filter(in_room(0))
    r = reduce_filter(f, "heuristic")
    assert r.states_after == 4 and r.minimal and r.method == "heuristic"
    assert r.filter.state_labels is not None
    assert r.filter.state_labels[0].startswith("{r1*2}")


# -- Hopcroft ---------------------------------------------------------------------------------


def test_hopcroft_on_a_complete_machine_is_classic_minimisation() -> None:
    # Counts crossings modulo 3 with a redundant copy of every state.
    f = QuestionFilter(
        initial=0,
        alphabet=("a",),
        transitions={(s, "a"): (s + 1) % 6 for s in range(6)},
        outputs=(0, 1, 2, 0, 1, 2),
    )
    n, m = hopcroft_minimize(f)
    assert n == 3 and m.outputs == (0, 1, 2) and hopcroft_minimize(f).dead_state is None
    assert m.is_equivalent(f)


def test_hopcroft_ignores_unreachable_states_and_adds_one_dead_state() -> None:
    f = QuestionFilter(
        initial=1,
        alphabet=("a", "b"),
        transitions={(1, "a"): 2, (2, "b"): 1, (0, "a"): 0},
        outputs=("u", "x", "x"),
    )
    res = hopcroft_minimize(f)
    assert res.n_states == 3 and res.dead_state == 2
    assert res.filter.outputs == ("x", "x", IMPOSSIBLE)
    assert len(res.filter.transitions) == 3 * 2  # complete
    # Strictly equivalent once the dead state's IMPOSSIBLE outputs are taken as rejections.
    assert res.without_dead().is_equivalent(f)


# -- compatibility and verification ------------------------------------------------------------


def test_incompatibility_matrix_propagates_backwards() -> None:
    # 0 and 1 agree on output but a leads to 2 and 3, which disagree; 4 is compatible with both
    # because its only observation is b.
    f = QuestionFilter(
        initial=0,
        alphabet=("a", "b"),
        transitions={(0, "a"): 2, (1, "a"): 3, (4, "b"): 2},
        outputs=("x", "x", "y", "z", "x"),
    )
    inc = incompatibility_matrix(f)
    assert inc.dtype == np.bool_ and (inc == inc.T).all() and not inc.diagonal().any()
    assert inc[0, 1] and not inc[0, 4] and not inc[1, 4] and inc[2, 3]


def two_state_parity() -> tuple[QuestionFilter, QuestionFilter]:
    f = QuestionFilter(
        initial=0,
        alphabet=("a", "b"),
        transitions={(0, "a"): 1, (1, "a"): 2, (1, "b"): 2, (2, "a"): 3, (2, "b"): 3,
                     (3, "a"): 0},
        outputs=("even", "odd", "even", "odd"),
    )
    g = QuestionFilter(
        initial=0,
        alphabet=("a", "b"),
        transitions={(0, "a"): 1, (0, "b"): 1, (1, "a"): 0, (1, "b"): 0},
        outputs=("even", "odd"),
    )
    return f, g


def test_verify_reduction_accepts_a_correct_reduction_in_every_mapping_form() -> None:
    f, g = two_state_parity()
    verify_reduction(f, g, [0, 1, 0, 1])
    verify_reduction(f, g, {0: 0, 1: 1, 2: 0, 3: 1})
    verify_reduction(f, g, [{0}, {1}, frozenset({0}), (1,)])
    verify_reduction(f, g, [0, 1, 0, 1], max_length=3)


@pytest.mark.parametrize(
    ("mapping", "needle"),
    [
        ([0, 1, 0], "reachable original state 3 is not mapped"),
        ([1, 0, 1, 0], "does not stand for the original initial state"),
        ([0, 1, 0, 5], "out of range"),
        ([0, 0, 0, 1], "output 'odd'"),
        ([{0, 1}, 1, 0, 1], "output"),
    ],
)
def test_verify_reduction_rejects_bad_mappings(mapping: list[object], needle: str) -> None:
    f, g = two_state_parity()
    with pytest.raises(ReductionError, match=None) as info:
        verify_reduction(f, g, mapping)  # type: ignore[arg-type]
    assert needle in str(info.value)


def test_verify_reduction_finds_behavioural_failures_with_a_word() -> None:
    f, _ = two_state_parity()
    missing = QuestionFilter(
        initial=0, alphabet=("a", "b"), transitions={(0, "a"): 1, (1, "a"): 0},
        outputs=("even", "odd"),
    )
    with pytest.raises(ReductionError, match="no 'b' transition") as info:
        verify_reduction(f, missing, [0, 1, 0, 1])
    assert info.value.word is None  # structural: no word
    with pytest.raises(ReductionError, match="rejects an observation 'b'") as info:
        verify_reduction(f, missing)
    assert info.value.word == ("a", "b")
    wrong = QuestionFilter(
        initial=0, alphabet=("a", "b"),
        transitions={(0, "a"): 1, (0, "b"): 1, (1, "a"): 0, (1, "b"): 1},
        outputs=("even", "odd"),
    )
    with pytest.raises(ReductionError, match="does not stand for"):
        verify_reduction(f, wrong, [0, 1, 0, 1])
    with pytest.raises(ReductionError, match="outputs differ") as info:
        verify_reduction(f, wrong)
    assert info.value.word == ("a", "b")
    assert "(word: a b)" in str(info.value)
    verify_reduction(f, wrong, max_length=1)  # the failure needs two observations


# -- reduce_filter on fixed examples -----------------------------------------------------------

# Found by random search: the minimum needs overlapping classes (original state 2 stands for two
# reduced states); the best partition has 8 states.
OVERLAP_JSON = (
    '{"initial": 0, "alphabet": ["a", "b", "c"], "outputs": [2, 2, 0, 0, 2, 0, 0, 2, 0, 1, 0],'
    ' "transitions": [[0, "a", 10], [0, "c", 6], [1, "c", 9], [2, "b", 8], [3, "b", 9],'
    ' [3, "c", 9], [4, "b", 1], [4, "c", 2], [5, "a", 2], [5, "c", 10], [6, "c", 2],'
    ' [8, "a", 4], [8, "b", 3], [8, "c", 3], [9, "b", 5], [10, "a", 3], [10, "c", 8]]}'
)


def test_minimum_with_overlapping_classes() -> None:
    f = QuestionFilter.from_json(OVERLAP_JSON)
    r = reduce_filter(f, "exact")
    assert r.states_after == 7 and r.minimal and not r.is_partition
    split = [s for s, cs in enumerate(r.relation) if len(cs) > 1]
    assert split and all(r.mapping[s] == min(r.relation[s]) for s in split)
    assert r.relation[7] == frozenset() and r.mapping[7] is None  # state 7 is unreachable
    verify_reduction(f, r.filter, r.relation)
    with pytest.raises(ReductionError):
        verify_reduction(f, r.filter, r.mapping)  # the lowest class alone is not a simulation
    assert_agrees_on_accepted_words(f, r.filter, 6)
    h = reduce_filter(f, "heuristic")
    assert h.states_after == 8 and h.is_partition and not h.minimal


def test_time_limit_returns_the_heuristic_unproven() -> None:
    f = QuestionFilter.from_json(OVERLAP_JSON)
    r = reduce_filter(f, "exact", time_limit=0)
    assert r.states_after == 8 and not r.minimal and r.method == "heuristic"
    assert r.lower_bound < 8
    assert_agrees_on_accepted_words(f, r.filter, 6)


def test_method_and_time_limit_are_checked() -> None:
    f, _ = two_state_parity()
    with pytest.raises(ValueError, match="unknown method 'best'"):
        reduce_filter(f, "best")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="non-negative"):
        reduce_filter(f, time_limit=-1)


def test_docstring_example_and_result_fields() -> None:
    f, g = two_state_parity()
    r = reduce_filter(f, "exact")
    assert isinstance(r, Reduction)
    assert r.filter.is_equivalent(g)
    assert (r.states_before, r.states_after, r.mapping) == (4, 2, (0, 1, 0, 1))
    assert r.relation == (frozenset({0}), frozenset({1}), frozenset({0}), frozenset({1}))
    assert hopcroft_minimize(f).n_states == 5


def test_single_state_and_no_transitions() -> None:
    f = QuestionFilter(initial=0, alphabet=("a",), transitions={}, outputs=(T,))
    r = reduce_filter(f)
    assert r.states_after == 1 and r.minimal and dict(r.filter.transitions) == {}
    assert hopcroft_minimize(f).n_states == 2


def test_large_filter_heuristic_is_fast_and_valid() -> None:
    f = random_filter(np.random.default_rng(7), 400, ("a", "b", "c"), 0.3, 2)
    start = time.monotonic()
    r = reduce_filter(f, "heuristic")
    assert time.monotonic() - start < 10
    hop = hopcroft_minimize(f).without_dead().n_states
    assert r.states_after <= hop < f.n_states
    assert r.lower_bound <= r.states_after


def test_auto_improves_on_the_heuristic_within_its_time_limit() -> None:
    f = random_filter(np.random.default_rng(3), 40, ("a", "b", "c"), 0.3, 2)
    h = reduce_filter(f, "heuristic")
    a = reduce_filter(f, "auto", time_limit=20)
    assert a.minimal and a.method == "exact"
    assert a.states_after < h.states_after


# -- random partial Moore machines -------------------------------------------------------------


def random_filter(
    rng: np.random.Generator, n: int, alphabet: tuple[str, ...], p: float, n_outputs: int
) -> QuestionFilter:
    """All states reachable (a random spanning tree), then extra transitions with probability p."""
    transitions: dict[tuple[int, str], int] = {}
    for s in range(1, n):
        while True:
            key = (int(rng.integers(s)), alphabet[int(rng.integers(len(alphabet)))])
            if key not in transitions:
                transitions[key] = s
                break
    for s in range(n):
        for y in alphabet:
            if (s, y) not in transitions and rng.random() < p:
                transitions[(s, y)] = int(rng.integers(n))
    outputs = tuple(int(o) for o in rng.integers(n_outputs, size=n))
    return QuestionFilter(initial=0, alphabet=alphabet, transitions=transitions, outputs=outputs)


def nerode_blocks(f: QuestionFilter) -> list[int]:
    """Moore's refinement in plain Python, an impossible observation counting as a dead state."""
    block = {s: f.outputs[s] for s in range(f.n_states)}
    while True:
        keys = {s: (block[s], *(block.get(f.transitions.get((s, y)), "dead") for y in f.alphabet))
                for s in range(f.n_states)}
        ids: dict[object, int] = {}
        new = {s: ids.setdefault(k, len(ids)) for s, k in keys.items()}
        if len(ids) == len(set(block.values())):
            return [new[s] for s in range(f.n_states)]
        block = new


@pytest.mark.parametrize(("n", "symbols"), [(30, 3), (255, 8)])
def test_moore_quotient_merges_exactly_the_nerode_equivalent_states(n: int, symbols: int) -> None:
    rng = np.random.default_rng(n)
    letters = tuple("abcdefgh"[:symbols])
    f = random_filter(rng, n, letters, 0.3, 2)
    if n == 255:
        # 256 = 2^8 values per column, 8 columns: packed without ranking midway, the output
        # column would be shifted out of 64 bits, and two states with no moves but different
        # outputs (there are, with this seed) would share a signature
        stuck = [s for s in range(n) if not any((s, y) in f.transitions for y in letters)]
        assert len({f.outputs[s] for s in stuck}) == 2
    spec, state_block, _ = moore_quotient(f)
    expected = nerode_blocks(f)
    same = {(p, q) for p in range(n) for q in range(n) if state_block[p] == state_block[q]}
    assert same == {(p, q) for p in range(n) for q in range(n) if expected[p] == expected[q]}
    assert spec.n_states == len(set(expected)) and state_block[f.initial] == 0


@st.composite
def partial_moore(
    draw: st.DrawFn, max_states: int = 7, alphabets: tuple[tuple[str, ...], ...] | None = None
) -> QuestionFilter:
    n = draw(st.integers(1, max_states))
    alphabet = draw(st.sampled_from(alphabets or (("a",), ("a", "b"), ("a", "b", "c"))))
    transitions = {}
    spine = draw(st.booleans())
    if spine:
        # A spanning tree from state 0 keeps every state reachable, so the machine is not
        # trimmed down to a handful of states before the reduction even starts.
        for s in range(1, n):
            key = (draw(st.integers(0, s - 1)), draw(st.sampled_from(alphabet)))
            transitions.setdefault(key, s)
    for s in range(n):
        for y in alphabet:
            t = draw(st.none() | st.none() | st.integers(0, n - 1))  # mostly don't-cares
            if t is not None:
                transitions.setdefault((s, y), t)
    outputs = tuple(draw(st.sampled_from([T, F, frozenset({True, False})])) for _ in range(n))
    return QuestionFilter(
        initial=0 if spine else draw(st.integers(0, n - 1)),
        alphabet=alphabet,
        transitions=transitions,
        outputs=outputs,
    )


def distinguished_pairs(f: QuestionFilter) -> set[tuple[int, int]]:
    """Pairs some word possible from both leads to different outputs: a forward search from
    each pair over the moves both states have, independent of ``propagate``."""
    found = set()
    for p, q in itertools.combinations(range(f.n_states), 2):
        seen, queue = {(p, q)}, deque([(p, q)])
        while queue:
            a, b = queue.popleft()
            if f.outputs[a] != f.outputs[b]:
                found |= {(p, q), (q, p)}
                break
            for y in f.alphabet:
                a2, b2 = f.transitions.get((a, y)), f.transitions.get((b, y))
                if a2 is not None and b2 is not None and (a2, b2) not in seen:
                    seen.add((a2, b2))
                    queue.append((a2, b2))
    return found


@given(partial_moore(max_states=9), st.booleans())
@settings(max_examples=150)
def test_incompatibility_matrix_is_the_set_of_distinguished_pairs(
    f: QuestionFilter, dense: bool
) -> None:
    # dense: the path for machines too big to list every move (forced by a limit of 0)
    with pytest.MonkeyPatch.context() as mp:
        if dense:
            mp.setattr("beamfilter.filters.reduction.compatibility._FLAT_PAIRS_MAX", -1)
        inc = incompatibility_matrix(f)
    assert {(int(p), int(q)) for p, q in zip(*np.nonzero(inc), strict=True)} == (
        distinguished_pairs(f))


def accepted_words(
    f: QuestionFilter, max_length: int
) -> list[tuple[tuple[str, ...], list[Hashable]]]:
    """Every word the original accepts up to ``max_length``, with its outputs, by enumeration."""
    out = []
    for n in range(max_length + 1):
        for word in itertools.product(f.alphabet, repeat=n):
            s = f.initial
            outputs = [f.outputs[s]]
            for y in word:
                if (s, y) not in f.transitions:
                    break
                s = f.transitions[(s, y)]
                outputs.append(f.outputs[s])
            else:
                out.append((word, outputs))
    return out


def assert_agrees_on_accepted_words(f: QuestionFilter, g: QuestionFilter, max_length: int) -> None:
    for word, outputs in accepted_words(f, max_length):
        assert g.accepts(word), word
        assert g.run(word) == outputs, word


def exists_smaller(f: QuestionFilter, k: int) -> bool:
    """Is there a k-state machine agreeing with f on every word f accepts? (plain search)

    Independent of the module's theory: it builds the machine transition by transition while
    following the pairs (state of f, state of the machine) reachable together, with new machine
    states numbered in order of first use.
    """
    Delta = dict[tuple[int, str], int]
    Pairs = frozenset[tuple[int, int]]

    def solve(delta: Delta, out: list[Hashable], pairs: Pairs, todo: list[tuple[int, int]]
              ) -> bool:
        if not todo:
            return True
        s, c = todo[0]
        return expand(delta, out, pairs, todo[1:], c, list(f.successors(s).items()))

    def expand(delta: Delta, out: list[Hashable], pairs: Pairs, todo: list[tuple[int, int]],
               c: int, items: list[tuple[str, int]]) -> bool:
        if not items:
            return solve(delta, out, pairs, todo)
        (y, s2), more = items[0], items[1:]
        if (c, y) in delta:
            choices = [delta[(c, y)]]
        else:
            used = sum(o is not None for o in out)
            choices = list(range(min(used + 1, k)))
        for d in choices:
            if out[d] is not None and out[d] != f.outputs[s2]:
                continue
            nd = delta if (c, y) in delta else {**delta, (c, y): d}
            no = out if out[d] is not None else [*out[:d], f.outputs[s2], *out[d + 1:]]
            if (s2, d) in pairs:
                ok = expand(nd, no, pairs, todo, c, more)
            else:
                ok = expand(nd, no, pairs | {(s2, d)}, [*todo, (s2, d)], c, more)
            if ok:
                return True
        return False

    out: list[Hashable] = [None] * k
    out[0] = f.outputs[f.initial]
    return solve({}, out, frozenset({(f.initial, 0)}), [(f.initial, 0)])


@given(partial_moore())
@settings(max_examples=120)
def test_reductions_agree_with_the_original_on_accepted_words(f: QuestionFilter) -> None:
    for method in ("exact", "heuristic"):
        r = reduce_filter(f, method)  # type: ignore[arg-type]
        assert_agrees_on_accepted_words(f, r.filter, 6)
        assert r.states_before == f.n_states == len(r.mapping) == len(r.relation)
        reachable = set(f.reachable_states())
        assert {s for s, cs in enumerate(r.relation) if cs} == reachable
        assert r.filter.reachable_states() == tuple(range(r.states_after))


@given(partial_moore())
@settings(max_examples=120)
def test_sizes_are_ordered(f: QuestionFilter) -> None:
    exact = reduce_filter(f, "exact", time_limit=None)
    heuristic = reduce_filter(f, "heuristic")
    hop = hopcroft_minimize(f)
    assert exact.minimal and exact.method == "exact"
    assert exact.lower_bound == exact.states_after
    assert (
        exact.states_after
        <= heuristic.states_after
        <= hop.without_dead().n_states
        <= len(f.reachable_states())
        <= f.n_states
    )
    assert hop.n_states == hop.without_dead().n_states + (hop.dead_state is not None)


@given(partial_moore())
@settings(max_examples=80)
def test_reduction_is_idempotent(f: QuestionFilter) -> None:
    r = reduce_filter(f, "exact", time_limit=None)
    again = reduce_filter(r.filter, "exact", time_limit=None)
    assert again.states_after == r.states_after
    assert_agrees_on_accepted_words(f, again.filter, 5)


@given(partial_moore(max_states=5, alphabets=(("a",), ("a", "b"))))
@settings(max_examples=120)
def test_exact_is_minimal_by_exhaustive_search(f: QuestionFilter) -> None:
    r = reduce_filter(f, "exact", time_limit=None)
    assert exists_smaller(f, r.states_after)  # sanity: the search finds the one we have
    if r.states_after > 1:
        assert not exists_smaller(f, r.states_after - 1)


@pytest.mark.slow
def test_exact_is_minimal_by_exhaustive_search_on_larger_machines() -> None:
    # Seeded machines a little larger than hypothesis draws, with three observations, where the
    # lazy closure clauses of the SAT search take several rounds: the plain search above (which
    # shares no code with the solver) agrees on every minimum.
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(40):
        n = int(rng.integers(5, 8))
        f = random_filter(rng, n, ("a", "b", "c"), 0.25, 2)
        r = reduce_filter(f, "exact", time_limit=None)
        assert r.minimal
        assert exists_smaller(f, r.states_after)
        if r.states_after > 1:
            assert not exists_smaller(f, r.states_after - 1)
        checked += r.states_after > 2
    assert checked >= 10
