"""Other examples of the paper's Secs. 5-6: Prop. 5.2, the Fig. 11 ring, Fig. 22, Fig. 3(b)/18."""

from __future__ import annotations

import numpy as np

from beamfilter import examples
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.simulate import polyline_crossings, random_free_point, simulate
from beamfilter.topology.basis import HomotopyBasis, crossing_word
from beamfilter.topology.homotopy import homotopy_classes


def graph(name: str) -> RegionGraph:
    return examples.plan(name).graph


def test_prop_5_2_same_intervals_same_class_in_a_sufficient_environment() -> None:
    # Fig. 3(b) is sufficient: loops through the same intervals in the same order are homotopic,
    # so the class depends only on the sequence of crossed intervals
    g = graph("fig3b")
    d = g.decomposition
    assert d.sufficient
    basis = HomotopyBasis.of(g)
    seen: dict[tuple[tuple[str, ...], tuple[str, ...]], str] = {}
    x0 = (0.75, 1.5)
    for seed in range(60):
        sim = simulate(d, 6, seed=seed, closed=True, start=x0)
        key = (tuple(c.interval for c in sim.crossings), sim.regions)
        klass = str(crossing_word(basis, sim.path))
        assert seen.setdefault(key, klass) == klass


def test_fig3b_general_case_contains_every_simulated_loop() -> None:
    # the paper's example of the general case (Fig. 18): crossing, undirected and
    # indistinguishable beams
    g = graph("fig3b")
    d = g.decomposition
    basis = HomotopyBasis.of(g)
    for seed in range(25):
        x0 = random_free_point(d, np.random.default_rng(seed))
        sim = simulate(d, 15, seed=seed, closed=True, start=x0)
        r = homotopy_classes(g, sim.word, x0)
        assert r.method == "general" and r.determined
        assert crossing_word(basis, sim.path) in r.classes


def test_fig11_ring_has_the_integers_as_classes() -> None:
    # going round the ring of Fig. 11 n times is o1^n; undirected beams: each word one class
    g = graph("fig11")
    x0 = (2.5, 8.5)
    for n in range(1, 4):
        assert [str(w) for w in homotopy_classes(g, "b c a " * n, x0).classes] == \
            [" ".join(["o1"] * n)]
        assert [str(w) for w in homotopy_classes(g, "a c b " * n, x0).classes] == \
            [" ".join(["o1^-1"] * n)]


def test_fig22_sample_path_of_the_reconstruction() -> None:
    # Fig. 22: the ground-truth word bbee in the Fig. 1 environment, and a sample path of the
    # reconstructed class that produces the same word
    g = graph("fig1")
    x0 = (7.0, 3.0)
    r = homotopy_classes(g, "b b e e", x0)
    assert [str(w) for w in r.classes] == ["1"]
    path = r.representative_path("1")
    assert [str(c.observation) for c in polyline_crossings(g.decomposition, path)] == \
        ["b", "b", "e", "e"]
    assert path[0] == path[-1] == x0
