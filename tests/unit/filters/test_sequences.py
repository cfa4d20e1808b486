"""PossibleSequences (the paper's H) and SequenceCounter against brute force on small cases."""

from __future__ import annotations

import itertools
import random
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamfilter as bf
from beamfilter.environment import Beam, Environment
from beamfilter.errors import InconsistentWordError, ParseError
from beamfilter.filters import FilterError, PossibleSequences, RegionSet, SequenceCounter
from beamfilter.filters.counting import reduce_blocks
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation


def grid(n: int) -> RegionGraph:
    """An (n+1)×(n+1) grid of cells cut by undirected beams labelled h (rows) and v (columns)."""
    beams = []
    for i in range(1, n + 1):
        beams.append(Beam(f"v{i}", (i, 0), (i, n + 1), label="v"))
        beams.append(Beam(f"h{i}", (0, i), (n + 1, i), label="h"))
    env = Environment(boundary=((0, 0), (n + 1, 0), (n + 1, n + 1), (0, n + 1)),
                      beams=tuple(beams))
    return region_graph(decompose(env))


def random_walk_word(g: RegionGraph, k: int, seed: int, start: int = 0) -> list[Observation]:
    rng = random.Random(seed)
    out: dict[int, list[tuple[Observation, int]]] = {}
    for e in g.edges:
        out.setdefault(e.source, []).append((e.observation, e.target))
    u, word = start, []
    for _ in range(k):
        o, u = rng.choice(out[u])
        word.append(o)
    return word


def brute(g: RegionGraph, word: list[Observation], initial: set[int] | None = None,
          bounce: bool = False) -> list[tuple[str, ...]]:
    """Every region tuple that is a walk of G spelling the word, in lexicographic order."""
    m = g.n_regions
    starts = set(range(m)) if initial is None else initial
    moves = {(e.source, e.observation, e.target) for e in g.edges}
    if bounce:
        moves |= {(e.source, e.observation, e.source) for e in g.edges}
    ids = g.region_ids
    return [tuple(ids[r] for r in seq)
            for seq in itertools.product(range(m), repeat=len(word) + 1)
            if seq[0] in starts and all((seq[i], y, seq[i + 1]) in moves
                                        for i, y in enumerate(word))]


def small_graphs() -> list[RegionGraph]:
    gs = [region_graph(decompose(bf.examples.plan(n).environment))
          for n in ("fig3b", "fig7", "fig11", "unbounded_rays")]
    return [*gs, grid(1)]


GRAPHS = small_graphs()


@settings(max_examples=60)
@given(st.sampled_from(range(len(GRAPHS))), st.data(), st.booleans())
def test_everything_agrees_with_brute_force(which: int, data: st.DataObject,
                                            bounce: bool) -> None:
    g = GRAPHS[which]
    k = data.draw(st.integers(0, 4 if g.n_regions <= 5 else 3))
    word = data.draw(st.lists(st.sampled_from(g.alphabet), min_size=k, max_size=k))
    initial = data.draw(st.none() | st.sets(st.integers(0, g.n_regions - 1), min_size=1))
    expected = brute(g, word, initial, bounce)
    h = PossibleSequences(g, word, initial, bounce=bounce)
    assert h.count() == len(expected)
    assert h._count_forward() == len(expected) or not h.consistent
    assert list(h.enumerate()) == expected
    assert list(h.enumerate(limit=2)) == expected[:2]
    layers = [RegionSet.of({s[i] for s in expected}) for i in range(k + 1)]
    assert list(h.smooth()) == layers
    assert h.consistent == bool(expected)
    # membership of every candidate, and the first break is the first step off every walk
    for seq in itertools.islice(itertools.product(g.region_ids, repeat=k + 1), 300):
        assert h.contains(seq) == (seq in expected)
        brk = h.first_break(seq)
        if brk is None:
            assert seq in expected
        else:
            prefix_ok = [p for p in brute(g, word[:brk - 1], initial, bounce)
                         if p == seq[:brk]] if brk > 0 else []
            assert brk == 0 or prefix_ok, (seq, brk)
            assert all(s[:brk + 1] != seq[:brk + 1] for s in expected)
    counter = SequenceCounter(g, initial, bounce=bounce)
    for i, y in enumerate(word):
        counter.update(y)
        assert counter.count == len(brute(g, word[:i + 1], initial, bounce))


def test_sample_is_uniform_over_a_small_set() -> None:
    g = grid(1)
    word = random_walk_word(g, 5, seed=3)
    h = PossibleSequences(g, word)
    everything = set(h.enumerate())
    draws = h.sample(4000, seed=11)
    assert set(draws) == everything
    freq = Counter(draws)
    expected = len(draws) / len(everything)
    # a chi-square bound loose enough for a fixed seed, tight enough to catch a skewed sampler
    chi2 = sum((freq[s] - expected) ** 2 / expected for s in everything)
    assert chi2 < 3 * len(everything)
    assert h.sample(3, seed=5) == h.sample(3, seed=5)
    assert h.sample(0) == []


