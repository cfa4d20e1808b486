"""Questions about several bodies and their filters: answers, exploration, guards."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamfilter as bf
from beamfilter.errors import QuestionError, TooLargeError
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.bodies_state import BodiesState
from beamfilter.filters.questions import (
    Question,
    answer,
    explore_question,
    parse_question,
    per_configuration,
    question_filter,
)
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from strategies import environments


@pytest.fixture(scope="module")
def fig11() -> RegionGraph:
    return bf.examples.plan("fig11").graph


@pytest.fixture(scope="module")
def fig1() -> RegionGraph:
    return bf.examples.plan("fig1").graph


def brute_answers(state: BodiesState, name: str) -> frozenset[object]:
    """The built-in questions computed from the assignments one at a time, in plain Python."""
    ids = state.region_ids
    out: set[object] = set()
    for a in state.assignments():
        counts = Counter(a)
        if name == "together":
            out.add(len(set(a)) == 1)
        elif name == "parity":
            out.add(tuple(counts[r] % 2 for r in ids))
        elif name == "occupied":
            out.add(frozenset(a))
        elif name.startswith("count:"):
            out.add(counts[name[6:]])
    return frozenset(out)


@given(environments(max_beams=5), st.integers(1, 3), st.booleans(), st.integers(0, 2**32 - 1))
@settings(max_examples=25)
def test_builtins_match_brute_force(env, n: int, labelled: bool, seed: int) -> None:
    g = region_graph(decompose(env))
    bodies = BodiesFilter(g, n, labelled=labelled)
    rng = np.random.default_rng(seed)
    size = bodies.product.size
    state = bodies.state(rng.integers(0, size, size=min(size, 7)))
    names = ["together", "parity", "occupied", *(f"count:{r}" for r in g.region_ids)]
    for name in names:
        assert parse_question(name, bodies)(state) == brute_answers(state, name), name


def test_parse_question(fig11: RegionGraph) -> None:
    bodies = BodiesFilter(fig11, 2)
    assert parse_question(" Together ", bodies).name == "together"
    assert parse_question("count:r3", bodies).name == "count:r3"
    for bad, match in [("count:r4", "unknown region 'r4'"), ("count:", "unknown region ''"),
                       ("nearby", "unknown question 'nearby'"), ("count:x", "unknown region")]:
        with pytest.raises(QuestionError, match=match):
            parse_question(bad, bodies)


def test_filter_is_the_reachable_information_states(fig1: RegionGraph) -> None:
    for labelled in (False, True):
        bodies = BodiesFilter(fig1, 2, labelled=labelled)
        ex = explore_question(bodies, "r1,r2", "occupied")
        f, states = ex.filter, ex.states
        assert f.initial == 0 and states[0] == bodies.initial("r1,r2")
        assert len(set(states)) == len(states) == f.n_states
        index = {s: i for i, s in enumerate(states)}
        for i, s in enumerate(states):
            assert f.outputs[i] == ex.question(s)
            for y in f.alphabet:
                nxt = bodies.step(s, y)
                if len(nxt) == 0:
                    assert f.step(i, y) is None
                else:
                    assert f.step(i, y) == index[nxt]  # closed: every successor is a state
        assert f.state_labels is not None and f.state_labels[0] == str(states[0])


def test_labelled_and_unlabelled_agree_on_symmetric_questions(fig1: RegionGraph) -> None:
    rng = np.random.default_rng(5)
    for q in ("together", "parity", "occupied", "count:r2"):
        fu = question_filter(BodiesFilter(fig1, 2), "r1,r1", q)
        fl = question_filter(BodiesFilter(fig1, 2, labelled=True), "r1,r1", q)
        assert fl.n_states >= fu.n_states
        assert fu.is_equivalent(fl)  # same accepted words, same outputs
        # and on a few random walks, spelled out
        for _ in range(5):
            s, word = fu.initial, []
            for _ in range(12):
                options = list(fu.successors(s).items())
                y, s = options[rng.integers(len(options))]
                word.append(y)
            assert fu.run(word) == fl.run(word)


def test_explosion_guard(fig1: RegionGraph) -> None:
    bodies = BodiesFilter(fig1, 2, labelled=True)
    with pytest.raises(TooLargeError, match="more than 5 reachable") as info:
        question_filter(bodies, "r1,r1", "occupied", max_states=5)
    assert "2 labelled bodies in 5 regions" in str(info.value)
    assert "use unlabelled bodies" in str(info.value)
    assert info.value.cap == 5 and info.value.count is None
    assert question_filter(bodies, "r1,r1", "together", max_states=None).n_states > 5


def test_user_questions(fig11: RegionGraph) -> None:
    bodies = BodiesFilter(fig11, 2, labelled=True)

    def possible(state: BodiesState) -> int:
        return len(state)

    f = question_filter(bodies, "r1,r1", possible)
    assert f.outputs[0] == 1 and f.run("b") == [1, 2]
    body0 = per_configuration(lambda a: a[0], "where is body 0")
    ex = explore_question(bodies, "r1,r1", body0)
    assert ex.question.name == "where is body 0"
    assert ex.filter.run("b") == [frozenset({"r1"}), frozenset({"r1", "r2"})]
    custom = Question("first region", lambda s: s.possible_regions()[0])
    assert question_filter(bodies, "r2,r3", custom).outputs[0] == "r2"
    with pytest.raises(QuestionError, match="not a question"):
        question_filter(bodies, "r1,r1", 42)  # type: ignore[arg-type]


def test_answer(fig11: RegionGraph) -> None:
    bodies = BodiesFilter(fig11, 2)
    assert answer(bodies, "b b", "r1,r1", "together") == frozenset({True})
    assert answer(bodies, "b", "r1,r1", "count:r2") == frozenset({1})
    assert answer(bodies, "", "any", "together") == frozenset({True, False})
