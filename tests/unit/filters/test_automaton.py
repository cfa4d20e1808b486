"""QuestionFilter: validation, running words, trimming, comparison, JSON and dot."""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import pickle
from collections.abc import Hashable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamfilter.errors import BeamfilterError, InconsistentWordError, InvalidFilterError, ParseError
from beamfilter.filters.automaton import IMPOSSIBLE, QuestionFilter
from beamfilter.observation import Observation

T = frozenset({True})
F = frozenset({False})
TF = frozenset({True, False})


def parity() -> QuestionFilter:
    """Crossings modulo 2; ``b`` is impossible right after a ``b``."""
    return QuestionFilter(
        initial=0,
        alphabet=("a", "b"),
        transitions={(0, "a"): 1, (0, "b"): 3, (1, "a"): 0, (1, "b"): 2, (2, "a"): 1, (3, "a"): 0},
        outputs=("even", "odd", "even", "odd"),
        state_labels=("E", "O", "Eb", "Ob"),
    )


@st.composite
def partial_moore(draw: st.DrawFn, max_states: int = 6) -> QuestionFilter:
    n = draw(st.integers(1, max_states))
    alphabet = draw(st.sampled_from([("a",), ("a", "b"), ("a", "a'", "b")]))
    transitions = {}
    for s in range(n):
        for y in alphabet:
            t = draw(st.none() | st.integers(0, n - 1))
            if t is not None:
                transitions[(s, y)] = t
    outputs = tuple(
        draw(st.sampled_from([T, F, TF, 0, ("x", 1), None])) for _ in range(n)
    )
    return QuestionFilter(
        initial=draw(st.integers(0, n - 1)),
        alphabet=alphabet,
        transitions=transitions,
        outputs=outputs,
    )


def words(alphabet: tuple[str, ...], max_length: int) -> list[tuple[str, ...]]:
    return [w for n in range(max_length + 1) for w in itertools.product(alphabet, repeat=n)]


def brute_run(f: QuestionFilter, word: tuple[str, ...]) -> list[Hashable] | None:
    """Outputs on ``word`` straight from the transition table, ``None`` if rejected."""
    s = f.initial
    out = [f.outputs[s]]
    for y in word:
        if (s, y) not in f.transitions:
            return None
        s = f.transitions[(s, y)]
        out.append(f.outputs[s])
    return out


# -- construction -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "where", "needle"),
    [
        ({"initial": 4}, "initial", "state 4 is out of range 0..3"),
        ({"initial": True}, "initial", "True"),
        ({"initial": "0"}, "initial", "'0' is not an integer"),
        ({"outputs": ()}, "outputs", "at least one state"),
        ({"outputs": ([1], 2, 3, 4)}, "outputs", "state 0 ([1]) is not hashable"),
        ({"alphabet": ("a", "a", "b")}, "alphabet", "repeated symbols ['a']"),
        ({"alphabet": ("a", "")}, "alphabet", "''"),
        ({"transitions": {(0, "c"): 1}}, "transitions[(0, 'c')]", "'c' is not in the alphabet"),
        ({"transitions": {(0, "a"): 7}}, "transitions[(0, 'a')]", "state 7 is out of range"),
        ({"transitions": {(9, "a"): 0}}, "transitions[(9, 'a')]", "state 9"),
        ({"transitions": {0: 1}}, "transitions", "key 0 is not a (state, symbol) pair"),
        ({"state_labels": ("x",)}, "state_labels", "1 labels for 4 states"),
        ({"state_labels": ("x", "y", "z", 4)}, "state_labels", "state 3 (4)"),
    ],
)
def test_construction_errors_name_the_offending_value(
    kwargs: dict[str, object], where: str, needle: str
) -> None:
    base: dict[str, object] = {
        "initial": 0,
        "alphabet": ("a", "b"),
        "transitions": {(0, "a"): 1},
        "outputs": (1, 2, 3, 4),
    }
    base.update(kwargs)
    with pytest.raises(InvalidFilterError) as info:
        QuestionFilter(**base)  # type: ignore[arg-type]
    assert info.value.where == where
    assert needle in str(info.value)
    assert isinstance(info.value, BeamfilterError) and isinstance(info.value, ValueError)


def test_constructor_is_keyword_only() -> None:
    with pytest.raises(TypeError):
        QuestionFilter(0, ("a",), {}, (1,))  # type: ignore[misc]


