"""QuestionFilter.quotient (the one construction of reduced machines) and the pair search."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamfilter.errors import InvalidFilterError
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.pairs import search_pairs

MOD4 = QuestionFilter(initial=0, alphabet=("a", "b"),
                      transitions={(0, "a"): 1, (1, "a"): 2, (2, "a"): 3, (3, "a"): 0,
                                   (1, "b"): 1},
                      outputs=("x", "y", "x", "y"), state_labels=("s0", "s1", "s2", "s3"))


def test_partition_quotient_derives_successors_and_keeps_labels() -> None:
    g = MOD4.quotient([[0, 2], [1, 3]])
    assert g.outputs == ("x", "y")
    assert dict(g.transitions) == {(0, "a"): 1, (1, "a"): 0, (1, "b"): 1}
    assert g.state_labels == ("s0 (+1)", "s1 (+1)")
    assert g.initial == 0
    assert g.run("a b a a") == ["x", "y", "y", "x", "y"]


def test_overlapping_classes_need_successors_and_initial() -> None:
    f = QuestionFilter(initial=0, alphabet=("a", "b"),
                       transitions={(0, "a"): 1, (0, "b"): 2, (1, "a"): 1, (2, "b"): 2},
                       outputs=(0, 0, 0))
    classes = [[0, 1], [0, 2]]
    with pytest.raises(InvalidFilterError, match="state 0 is in classes 0 and 1"):
        f.quotient(classes)
    with pytest.raises(InvalidFilterError, match="initial state 0 is in classes"):
        f.quotient(classes, {(0, "a"): 0, (0, "b"): 1, (1, "a"): 0, (1, "b"): 1})
    g = f.quotient(classes, {(0, "a"): 0, (0, "b"): 1, (1, "a"): 0, (1, "b"): 1}, initial=0)
    assert dict(g.transitions) == {(0, "a"): 0, (0, "b"): 1, (1, "a"): 0, (1, "b"): 1}
    assert f.counterexample(g, strict=False) is None


@pytest.mark.parametrize(("classes", "successors", "needle"), [
    ([[0, 1], [2, 3]], None, "different outputs"),
    ([[0, 2], [1, 3]], {(0, "a"): 1}, "class 1 needs a successor on 'a'"),
    ([[0, 2], [1, 3]], {(0, "a"): 0, (1, "a"): 0, (1, "b"): 1}, "does not hold state 1"),
    ([[0, 2], []], None, "class 1 is empty"),
    ([[0, 2], [1, 9]], None, "out of range"),
    ([[0, 2], [1]], None, "state 3 is in no class"),
])
def test_bad_classes_are_named(classes: list[list[int]],
                               successors: dict[tuple[int, str], int] | None,
                               needle: str) -> None:
    with pytest.raises(InvalidFilterError, match=needle):
        MOD4.quotient(classes, successors)


@st.composite
def small_filters(draw: st.DrawFn) -> QuestionFilter:
    n = draw(st.integers(1, 3))
    transitions = {(s, y): t for s in range(n) for y in ("a", "b")
                   if (t := draw(st.none() | st.integers(0, n - 1))) is not None}
    return QuestionFilter(initial=0, alphabet=("a", "b"), transitions=transitions,
                          outputs=tuple(draw(st.integers(0, 1)) for _ in range(n)))


def shortest_difference(f: QuestionFilter, g: QuestionFilter, strict: bool,
                        longest: int) -> int | None:
    """The length of a shortest word on which g fails f, by enumerating words."""
    for length in range(longest + 1):
        for word in itertools.product(f.alphabet, repeat=length):
            p, q = f.initial, g.initial
            bad = f.outputs[p] != g.outputs[q]
            for y in word:
                if bad:
                    break
                tp, tq = f.successors(p).get(y), g.successors(q).get(y)
                if tp is None and (not strict or tq is None):
                    break
                if tp is None or tq is None:
                    bad = True
                    break
                p, q = tp, tq
                bad = f.outputs[p] != g.outputs[q]
            if bad:
                return length
    return None


@given(small_filters(), small_filters(), st.booleans())
@settings(max_examples=150)
def test_counterexample_is_a_shortest_word(f: QuestionFilter, g: QuestionFilter,
                                           strict: bool) -> None:
    # 3 x 3 pairs: a difference, if any, shows within 9 steps
    want = shortest_difference(f, g, strict, 9)
    got = f.counterexample(g, strict=strict)
    assert (got is None) == (want is None)
    if got is not None:
        assert len(got) == want
        assert shortest_difference(f, g, strict, len(got)) == len(got)


def test_search_pairs_stops_at_max_depth_and_reports_moves_that_fail() -> None:
    def moves(pair: tuple[int, int]) -> list[tuple[str, tuple[int, int] | str]]:
        s, t = pair
        return [("a", (s + 1, t + 1))] if s < 3 else [("a", "stuck")]

    assert search_pairs((0, 0), moves, max_depth=3).problem is None
    found = search_pairs((0, 0), moves)
    assert (found.problem, found.word) == ("stuck", ("a", "a", "a", "a"))
    assert list(found.pairs) == [(0, 0), (1, 1), (2, 2), (3, 3)]
