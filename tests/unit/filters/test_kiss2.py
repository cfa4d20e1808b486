"""KISS2 machines: reading and writing, Mealy reduction against a brute force, query encoding.

The brute force (:func:`smallest_machine`) knows nothing of compatibility, covers or atoms: it
expands every input cube into minterms and searches, by backtracking over the transitions and
outputs a candidate machine needs, for a machine with ``k`` states that reproduces the original
on every input sequence the original defines.
"""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamfilter as bf
from beamfilter.errors import Kiss2Error, ReductionError
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.mealy import MealyMachine, Row, mealy_from_filter
from beamfilter.filters.reduction import reduce_filter, reduce_mealy, verify_mealy
from beamfilter.io.kiss2 import dump_kiss2, load_kiss2, parse_kiss2

# -- an independent brute force ------------------------------------------------------------------


def minterms(cube: str) -> list[str]:
    options = [("0", "1") if c == "-" else (c,) for c in cube]
    return ["".join(p) for p in itertools.product(*options)]


def expand(m: MealyMachine) -> dict[tuple[int, str], tuple[int | None, str]]:
    """(state, minterm) -> (next, output), merging overlapping rows (they agree in these tests)."""
    table: dict[tuple[int, str], tuple[int | None, str]] = {}
    for r in m.rows:
        for v in minterms(r.inputs):
            old = table.get((r.state, v))
            if old is None:
                table[(r.state, v)] = (r.next, r.outputs)
            else:
                nxt = old[0] if old[0] is not None else r.next
                out = "".join(b if a == "-" else a for a, b in zip(old[1], r.outputs, strict=True))
                table[(r.state, v)] = (nxt, out)
    return table


def exists_machine(m: MealyMachine, k: int) -> bool:
    """Is there a deterministic machine with ``k`` states doing what ``m`` specifies?"""
    table = expand(m)
    inputs = minterms("-" * m.n_inputs)

    def fits(have: str | None, want: str) -> str | None:
        if have is None:
            return want
        out = []
        for a, b in zip(have, want, strict=True):
            if a != "-" and b != "-" and a != b:
                return None
            out.append(a if a != "-" else b)
        return "".join(out)

    def search(delta: dict[tuple[int, str], int], out: dict[tuple[int, str], str],
               seen: frozenset[tuple[int, int]], todo: list[tuple[int, int]], used: int) -> bool:
        if not todo:
            return True
        (s, c), rest = todo[0], todo[1:]
        return step(delta, out, seen, rest, used, s, c, inputs)

    def step(delta: dict[tuple[int, str], int], out: dict[tuple[int, str], str],
             seen: frozenset[tuple[int, int]], todo: list[tuple[int, int]], used: int,
             s: int, c: int, left: list[str]) -> bool:
        if not left:
            return search(delta, out, seen, todo, used)
        v, more = left[0], left[1:]
        if (s, v) not in table:
            return step(delta, out, seen, todo, used, s, c, more)
        nxt, want = table[(s, v)]
        merged = fits(out.get((c, v)), want)
        if merged is None:
            return False
        out2 = {**out, (c, v): merged}
        if nxt is None:
            return step(delta, out2, seen, todo, used, s, c, more)
        choices = [delta[(c, v)]] if (c, v) in delta else range(min(used + 1, k))
        for d in choices:
            d2 = {**delta, (c, v): d}
            pair = (nxt, d)
            if pair in seen:
                ok = step(d2, out2, seen, todo, max(used, d + 1), s, c, more)
            else:
                ok = step(d2, out2, seen | {pair}, [*todo, pair], max(used, d + 1), s, c, more)
            if ok:
                return True
        return False

    start = (m.initial, 0)
    return search({}, {}, frozenset({start}), [start], 1)


def smallest_machine(m: MealyMachine) -> int:
    return next(k for k in range(1, m.n_states + 1) if exists_machine(m, k))


def assert_same_behaviour(original: MealyMachine, reduced: MealyMachine, depth: int) -> None:
    """Every input sequence up to ``depth`` that ``original`` defines: same specified outputs."""
    t1, t2 = expand(original), expand(reduced)
    inputs = minterms("-" * original.n_inputs)
    frontier = [(original.initial, reduced.initial)]
    for _ in range(depth):
        nxt = []
        for s, c in frontier:
            for v in inputs:
                if (s, v) not in t1:
                    continue
                assert (c, v) in t2
                (n1, o1), (n2, o2) = t1[(s, v)], t2[(c, v)]
                assert all(a == "-" or a == b for a, b in zip(o1, o2, strict=True))
                if n1 is not None:
                    assert n2 is not None
                    nxt.append((n1, n2))
        frontier = nxt


