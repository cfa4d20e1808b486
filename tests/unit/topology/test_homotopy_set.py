"""HomotopySet against brute force: every walk multiplied out and reduced, duplicates removed."""

from __future__ import annotations

import random
import sys
from collections import Counter

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter.errors import HomotopySetError
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.homotopy_set import HomotopySet
from beamfilter.topology.walks import WalkLayers

GENS = ("a", "b", "c")


@st.composite
def layered(draw: st.DrawFn, max_steps: int = 5) -> WalkLayers:
    """Random layered graphs over up to 3 regions with random short words on the edges."""
    letters = st.tuples(st.sampled_from(GENS), st.sampled_from([1, -1]))
    words = st.lists(letters, max_size=3).map(FreeWord.from_letters)
    m = draw(st.integers(1, 3))
    edges = draw(st.lists(st.tuples(st.integers(0, m - 1), st.integers(0, m - 1)),
                          min_size=1, max_size=6))
    edge_words = draw(st.lists(words, min_size=len(edges), max_size=len(edges)))
    k = draw(st.integers(0, max_steps))
    steps = [[(u, v, e) for e, (u, v) in enumerate(edges) if draw(st.booleans())]
             for _ in range(k)]
    starts = {r: draw(words) for r in draw(st.sets(st.integers(0, m - 1), min_size=1))}
    ends = {r: draw(words) for r in draw(st.sets(st.integers(0, m - 1), min_size=1))}
    return WalkLayers.build(GENS, edge_words, steps, starts, ends)


def all_walks(w: WalkLayers) -> list[tuple[int, list[int]]]:
    """Every walk as (start region, edge indices), by plain recursion."""
    out: list[tuple[int, list[int]]] = []

    def go(i: int, here: int, start: int, edges: list[int]) -> None:
        if i == w.length:
            if here in w.ends:
                out.append((start, edges))
            return
        for u, v, e in w.steps[i]:
            if u == here:
                go(i + 1, v, start, [*edges, e])

    for s in w.starts:
        go(0, s, s, [])
    return out


def walk_class(w: WalkLayers, start: int, edges: list[int]) -> FreeWord:
    end = start
    for i, e in enumerate(edges):
        end = next(v for u, v, f in w.steps[i] if f == e)
    return FreeWord.product([w.starts[start], *(w.edge_words[e] for e in edges), w.ends[end]])


def brute(w: WalkLayers) -> set[FreeWord]:
    return {walk_class(w, s, es) for s, es in all_walks(w)}


def shortlex(words: set[FreeWord]) -> list[FreeWord]:
    return sorted(words, key=lambda x: x.shortlex_key(GENS))


@given(layered())
def test_the_set_is_the_reduced_words_of_the_walks(w: WalkLayers) -> None:
    s = HomotopySet.build(w)
    truth = brute(w)
    assert s.count() == len(truth) == len(s)
    assert list(s.enumerate()) == shortlex(truth)
    assert bool(s) == bool(truth)
    assert w.walk_count() == len(all_walks(w))


@given(layered(), st.integers(0, 3))
def test_enumeration_limit_gives_a_prefix(w: WalkLayers, limit: int) -> None:
    s = HomotopySet.build(w)
    assert list(s.enumerate(limit)) == list(s.enumerate())[:limit]


@given(layered(), st.lists(st.tuples(st.sampled_from(GENS), st.sampled_from([1, -1])),
                           max_size=5))
def test_membership_matches_brute_force(w: WalkLayers, letters: list[tuple[str, int]]) -> None:
    s = HomotopySet.build(w)
    truth = brute(w)
    probe = FreeWord.from_letters(letters)
    assert (probe in s) == (probe in truth)
    # the text and JSON forms are accepted too
    assert (str(probe) in s) == (probe.to_json() in s) == (probe in truth)
    for c in truth:
        assert c in s


@given(layered())
def test_representative_walk_produces_its_class(w: WalkLayers) -> None:
    s = HomotopySet.build(w)
    for c in s:
        start, edges = s.representative(c)
        assert (start, list(edges)) in all_walks(w)
        assert walk_class(w, start, list(edges)) == c
        assert s.representative_walk(c) == edges


@given(layered())
def test_winding_vectors_over_the_automaton(w: WalkLayers) -> None:
    s = HomotopySet.build(w)
    assert s.winding_vectors() == {tuple(abelianize(c, GENS).values()) for c in brute(w)}


