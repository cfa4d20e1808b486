"""Chunked filtering of one long word equals the unchunked one, and both equal a plain set
simulation of docs/filters.md (an oracle that shares no code with the filter or the chunk
kernel)."""

from __future__ import annotations

import itertools
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from beamfilter import Plan, examples
from beamfilter.batch.chunks import compose, summarise
from beamfilter.batch.fleet import random_walk
from beamfilter.environment import Environment
from beamfilter.filters.region_set import RegionSet
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.filters.tables import encode_word
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.observation import Observation
from strategies import environments, seeds


def oracle(g: RegionGraph, word: list[Observation], start: set[int],
           buckets: list[int] | None) -> tuple[set[int], int | None, int, dict[int, set[int]]]:
    """Final state, first failure, number of region sequences and occupancy by plain sets."""
    succ: dict[tuple[int, Observation], set[int]] = {}
    for e in g.edges:
        succ.setdefault((e.source, e.observation), set()).add(e.target)
    state = set(start)
    counts = dict.fromkeys(start, 1)
    failed = None
    occupancy: dict[int, set[int]] = {}
    current = -1
    pending: set[int] = set()  # states of untimed events before the first timed one
    for i, y in enumerate(word):
        nxt = {v for u in state for v in succ.get((u, y), ())}
        new_counts: dict[int, int] = {}
        for u, n in counts.items():
            for v in succ.get((u, y), ()):
                new_counts[v] = new_counts.get(v, 0) + n
        if buckets is not None:
            b = buckets[i] if buckets[i] >= 0 else current
            if b < 0:
                pending |= state | nxt
            else:
                if current >= 0:
                    for gap in range(current + 1, b):
                        occupancy.setdefault(gap, set()).update(state)
                occupancy.setdefault(b, set()).update(state | nxt)
                if pending:
                    occupancy[b] |= pending
                    pending = set()
                current = b
        if not nxt:
            failed = i
            break
        state, counts = nxt, new_counts
    if failed is not None:
        return set(), failed, 0, occupancy
    return state, None, sum(counts.values()), occupancy


def corrupt(g: RegionGraph, word: list[Observation], rng: random.Random) -> list[Observation]:
    """Put a random observation somewhere (often impossible there)."""
    if not word:
        return word
    i = rng.randrange(len(word))
    return [*word[:i], rng.choice(g.alphabet), *word[i:]]


def cuts(length: int, rng: random.Random, n: int) -> list[tuple[int, int]]:
    points = sorted({0, length, *(rng.randint(0, length) for _ in range(n))})
    return list(itertools.pairwise(points)) or [(0, 0)]


@settings(max_examples=25)
@given(environments(max_obstacles=3, max_beams=6), seeds, st.integers(0, 6), st.booleans(),
       st.booleans())
def test_random_chunkings_compose_to_the_whole_and_the_oracle(
        env: Environment, seed: int, n_cuts: int, bad: bool, untimed: bool) -> None:
    g = Plan(env).graph
    rng = random.Random(seed)
    _, walk = random_walk(g, rng.randint(0, 60), seed)
    word = corrupt(g, walk, rng) if bad else walk
    codes = encode_word(g, word)
    # times: a few events per bucket, some buckets empty, some events without a time
    buckets = []
    t = rng.randint(0, 3)
    for _ in word:
        t += rng.choice([0, 0, 0, 1, 3])
        buckets.append(-1 if untimed and rng.random() < 0.2 else t)
    start = set(rng.sample(range(g.n_regions), rng.randint(1, g.n_regions)))
    initial = RegionSet.of(start)
    whole = compose([summarise(g, codes, buckets, count=True)], initial, 1.0)
    parts = [summarise(g, codes[a:b], buckets[a:b], count=True)
             for a, b in cuts(len(codes), rng, n_cuts)]
    chunked = compose(parts, initial, 1.0)
    assert chunked == whole
    final, failed, count, occupancy = oracle(g, word, start, buckets)
    assert set(whole.final) == final
    assert whole.failed_at == failed
    assert whole.count == count
    assert whole.count == PossibleSequences(g, codes, sorted(start)).count()
    assert {b: set(s) for b, s in whole.occupancy} == occupancy


def test_a_long_ambiguous_word_in_many_chunks() -> None:
    """fig3b has indistinguishable beams: counts of thousands of digits compose exactly."""
    g = examples.plan("fig3b").graph
    _, word = random_walk(g, 6000, seed=11)
    codes = encode_word(g, word)
    buckets = [i // 50 for i in range(len(codes))]
    full = RegionSet.full(g.n_regions)
    whole = compose([summarise(g, codes, buckets, count=True)], full, 60.0)
    bounds = [0, 1, 999, 1000, 2500, 4444, 6000]
    parts = [summarise(g, codes[a:b], buckets[a:b], count=True)
             for a, b in itertools.pairwise(bounds)]
    assert compose(parts, full, 60.0) == whole
    assert whole.count == PossibleSequences(g, codes).count()
    assert whole.count is not None and whole.count.bit_length() > 1000
    assert len(whole.occupancy) == 120 and whole.occupancy[1][0] == 60