@st.composite
def mealy_machines(draw: st.DrawFn, max_states: int = 4) -> MealyMachine:
    n = draw(st.integers(1, max_states))
    n_in = draw(st.integers(1, 2))
    n_out = draw(st.integers(1, 2))
    cubes = st.text(alphabet="01-", min_size=n_in, max_size=n_in)
    rows = []
    for s in range(n):
        if n_in == 1 or draw(st.booleans()):
            # disjoint minterm rows
            for i, v in enumerate(minterms("-" * n_in)):
                if i and draw(st.integers(0, 3)) == 0:
                    continue  # a missing row: every state keeps at least one, so it is named
                nxt = draw(st.none() | st.integers(0, n - 1) | st.integers(0, n - 1))
                out = draw(st.text(alphabet="01--", min_size=n_out, max_size=n_out))
                rows.append(Row(v, s, nxt, out))
        else:
            # one cube row, so that atoms come from cubes
            rows.append(Row(draw(cubes), s, draw(st.integers(0, n - 1)),
                            draw(st.text(alphabet="01-", min_size=n_out, max_size=n_out))))
    return MealyMachine(n_in, n_out, tuple(f"q{i}" for i in range(n)), 0, tuple(rows))


# -- reading and writing -------------------------------------------------------------------------


def test_parse_headers_rows_and_dont_cares() -> None:
    m = parse_kiss2(
        "# a comment\n.i 2\n.o 2\n.p 4\n.s 3\n.r b\n"
        "0- a b 1-   # trailing comment\n11 b * 01\n-- * c --\n10 c - 00\n.e\n"
    )
    assert m.states == ("a", "b", "c") and m.initial == 1
    assert (m.n_inputs, m.n_outputs) == (2, 2)
    # '*' as current state stands for every state; '*' and '-' as next state: unspecified
    assert [(r.inputs, r.state, r.next, r.outputs, r.line) for r in m.rows] == [
        ("0-", 0, 1, "1-", 7), ("11", 1, None, "01", 8),
        ("--", 0, 2, "--", 9), ("--", 1, 2, "--", 9), ("--", 2, 2, "--", 9),
        ("10", 2, None, "00", 10),
    ]


def test_zero_inputs_or_outputs_have_no_cube_field() -> None:
    m = parse_kiss2(".i 0\n.o 1\na b 1\nb a 0\n")
    assert [(r.inputs, r.outputs) for r in m.rows] == [("", "1"), ("", "0")]
    assert parse_kiss2(dump_kiss2(m)) == m
    assert reduce_mealy(m).states_after == 2


@given(mealy_machines(max_states=5))
@settings(max_examples=60)
def test_round_trip(m: MealyMachine) -> None:
    def named(x: MealyMachine) -> list[tuple[str, str, str | None, str]]:
        return [(r.inputs, x.states[r.state], x.states[r.next] if r.next is not None else None,
                 r.outputs) for r in x.rows]

    again = parse_kiss2(dump_kiss2(m))  # states are numbered as they appear: compare names
    assert set(again.states) == set(m.states) and again.states[again.initial] == m.states[0]
    assert named(again) == named(m)
    assert parse_kiss2(dump_kiss2(again)) == again


def test_a_reset_state_without_transitions_is_a_state() -> None:
    m = parse_kiss2(".i 1\n.o 1\n.r z\n0 a b 1\n")
    assert m.states == ("a", "b", "z") and m.initial == 2
    r = reduce_mealy(m)
    assert r.states_after == 1 and r.machine.rows == ()
    assert parse_kiss2(dump_kiss2(r.machine)).n_states == 1