@given(layered())
def test_projection_deletes_generators(w: WalkLayers) -> None:
    from beamfilter.topology.freegroup import substitute

    keep = {"a": FreeWord.generator("a"), "c": FreeWord.generator("c")}
    projected = HomotopySet.build(w.project(["c", "a"]))
    assert projected.generators == ("a", "c")
    assert set(projected) == {substitute(c, keep) for c in brute(w)}


def test_sampling_reaches_every_class_about_equally() -> None:
    o, one = FreeWord.parse("a"), FreeWord.identity()
    w = WalkLayers.build(("a",), (o, o.inverse(), one), [[(0, 0, 0), (0, 0, 1), (0, 0, 2)]] * 2,
                         {0: one}, {0: one})
    s = HomotopySet.build(w)
    assert [str(x) for x in s] == ["1", "a", "a^-1", "a a", "a^-1 a^-1"]
    rng = random.Random(5)
    seen = Counter(str(s.sample(rng)) for _ in range(5000))
    assert set(seen) == {"1", "a", "a^-1", "a a", "a^-1 a^-1"}
    # uniform over classes (not over the 9 walks, 3 of which give the identity)
    assert max(seen.values()) < 1.2 * min(seen.values())


def test_exponentially_many_classes_are_counted_without_listing() -> None:
    # two parallel edges per step reading a or b: 2^200 distinct classes, a 201-state automaton
    a, b, one = FreeWord.parse("a"), FreeWord.parse("b"), FreeWord.identity()
    w = WalkLayers.build(("a", "b"), (a, b), [[(0, 0, 0), (0, 0, 1)]] * 200, {0: one}, {0: one})
    s = HomotopySet.build(w)
    assert s.count() == 2**200
    assert s.states == 201
    probe = FreeWord.parse(" ".join(random.Random(1).choice("ab") for _ in range(200)))
    assert probe in s
    assert FreeWord.parse("a " * 199) not in s


def test_cancellation_across_many_layers() -> None:
    # a^n then a^-n: everything cancels, however long
    a, one = FreeWord.parse("a"), FreeWord.identity()
    n = 3000
    w = WalkLayers.build(("a",), (a, a.inverse()), [[(0, 0, 0)]] * n + [[(0, 0, 1)]] * n,
                         {0: one}, {0: one})
    assert [str(x) for x in HomotopySet.build(w)] == ["1"]


def test_of_words_and_errors() -> None:
    s = HomotopySet.of_words(["b a", "1", FreeWord.parse("a"), ["a", "b^-1"]], ("a", "b"))
    assert [str(x) for x in s] == ["1", "a", "a b^-1", "b a"]
    assert "c" not in s and "not a word ^" not in s
    with pytest.raises(HomotopySetError, match="not in the basis"):
        HomotopySet.of_words(["c"], ("a", "b"))
    with pytest.raises(HomotopySetError, match="not built from walks"):
        s.representative_walk("a")
    with pytest.raises(HomotopySetError, match="without geometry"):
        s.contains_path([(0, 0), (1, 1)])


def test_empty_set() -> None:
    one = FreeWord.identity()
    w = WalkLayers.build(("a",), (one,), [[(0, 1, 0)]], {0: one}, {0: one})
    assert w.empty and w.walk_count() == 0
    s = HomotopySet.build(w)
    assert s.count() == 0 and not s and list(s) == [] and s.shortest() is None
    assert s.winding_vectors() == set()
    with pytest.raises(HomotopySetError, match="empty"):
        s.sample(0)
    with pytest.raises(HomotopySetError, match="not in the set"):
        s.representative_walk("1")


def test_union_of_long_words_leaves_the_recursion_limit_alone() -> None:
    # two classes sharing a prefix longer than any recursion could follow: merging them walks
    # the whole prefix; it used to raise the interpreter's recursion limit (a global side effect)
    limit = sys.getrecursionlimit()
    n = 3 * limit
    long_a = FreeWord.from_letters([("a", 1)] * n)
    long_ab = FreeWord.from_letters([("a", 1)] * (n - 1) + [("b", 1)])
    s = HomotopySet.of_words([long_a, long_ab, long_a], GENS)
    assert sys.getrecursionlimit() == limit
    assert s.count() == 2
    assert long_a in s and long_ab in s
    assert FreeWord.from_letters([("a", 1)] * (n - 1)) not in s