def test_duplicate_transition_through_observation_alias() -> None:
    with pytest.raises(InvalidFilterError, match="two transitions from state 0 on 'a'"):
        QuestionFilter(
            initial=0,
            alphabet=("a",),
            transitions={(0, "a"): 0, (0, Observation("a")): 0},  # type: ignore[dict-item]
            outputs=(1,),
        )


def test_filter_is_immutable_and_copies_its_inputs() -> None:
    table = {(0, "a"): 0}
    f = QuestionFilter(initial=0, alphabet=["a"], transitions=table, outputs=[1])  # type: ignore[arg-type]
    table[(0, "a")] = 5
    assert dict(f.transitions) == {(0, "a"): 0}
    assert f.alphabet == ("a",) and f.outputs == (1,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.initial = 1  # type: ignore[misc]
    with pytest.raises(TypeError):
        f.transitions[(0, "a")] = 0  # type: ignore[index]


def test_observations_are_accepted_as_symbols() -> None:
    neg = Observation("a", negative=True)
    f = QuestionFilter(
        initial=0,
        alphabet=(Observation("a"), neg),  # type: ignore[arg-type]
        transitions={(0, neg): 0},  # type: ignore[dict-item]
        outputs=(1,),
    )
    assert f.alphabet == ("a", "a'")
    assert f.step(0, neg) == 0 and f.step(0, "a") is None
    assert f.run([neg, neg]) == [1, 1, 1]


def test_numpy_integers_are_states() -> None:
    np = pytest.importorskip("numpy")
    f = QuestionFilter(
        initial=np.int64(0), alphabet=("a",), transitions={(np.int32(0), "a"): np.int8(0)},
        outputs=(1,),
    )
    assert type(f.initial) is int and type(f.transitions[(0, "a")]) is int


def test_equality_and_hash_are_structural() -> None:
    assert parity() == parity() and hash(parity()) == hash(parity())
    assert parity() != parity().renumbered([0, 1, 2, 3][::-1])
    assert len({parity(), parity()}) == 1
    assert pickle.loads(pickle.dumps(parity())) == parity()
    assert copy.deepcopy(parity()) == parity()


# -- running ----------------------------------------------------------------------------------


def test_run_trace_step_accepts() -> None:
    f = parity()
    assert f.n_states == 4
    assert f.run("") == ["even"]
    assert f.run("a b a") == ["even", "odd", "even", "odd"]
    assert f.trace(["a", "b", "a"]) == [0, 1, 2, 1]
    assert f.step(2, "b") is None and f.step(2, "a") == 1
    assert f.accepts("a b a b") and not f.accepts("b b")
    assert f.successors(2) == {"a": 1}
    assert f.output(3) == "odd" and f.label(3) == "Ob"


def test_run_reports_the_first_impossible_observation() -> None:
    with pytest.raises(InconsistentWordError) as info:
        parity().run("a b b a")
    assert info.value.index == 2 and info.value.observation == "b"
    assert info.value.last_state == "Eb"


def test_unknown_symbols_are_parse_errors_with_position() -> None:
    f = parity()
    with pytest.raises(ParseError) as info:
        f.run("a a z")
    assert info.value.index == 2 and info.value.token == "z"
    with pytest.raises(ParseError):
        f.step(0, "z")
    with pytest.raises(ParseError):
        f.accepts(["a", "c"])


def test_word_parsing_forms() -> None:
    f = QuestionFilter(initial=0, alphabet=("a", "a'", "b"), transitions={}, outputs=(0,))
    assert f.parse_word("a, a' b") == ("a", "a'", "b")
    assert f.parse_word("aa'b") == ("a", "a'", "b")
    assert f.parse_word("  ") == ()
    assert f.parse_word([Observation("a", negative=True), "b"]) == ("a'", "b")
    with pytest.raises(ParseError) as info:
        f.parse_word("a b'")
    assert info.value.index == 1 and info.value.token == "b'"


# -- structure --------------------------------------------------------------------------------


def test_reachable_trims_and_renumbers_breadth_first() -> None:
    f = QuestionFilter(
        initial=3,
        alphabet=("a", "b"),
        transitions={(3, "b"): 1, (3, "a"): 2, (2, "a"): 3, (0, "a"): 1, (4, "a"): 4},
        outputs=("u0", "x1", "x2", "x3", "u4"),
        state_labels=("u0", "s1", "s2", "s3", "u4"),
    )
    assert f.reachable_states() == (3, 2, 1)
    g = f.reachable()
    assert g.initial == 0 and g.outputs == ("x3", "x2", "x1")
    assert g.state_labels == ("s3", "s2", "s1")
    assert dict(g.transitions) == {(0, "a"): 1, (0, "b"): 2, (1, "a"): 0}
    assert f.is_equivalent(g)


def test_renumbered_rejects_bad_orders() -> None:
    with pytest.raises(InvalidFilterError, match="appears twice"):
        parity().renumbered([0, 1, 1])
    with pytest.raises(InvalidFilterError, match="initial state 0 is left out"):
        parity().renumbered([1, 2])


def test_distinct_outputs_in_first_appearance_order() -> None:
    assert parity().distinct_outputs() == ("even", "odd")


# -- comparison -------------------------------------------------------------------------------


def test_counterexample_strict_and_improper() -> None:
    f = parity()
    complete = QuestionFilter(
        initial=0, alphabet=("a", "b"),
        transitions={(0, "a"): 1, (0, "b"): 1, (1, "a"): 0, (1, "b"): 0},
        outputs=("even", "odd"),
    )
    # The 2-state parity machine accepts "b b" where f does not: fine as a reduction only.
    assert f.counterexample(complete) == ("b", "b")
    assert f.counterexample(complete, strict=False) is None
    assert not f.is_equivalent(complete) and f.is_equivalent(complete, strict=False)
    # The other way round the extra words matter.
    assert complete.counterexample(f, strict=False) == ("b", "b")
    wrong = QuestionFilter(
        initial=0, alphabet=("a", "b"), transitions={(0, "a"): 0, (0, "b"): 0}, outputs=("even",)
    )
    assert f.counterexample(wrong, strict=False) == ("a",)
    other_start = dataclasses.replace(complete, initial=1)
    assert f.counterexample(other_start, strict=False) == ()


@given(partial_moore(), partial_moore())
@settings(max_examples=150)
def test_counterexample_matches_brute_force(f: QuestionFilter, g: QuestionFilter) -> None:
    # Same alphabet needed for brute_run's lookups; the strategy picks one of three.
    if f.alphabet != g.alphabet:
        g = dataclasses.replace(
            g,
            alphabet=f.alphabet,
            transitions={k: v for k, v in g.transitions.items() if k[1] in f.alphabet},
        )
    bound = 2 * (f.n_states * g.n_states)  # shortest counterexamples are shorter than the pairs
    bound = min(bound, 6)
    bad = [
        w
        for w in words(f.alphabet, bound)
        if (out := brute_run(f, w)) is not None and brute_run(g, w) != out
    ]
    cex = f.counterexample(g, strict=False)
    if cex is None:
        assert not bad
    else:
        assert brute_run(f, cex) is not None and brute_run(f, cex) != brute_run(g, cex)
        if bad:
            assert len(cex) == min(len(w) for w in bad)


@given(partial_moore())
def test_reachable_part_is_equivalent(f: QuestionFilter) -> None:
    g = f.reachable()
    assert f.is_equivalent(g) and g.is_equivalent(f)
    assert g.reachable_states() == tuple(range(g.n_states))
    assert g.n_states == len(f.reachable_states())


# -- explore ----------------------------------------------------------------------------------


def test_explore_builds_breadth_first_and_caps_states() -> None:
    def step(k: int, y: str) -> int | None:
        return None if (y == "b" and k == 0) else (k + (1 if y == "a" else -1)) % 5

    f, infos = QuestionFilter.explore(0, ("a", "b"), step, lambda k: k % 2, label=str)
    assert infos == [0, 1, 2, 3, 4] and f.outputs == (0, 1, 0, 1, 0)
    assert f.step(0, "b") is None and f.step(1, "b") == 0
    assert f.state_labels == ("0", "1", "2", "3", "4")
    with pytest.raises(InvalidFilterError) as info:
        QuestionFilter.explore(0, ("a",), lambda k, y: k + 1, lambda k: 0, max_states=10)
    assert info.value.where == "explore" and "more than 10" in str(info.value)


# -- serialisation ----------------------------------------------------------------------------


def test_json_round_trip_with_structured_outputs() -> None:
    f = QuestionFilter(
        initial=1,
        alphabet=("a", "a'"),
        transitions={(0, "a"): 1, (1, "a'"): 0, (1, "a"): 2},
        outputs=(TF, frozenset({("r1", 2), ("r2", 0)}), IMPOSSIBLE),
        state_labels=("x", "y", "dead"),
    )
    text = f.to_json(indent=2)
    doc = json.loads(text)
    assert doc["format"] == "beamfilter.question-filter" and doc["version"] == 1
    assert doc["outputs"][0] == {"frozenset": [False, True]}
    assert doc["outputs"][2] == {"impossible": True}
    g = QuestionFilter.from_json(text)
    assert g == f and g.outputs[2] is IMPOSSIBLE
    assert QuestionFilter.from_json(doc) == f
    # Canonical: the same filter always gives the same text.
    assert QuestionFilter.from_json(text).to_json(indent=2) == text


@given(partial_moore())
def test_json_round_trip_property(f: QuestionFilter) -> None:
    assert QuestionFilter.from_json(f.to_json()) == f


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        ("{", "not valid JSON"),
        ("[]", "expected an object"),
        ('{"alphabet": [], "transitions": [], "outputs": [1]}', "initial: missing"),
        (
            '{"format": "x", "initial": 0, "alphabet": [], "transitions": [], "outputs": [1]}',
            "'x' is not",
        ),
        ('{"initial": 0, "alphabet": ["a"], "transitions": [[0, "a"]], "outputs": [1]}',
         "triple"),
        (
            '{"initial": 0, "alphabet": ["a"], "transitions": [[0, "a", 0], [0, "a", 0]],'
            ' "outputs": [1]}',
            "duplicate key",
        ),
        ('{"initial": 0, "alphabet": [], "transitions": [], "outputs": [{"set": [1]}]}',
         "cannot read output value"),
        ('{"initial": 0, "alphabet": ["a"], "transitions": [[0, "a", 4]], "outputs": [1]}',
         "out of range"),
    ],
)
def test_from_json_errors(doc: str, needle: str) -> None:
    with pytest.raises(InvalidFilterError, match=None) as info:
        QuestionFilter.from_json(doc)
    assert needle in str(info.value)


