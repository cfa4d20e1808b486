"""The simulator's homotopy ground truth (docs/simulate.md) and the sample-path embedding of G.

The true class of a simulated loop is the crossing word of its polyline with the rays; the true
winding numbers are angle sums around the anchors, computed without the rays. The two must agree
(exponent sums), and on every sufficient environment, whatever its beams, the true class must equal
the class of the loop rebuilt from the *true walk* through the sample paths of
docs/homotopy-basis.md's general method: that checks the sample paths and the basis together against
an independent truth.
"""

from __future__ import annotations

import pytest
from hypothesis import assume, example, given

import beamfilter as bf
from beamfilter.environment import Environment
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.geometry.region_paths import region_path
from beamfilter.graph.region_graph import region_graph
from beamfilter.graph.sample_paths import walk_path
from beamfilter.simulate import SimulatedPath, simulate
from beamfilter.testing import random_environment
from beamfilter.topology.basis import HomotopyBasis, crossing_word, winding_by_angles
from beamfilter.topology.beam_basis import edge_words
from beamfilter.topology.freegroup import FreeWord, abelianize
from strategies import environments, seeds
from truth.compare import truth_regions

NAMES = bf.examples.names()


def check_truth(env: Environment, seed: int, n: int) -> None:
    d = decompose(env)
    g = region_graph(d)
    basis = HomotopyBasis.of(env)
    words = edge_words(g, basis)
    index = {(e.interval, e.forward): k for k, e in enumerate(g.edges)}
    regions = truth_regions(d)
    for k in range(n):
        sim = simulate(d, 12, seed=seed + k, closed=True, truth=regions)
        truth = crossing_word(basis, sim.path)
        assert abelianize(truth, basis.generators) == winding_by_angles(basis, sim.path)
        if d.sufficient:
            walk = [index[(c.interval, c.forward)] for c in sim.crossings]
            assert rebuilt(d, basis, words, sim, walk) == truth
            # the same through the concatenated polyline of the walk
            poly = walk_path(g, walk, sim.path[0], sim.path[-1])
            assert crossing_word(basis, poly) == truth


def rebuilt(d: Decomposition, basis: HomotopyBasis, words: tuple[FreeWord, ...],
            sim: SimulatedPath, walk: list[int]) -> FreeWord:
    """x0 → sample point, the walk's sample paths, sample point → x0: the general method."""
    start = sim.region_indices[0]
    head = crossing_word(basis, region_path(d, start, sim.path[0], d.regions[start].sample))
    return FreeWord.product([head, *(words[k] for k in walk), head.inverse()])


@pytest.mark.parametrize("name", NAMES)
def test_truth_on_examples(name: str) -> None:
    check_truth(bf.examples.plan(name).environment, seed=7, n=8)


@given(environments(), seeds)
def test_truth_on_random_environments(env: Environment, seed: int) -> None:
    check_truth(env, seed, 2)


@given(environments("sufficient_ddd"), seeds)
def test_truth_on_random_sufficient_environments(env: Environment, seed: int) -> None:
    check_truth(env, seed, 2)


@given(environments("undirected"), seeds)
# a closed walk no chain of moves could bring home: it now retraces its whole trail
@example(random_environment(604800, "undirected", bounded=False), 604800)
def test_truth_with_indistinguishable_beams(env: Environment, seed: int) -> None:
    assume(decompose(env).sufficient)
    check_truth(env, seed, 2)