def test_memin_style_output_without_end_line_parses() -> None:
    m = parse_kiss2(".i 1\n.o 1\n.p 2\n.s 1\n.r S0\n0 S0 S0 1\n1 S0 S0 -\n")
    assert m.n_states == 1 and len(m.rows) == 2


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        (".o 1\n0 a b 1\n", 2, "before the .i header"),
        (".i 1\n.o 1\n2 a b 1\n", 3, "may hold only 0, 1 and -"),
        (".i 2\n.o 1\n0 a b 1\n", 3, "has 1 bits, the header says 2"),
        (".i 1\n.o 1\n0 a b 1 extra\n", 3, "found 5"),
        (".i 1\n.o 1\n.p 2\n0 a b 1\n", 3, ".p says 2 transitions, the file has 1"),
        (".i 1\n.o 1\n.s 3\n0 a b 1\n", 3, ".s says 3 states, the file names 2"),
        (".i 1\n.o 1\n.x 3\n", 3, "unknown directive .x"),
        (".i 1\n.o 1\n0 a b 1\n.e\n1 a b 1\n", 5, "text after .e"),
        (".i 1\n.o 1\n0 a b 1\n.p 1\n", 4, "after the first transition"),
        (".i 1\n.i 1\n", 2, "given twice (first on line 1)"),
        (".i one\n", 1, "needs one non-negative whole number"),
        (".i 1\n.o 1\n.r *\n", 3, "cannot be '*'"),
        (".i 1\n.o 1\n0 a b 2\n", 3, "output cube '2'"),
    ],
)
def test_bad_files_name_the_line(text: str, line: int, fragment: str) -> None:
    with pytest.raises(Kiss2Error) as info:
        parse_kiss2(text, source="m.kiss2")
    assert info.value.line == line
    assert fragment in str(info.value)
    assert str(info.value).startswith(f"m.kiss2: line {line}: ")
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("", "no .i header"), (".i 1\n", "no .o header"), (".i 1\n.o 1\n", "no states")],
)
def test_bad_whole_files(text: str, fragment: str) -> None:
    with pytest.raises(Kiss2Error, match=fragment) as info:
        parse_kiss2(text)
    assert info.value.line is None


def test_overlapping_rows_that_disagree_name_both_lines() -> None:
    m = parse_kiss2(".i 2\n.o 1\n0- a b 1\n-0 a a -\n1- b a 0\n")
    with pytest.raises(Kiss2Error, match=r"line 4: .*overlaps line 3 on input 00 in state a "
                                          r"with different next states"):
        reduce_mealy(m)
    m = parse_kiss2(".i 2\n.o 1\n0- a b 1\n-0 a b 0\n")
    with pytest.raises(Kiss2Error, match="different outputs"):
        reduce_mealy(m)
    # overlapping rows that agree (or only fill each other's don't-cares) are fine
    m = parse_kiss2(".i 2\n.o 2\n0- a b 1-\n-0 a * -0\n1- b a 00\n")
    assert reduce_mealy(m).states_after >= 1


def test_load_kiss2_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.kiss2"
    bad.write_text(".i 1\n.o 1\n0 a\n")
    with pytest.raises(Kiss2Error, match=r"bad\.kiss2: line 3"):
        load_kiss2(bad)


# -- reduction -----------------------------------------------------------------------------------


@given(mealy_machines(max_states=6))
@settings(max_examples=80, deadline=None)
def test_exact_mealy_reduction_is_minimal_by_brute_force(m: MealyMachine) -> None:
    r = reduce_mealy(m, "exact", time_limit=None)
    assert r.minimal and r.method == "exact" and r.lower_bound == r.states_after
    assert smallest_machine(m) == r.states_after
    assert_same_behaviour(m, r.machine, 5)
    assert_same_behaviour(m, parse_kiss2(dump_kiss2(r.machine)), 5)
    heuristic = reduce_mealy(m, "heuristic")
    assert heuristic.states_after >= r.states_after
    assert_same_behaviour(m, heuristic.machine, 5)


def random_machine(rng: random.Random) -> MealyMachine:
    """Like the examples of the literature: one input bit, many don't-care outputs."""
    n = rng.randint(4, 6)
    rows = []
    for s in range(n):
        for v in "01":
            if rng.random() < 0.15:
                continue
            nxt = rng.randrange(n) if rng.random() < 0.8 else None
            rows.append(Row(v, s, nxt, rng.choice("01--")))
    return MealyMachine(1, 1, tuple(f"s{i}" for i in range(n)), 0, tuple(rows))


