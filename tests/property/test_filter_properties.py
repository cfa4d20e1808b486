"""The filter against the simulator (docs/simulate.md): soundness everywhere, tightness for DDD
beams, exact failure indices for corrupted words, bounce tolerance for inserted bounces."""

from __future__ import annotations

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from beamfilter.environment import Environment
from beamfilter.filters import PossibleSequences, RegionFilter, RegionSet, SequenceCounter
from beamfilter.filters.tables import encode_word
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation
from beamfilter.simulate import SimulatedPath, simulate
from strategies import ddd_environments, environments, seeds, undirected_environments
from truth.compare import truth_regions


def setup(env: Environment, seed: int, steps: int = 14) -> tuple[RegionGraph, SimulatedPath]:
    d = decompose(env)
    g = region_graph(d)
    # the true regions come from the exact arrangement, never from the decomposition under test
    return g, simulate(d, steps, seed=seed, truth=truth_regions(d))


def reference_failure(g: RegionGraph, word: list[Observation]) -> int | None:
    """The first index at which the plain set simulation of docs/filters.md becomes empty."""
    state = set(range(g.n_regions))
    for i, y in enumerate(word):
        state = {e.target for e in g.edges if e.source in state and e.observation == y}
        if not state:
            return i
    return None


@given(environments(), seeds)
def test_soundness_of_filter_and_sequences(env: Environment, seed: int) -> None:
    g, sim = setup(env, seed)
    truth = sim.region_indices
    f = RegionFilter(g)
    run = f.run(sim.word)
    assert run.consistent
    for state, region in zip(run.states, truth, strict=True):
        assert region in state
    start_run = RegionFilter.from_point(g, sim.path[0]).run(sim.word)
    assert all(r in s for s, r in zip(start_run.states, truth, strict=True))
    assert set(start_run.states[-1]) <= set(run.states[-1])
    h = PossibleSequences(g, sim.word)
    assert h.contains(sim.regions)
    assert h.first_break(sim.regions) is None
    assert h.count() >= 1
    for layer, region in zip(h.smooth(), truth, strict=True):
        assert region in layer
    # smoothing only ever removes regions the filter kept
    assert all(a <= b for a, b in zip(h.layers, h.forward, strict=True))
    assert f.run_codes(encode_word(g, sim.word)).last_state == run.last_state


@given(ddd_environments(), seeds)
def test_ddd_tightness_after_the_first_observation(env: Environment, seed: int) -> None:
    g, sim = setup(env, seed)
    assume(len(sim.word) >= 1)
    f = RegionFilter(g)
    run = f.run(sim.word)
    for state, region in zip(run.states[1:], sim.regions[1:], strict=True):
        assert state.ids == (region,)
    fast = f.run_codes(encode_word(g, sim.word))
    assert fast.regions is not None  # the vectorised kernel, no loop
    assert [g.region_ids[r] for r in fast.regions.tolist()] == list(sim.regions[1:])
    h = PossibleSequences(g, sim.word, [sim.region_indices[0]])
    assert list(h.enumerate()) == [sim.regions] and h.count() == 1


@given(environments(), seeds, st.data())
def test_failing_index_of_a_corrupted_word_is_exact(env: Environment, seed: int,
                                                    data: st.DataObject) -> None:
    g, sim = setup(env, seed)
    assume(len(sim.word) >= 1)
    word = list(sim.word)
    j = data.draw(st.integers(0, len(word) - 1))
    word[j] = data.draw(st.sampled_from(g.alphabet))
    extra = data.draw(st.lists(st.sampled_from(g.alphabet), max_size=4))
    word = word + extra
    expected = reference_failure(g, word)
    run = RegionFilter(g).run(word)
    assert run.failed_at == expected
    assert RegionFilter(g).run_codes(encode_word(g, word)).failed_at == expected
    h = PossibleSequences(g, word)
    assert h.failed_at == expected and (h.count() == 0) == (expected is not None)
    if expected is not None:
        assert len(run.last_state) > 0 and len(run.states) == expected + 1


@given(ddd_environments(), seeds, st.data())
def test_ddd_corruption_fails_exactly_where_the_true_region_cannot_see_it(
        env: Environment, seed: int, data: st.DataObject) -> None:
    g, sim = setup(env, seed, steps=20)
    assume(len(sim.word) >= 2)
    j = data.draw(st.integers(1, len(sim.word) - 1))
    here = sim.region_indices[j]
    word = list(sim.word)
    word[j] = data.draw(st.sampled_from(g.alphabet))
    run = RegionFilter(g).run(word)
    if not g.successors(here, word[j]):
        # in the DDD case the state before observation j is exactly the true region
        assert run.failed_at == j and run.last_state.ids == (sim.regions[j],)
    else:
        assert run.failed_at is None or run.failed_at > j


@given(environments(), seeds, st.data())
def test_bounce_tolerance_keeps_the_truth_through_inserted_bounces(
        env: Environment, seed: int, data: st.DataObject) -> None:
    g, sim = setup(env, seed, steps=8)
    word = list(sim.word)
    regions = list(sim.region_indices)
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(word)))
        here = regions[i]
        borders = sorted({e.observation for e in g.out_edges(here)})
        assume(borders)
        # the body touches a beam bordering its region and backs out: a report, no move
        word.insert(i, data.draw(st.sampled_from(borders)))
        regions.insert(i, here)
    run = RegionFilter(g, bounce=True).run(word)
    assert run.consistent
    assert all(r in s for s, r in zip(run.states, regions, strict=True))
    h = PossibleSequences(g, word, bounce=True)
    assert h.contains(regions)


@settings(max_examples=15)
@given(undirected_environments(), seeds)
def test_counter_matches_possible_sequences_prefixes(env: Environment, seed: int) -> None:
    g, sim = setup(env, seed, steps=10)
    counter = SequenceCounter(g)
    for i, y in enumerate(sim.word):
        counter.update(y)
        prefix = sim.word[: i + 1]
        h = PossibleSequences(g, prefix)
        assert counter.count == h.count() == h._count_forward()
        assert counter.state == RegionSet(h.forward[-1].mask)
