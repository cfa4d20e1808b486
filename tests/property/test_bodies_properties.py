"""Several bodies against the multi-body simulator, and reductions against their originals."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import beamfilter as bf
from beamfilter.environment import Environment
from beamfilter.errors import TooLargeError
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.questions import parse_question, question_filter
from beamfilter.filters.reduction import reduce_filter
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.simulate_bodies import MultiBodyPath, ring_environment, simulate_bodies
from strategies import environments, seeds
from truth.compare import truth_regions

EXAMPLE_NAMES = ["fig1", "fig3b", "fig7", "fig11", "insufficient", "perfect", "sufficient_tree",
                 "unbounded_rays"]
QUESTIONS = ["together", "parity", "occupied", "count:r1"]
# Some filters of a few dozen states keep the exact search busy for its whole default time
# limit; a short limit keeps the suite fast, and every claim checked below holds either way.
TIME_LIMIT = 1.0

# Random environments often have a single region (nothing for several bodies to do); keep those
# with two or more, and mix in rings of rooms (the paper's Fig. 11 family), directed or not.
ENVIRONMENTS = st.one_of(
    environments().filter(lambda e: len(decompose(e).regions) >= 2),
    st.builds(ring_environment, st.integers(2, 6), directed=st.booleans()),
)


def check_contains_truth(env: Environment, n: int, labelled: bool, seed: int) -> MultiBodyPath:
    d = decompose(env)
    g = region_graph(d)
    sim = simulate_bodies(d, n, steps=5, seed=seed, truth=truth_regions(d))
    bf = BodiesFilter(g, n, labelled=labelled)
    start = ",".join(sim.assignments[0])
    for initial in (start, "any"):
        run = bf.run(sim.word, initial)
        assert run.consistent, (initial, sim.word)
        assert len(run.states) == len(sim.assignments)
        for state, truth in zip(run.states, sim.assignments, strict=True):
            if labelled:
                assert truth in state
            else:
                assert dict(Counter(truth)) in state
    # the known start can only be tighter than "any"
    tight = bf.final(sim.word, start)
    loose = bf.final(sim.word, "any")
    assert set(tight.codes.tolist()) <= set(loose.codes.tolist())
    return sim


@given(ENVIRONMENTS, st.integers(1, 3), st.booleans(), seeds)
def test_states_contain_the_truth(env: Environment, n: int, labelled: bool, seed: int) -> None:
    check_contains_truth(env, n, labelled, seed)


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_states_contain_the_truth_on_examples(name: str) -> None:
    env = bf.examples.plan(name).environment
    crossings = 0
    for seed in range(3):
        for n, labelled in ((2, True), (3, False)):
            crossings += len(check_contains_truth(env, n, labelled, seed).word)
    if name != "perfect":  # perfect.geojson is one region; the others must see crossings
        assert crossings > 0


@given(ENVIRONMENTS, st.integers(1, 3), st.sampled_from(QUESTIONS), seeds)
def test_question_outputs_contain_the_true_answer(env: Environment, n: int, question: str,
                                                  seed: int) -> None:
    d = decompose(env)
    g = region_graph(d)
    sim = simulate_bodies(d, n, steps=5, seed=seed, truth=truth_regions(d))
    bf = BodiesFilter(g, n)
    try:
        f = question_filter(bf, ",".join(sim.assignments[0]), question, max_states=300)
    except TooLargeError:
        assume(False)
    q = parse_question(question, bf)
    for out, truth in zip(f.run([str(y) for y in sim.word]), sim.assignments, strict=True):
        (true_answer,) = q(bf.initial(",".join(truth)))  # the answer for one configuration
        assert true_answer in out  # type: ignore[operator]


def random_accepted_word(f: QuestionFilter, rng: np.random.Generator,
                         length: int) -> list[str]:
    state, word = f.initial, []
    for _ in range(length):
        options = list(f.successors(state).items())
        if not options:
            break
        y, state = options[int(rng.integers(len(options)))]
        word.append(y)
    return word


def some_question_filter(env: Environment, n: int, question: str,
                         seed: int) -> QuestionFilter:
    g = region_graph(decompose(env))
    bf = BodiesFilter(g, n)
    rng = np.random.default_rng(seed)
    start = bf.state([int(rng.integers(bf.product.size))])
    try:
        return question_filter(bf, start, question, max_states=150)
    except TooLargeError:
        assume(False)
        raise


@given(ENVIRONMENTS, st.integers(2, 3), st.sampled_from(QUESTIONS),
       st.sampled_from(["auto", "heuristic"]), seeds)
@settings(max_examples=30)
def test_reduced_filters_agree_with_originals(env: Environment, n: int, question: str,
                                              method: str, seed: int) -> None:
    f = some_question_filter(env, n, question, seed)
    r = reduce_filter(f, method, time_limit=TIME_LIMIT)  # type: ignore[arg-type]
    assert r.states_after <= f.n_states
    assert f.counterexample(r.filter, strict=False) is None
    rng = np.random.default_rng(seed)
    for _ in range(10):
        word = random_accepted_word(f, rng, 15)
        assert r.filter.accepts(word)
        assert r.filter.run(word) == f.run(word)


@given(ENVIRONMENTS, st.integers(2, 3), st.sampled_from(QUESTIONS), seeds)
@settings(max_examples=30)
def test_reduction_is_idempotent(env: Environment, n: int, question: str, seed: int) -> None:
    f = some_question_filter(env, n, question, seed)
    r = reduce_filter(f, time_limit=TIME_LIMIT)
    again = reduce_filter(r.filter, time_limit=TIME_LIMIT)
    if r.minimal:
        assert again.states_after == r.states_after
    else:
        assert again.states_after <= r.states_after
    # what the second reduction returns still answers like the original
    assert f.counterexample(again.filter, strict=False) is None