def test_sample_long_word_uses_checkpoints_and_stays_valid() -> None:
    g = grid(2)
    word = random_walk_word(g, 300, seed=1)
    h = PossibleSequences(g, word)
    for seq in h.sample(5, seed=2):
        assert h.contains(seq)


def test_block_count_equals_forward_count_on_long_ambiguous_words() -> None:
    for n, k, seed in [(2, 3000, 0), (3, 2000, 1), (4, 1000, 2)]:
        g = grid(n)
        h = PossibleSequences(g, random_walk_word(g, k, seed))
        c = h.count()
        assert c == h._count_forward()
        assert c.bit_length() > 62  # far beyond int64: the block path really went through


def test_reduce_blocks_keeps_the_product_exact() -> None:
    rng = np.random.default_rng(0)
    mats = rng.integers(0, 2, size=(257, 4, 4))
    blocks = reduce_blocks(mats.astype(np.float64))
    assert 1 < len(blocks) < 257
    expected = np.eye(4, dtype=object)
    for m in mats:
        expected = expected @ m.astype(object)
    got = np.eye(4, dtype=object)
    for b in blocks:
        got = got @ b.astype(object)
    assert (got == expected).all()


def test_inconsistent_word() -> None:
    g = GRAPHS[1]  # fig7
    word = [Observation("a"), Observation("a")]
    h = PossibleSequences(g, word)
    assert not h.consistent and h.failed_at == 1 and h.count() == 0
    assert list(h.enumerate()) == [] and all(not s for s in h.layers)
    with pytest.raises(InconsistentWordError):
        h.sample(1)
    with pytest.raises(InconsistentWordError):
        h.check()


def test_sequence_arguments_are_checked() -> None:
    h = PossibleSequences(GRAPHS[1], "a")
    with pytest.raises(FilterError, match="2 regions"):
        h.contains(["r1"])
    with pytest.raises(ParseError) as info:
        h.first_break(["r1", "r99"])
    assert info.value.index == 1
    assert ["r1"] not in h and "r1" not in h


def test_h_edges_and_successors() -> None:
    g = grid(1)
    word = random_walk_word(g, 6, seed=4)
    h = PossibleSequences(g, word)
    expected = brute(g, word)
    ids = g.region_ids
    for i in range(len(word)):
        pairs = {(ids[u], ids[v]) for u, v in h.edges(i)}
        assert pairs == {(s[i], s[i + 1]) for s in expected}


def test_counter_after_an_impossible_observation() -> None:
    g = GRAPHS[1]
    counter = SequenceCounter(g, ["r1"])
    start = counter.count
    first = Observation("a") if g.successors(0, Observation("a")) else Observation("a", True)
    counter.update(first)
    counter.update(first)
    assert not counter.consistent and counter.failed_at == 1 and counter.count == 0
    assert counter.update(Observation("b")) == 0 and counter.steps == 3
    assert sum(counter.last_counts.values()) >= 1 and start == 1
    assert counter.state == RegionSet()


@pytest.mark.parametrize("seed", range(4))
def test_sample_path_spells_the_word_through_a_possible_sequence(seed: int) -> None:
    from beamfilter.simulate import polyline_crossings, simulate

    g = GRAPHS[0]  # fig3b: obstacles, indistinguishable beams
    d = g.decomposition
    sim = simulate(d, 10, seed=seed)
    h = PossibleSequences(g, sim.word)
    seq, path = h.sample_path(seed=seed)
    assert h.contains(seq)
    crossings = polyline_crossings(d, path)
    assert tuple(c.observation for c in crossings) == sim.word
    assert d.locate(*path[0]).id == seq[0] and d.locate(*path[-1]).id == seq[-1]
    seq2, path2 = h.sample_path(seed=seed, start=sim.path[0])
    assert path2[0] == sim.path[0] and seq2[0] == sim.regions[0]
    assert tuple(c.observation for c in polyline_crossings(d, path2)) == sim.word


def test_sample_path_refuses_bounces_and_bad_starts() -> None:
    g = grid(1)
    h = PossibleSequences(g, [Observation("h")], bounce=True)
    stays = [s for s in h.enumerate() if s[0] == s[1]]
    assert stays  # bounce sequences exist ...
    with pytest.raises(FilterError):
        for seed in range(50):  # ... and drawing one cannot be turned into a path
            h.sample_path(seed=seed)
    plain = PossibleSequences(g, [Observation("h")], ["r1"])
    far = g.decomposition.regions[3].sample
    with pytest.raises(FilterError, match="no possible sequence starts"):
        plain.sample_path(start=far)


def test_counter_resumes_from_saved_counts() -> None:
    g = grid(2)
    word = random_walk_word(g, 40, seed=9)
    whole = SequenceCounter(g)
    for y in word[:25]:
        whole.update(y)
    saved = dict(whole.counts)
    resumed = SequenceCounter.from_counts(g, saved)
    assert resumed.count == whole.count and resumed.state == whole.state
    for y in word[25:]:
        assert resumed.update(y) == whole.update(y)
    assert resumed.count == PossibleSequences(g, word).count()
    with pytest.raises(FilterError):
        SequenceCounter.from_counts(g, {})
    with pytest.raises(FilterError):
        SequenceCounter.from_counts(g, {"r1": -2})