def test_exact_beats_the_heuristic_and_matches_the_brute_force() -> None:
    # Seeded, so that the machines where the heuristic is not minimal (and the SAT search has to
    # work, sometimes with overlapping classes) are always among them.
    rng = random.Random(3)
    improved = overlapping = 0
    for _ in range(150):
        m = random_machine(rng)
        r = reduce_mealy(m, "exact", time_limit=None)
        h = reduce_mealy(m, "heuristic")
        assert r.minimal and smallest_machine(m) == r.states_after
        verify_mealy(m, r.machine)
        improved += h.states_after > r.states_after
        overlapping += any(len(cs) > 1 for cs in r.relation)
    assert improved >= 5 and overlapping >= 5


def test_overlap_example_needs_a_state_in_two_classes() -> None:
    m = load_kiss2(bf.examples.path("overlap.kiss2"))
    r = reduce_mealy(m, "exact")
    assert (m.n_states, r.states_after, r.minimal) == (5, 3, True)
    assert smallest_machine(m) == 3
    # no partition of the five states into three closed classes of compatible states exists
    table = expand(m)
    for blocks in itertools.product(range(3), repeat=5):
        assert not closed_compatible_partition(m, table, blocks)
    assert any(len(cs) > 1 for cs in r.relation)
    verify_mealy(m, r.machine)


def closed_compatible_partition(m: MealyMachine, table: dict[tuple[int, str], tuple[int | None,
                                str]], blocks: tuple[int, ...]) -> bool:
    inputs = minterms("-" * m.n_inputs)
    for b in set(blocks):
        members = [s for s in range(m.n_states) if blocks[s] == b]
        for v in inputs:
            rows = [table[(s, v)] for s in members if (s, v) in table]
            for bit in range(m.n_outputs):
                if len({o[bit] for _, o in rows} - {"-"}) > 1:
                    return False
            if len({blocks[t] for t, _ in rows if t is not None}) > 1:
                return False
    return True


def test_fig11_as_kiss2_has_the_papers_minimum() -> None:
    m = load_kiss2(bf.examples.path("fig11_together.kiss2"))
    r = reduce_mealy(m, "exact")
    assert (m.n_states, r.states_after, r.minimal) == (7, 4, True)


def test_verify_mealy_finds_a_wrong_output_with_its_word() -> None:
    m = parse_kiss2(".i 1\n.o 1\n0 a b -\n1 a a 0\n0 b b 1\n")
    wrong = parse_kiss2(".i 1\n.o 1\n0 a b -\n1 a a 0\n0 b b 0\n")
    with pytest.raises(ReductionError, match="outputs differ") as info:
        verify_mealy(m, wrong)
    assert info.value.word == ("0", "0")
    short = parse_kiss2(".i 1\n.o 1\n0 a b -\n1 a a 0\n")
    with pytest.raises(ReductionError, match="no transition"):
        verify_mealy(m, short)


# -- the query-input encoding of question filters ------------------------------------------------


@st.composite
def question_filters(draw: st.DrawFn) -> QuestionFilter:
    n = draw(st.integers(1, 6))
    alphabet = ("a", "b", "c")[: draw(st.integers(1, 3))]
    transitions = {}
    for s in range(1, n):
        transitions[(draw(st.integers(0, s - 1)), draw(st.sampled_from(alphabet)))] = s
    for s in range(n):
        for y in alphabet:
            if draw(st.integers(0, 2)) == 0:
                transitions.setdefault((s, y), draw(st.integers(0, n - 1)))
    outputs = tuple(draw(st.sampled_from(["yes", "no", "maybe"])) for _ in range(n))
    return QuestionFilter(initial=0, alphabet=alphabet, transitions=transitions, outputs=outputs)


@given(question_filters())
@settings(max_examples=60, deadline=None)
def test_query_encoding_keeps_the_minimum(f: QuestionFilter) -> None:
    m = mealy_from_filter(f)
    assert m.n_states == f.n_states
    # every state answers the query, and the query loops
    query = m.rows[-1].inputs
    assert all(any(r.state == s and r.inputs == query and r.next == s and "-" not in r.outputs
                   for r in m.rows) for s in range(f.n_states))
    assert all("-" * m.n_outputs == r.outputs for r in m.rows if r.inputs != query)
    moore = reduce_filter(f, "exact", time_limit=None)
    mealy = reduce_mealy(m, "exact", time_limit=None)
    assert moore.states_after == mealy.states_after
    assert mealy_from_filter(moore.filter).n_states == moore.states_after
    verify_mealy(m, mealy_from_filter(moore.filter, answers=f.outputs))