def test_to_json_rejects_outputs_json_cannot_carry() -> None:
    f = QuestionFilter(initial=0, alphabet=(), transitions={}, outputs=(Observation("a"),))
    with pytest.raises(InvalidFilterError, match="cannot be written as JSON"):
        f.to_json()
    g = QuestionFilter(initial=0, alphabet=(), transitions={}, outputs=(float("nan"),))
    with pytest.raises(InvalidFilterError, match="nan"):
        g.to_json()


def test_to_dot_lists_states_and_merged_edges() -> None:
    f = QuestionFilter(
        initial=0,
        alphabet=("a", "b"),
        transitions={(0, "a"): 1, (0, "b"): 1, (1, "a"): 0},
        outputs=(T, TF),
        state_labels=('say "hi"', "B"),
    )
    dot = f.to_dot(name="g")
    assert dot.startswith('digraph "g" {') and dot.endswith("}")
    assert '"__start" -> "0";' in dot
    assert '"0" [label="say \\"hi\\"\\n{True}"];' in dot
    assert '"1" [label="B\\n{False, True}"];' in dot
    assert '"0" -> "1" [label="a, b"];' in dot and '"1" -> "0" [label="a"];' in dot


def test_compact_words_need_one_character_labels() -> None:
    from beamfilter.errors import ParseError

    short = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={}, outputs=(0,))
    assert short.parse_word("ab") == ("a", "b")
    mixed = QuestionFilter(initial=0, alphabet=("a", "b", "ab"), transitions={}, outputs=(0,))
    assert mixed.parse_word("ab") == ("ab",)
    with pytest.raises(ParseError):
        mixed.parse_word("abab")  # two readings: no compact form when a label is longer


def test_counterexample_is_shortest_when_a_missing_transition_comes_first() -> None:
    # found by hypothesis: expanding (0, 0) at depth 2 meets g's missing 'b' (a word of length 3)
    # while the pair (0, 1), reached by "b a'" with different outputs, still waits in the queue
    f = QuestionFilter(initial=2, alphabet=("a", "a'", "b"),
                       transitions={(0, "b"): 0, (2, "b"): 3, (3, "a"): 0, (3, "a'"): 0},
                       outputs=("x", "y", "xy", "x"))
    g = QuestionFilter(initial=2, alphabet=("a", "a'", "b"),
                       transitions={(0, "a"): 0, (0, "a'"): 1, (2, "b"): 0},
                       outputs=("x", "y", "xy", "y"))
    assert f.counterexample(g, strict=False) == ("b", "a'")
    assert brute_run(f, ("b", "a'")) != brute_run(g, ("b", "a'"))
