"""Homotopy classes and winding numbers against the simulator's ground truth (docs/homotopy-basis.md
docs/homotopy.md and docs/simulate.md).

Soundness everywhere: the true class of a simulated loop is possible, its image with the
undetermined generators deleted is in the exact determined set, and its winding vector (by angle
sums, independently of the rays) is among the possible vectors. Tightness on sufficient DDD
collections: one class and one vector, the truth, by every method that applies.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st
from shapely.geometry import LineString

from beamfilter.environment import Environment
from beamfilter.errors import BeamfilterError, HomotopySetError
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation
from beamfilter.simulate import (
    CLEARANCE,
    SimulatedPath,
    polyline_crossings,
    random_free_point,
    simulate,
)
from beamfilter.topology.basis import HomotopyBasis, crossing_word, winding_by_angles
from beamfilter.topology.freegroup import FreeWord, abelianize, substitute
from beamfilter.topology.homotopy import (
    choose_method,
    homotopy_classes,
    invariants,
    winding_vectors,
)
from beamfilter.topology.loops import class_loop
from beamfilter.topology.results import HomotopyResult
from beamfilter.topology.winding import word_invariants
from strategies import environments, seeds, sufficient_ddd_environments, undirected_environments
from truth.compare import truth_regions


def _setup(env: Environment) -> tuple[Decomposition, RegionGraph, HomotopyBasis]:
    d = decompose(env)
    try:
        basis = HomotopyBasis.of(env)
    except BeamfilterError:  # two anchors with the same x: refused (docs/homotopy-basis.md)
        assume(False)
        raise
    return d, region_graph(d), basis


def _loop(d: Decomposition, seed: int, steps: int, closed: bool = True) -> SimulatedPath:
    rng = np.random.default_rng(seed)
    truth = truth_regions(d)  # a disagreement with the exact truth fails the test
    try:
        x0 = random_free_point(d, rng)
        return simulate(d, steps, seed=seed, closed=closed, start=x0, truth=truth)
    except BeamfilterError:  # the simulator found no way home in a cramped environment
        assume(False)
        raise


def _project(word: FreeWord, keep: tuple[str, ...]) -> FreeWord:
    return substitute(word, {g: FreeWord.generator(g) for g in keep})


def _check_representatives(d: Decomposition, basis: HomotopyBasis, r: HomotopyResult,
                           word: tuple[Observation, ...]) -> None:
    # whether or not the result is determined, the path drawn for a class has that class
    for c in r.classes.enumerate(3):
        rep = r.representative_path(c)
        assert tuple(x.observation for x in polyline_crossings(d, rep)) == word
        assert crossing_word(basis, [*rep, *r.closing[1:]]) == c
        assert r.classes.contains_path(rep)


def _check_sound(env: Environment, seed: int, steps: int) -> None:
    d, g, basis = _setup(env)
    sim = _loop(d, seed, steps)
    x0 = sim.path[0]
    truth = crossing_word(basis, sim.path)
    angles = winding_by_angles(basis, sim.path)
    # the exponent sums of the true class are the angle sums (docs/homotopy.md)
    assert abelianize(truth, basis.generators) == angles
    r = homotopy_classes(g, sim.word, x0, method="general")
    keep = r.determined_generators
    assert _project(truth, keep) in r.determined_classes
    assert r.check(truth) != "impossible"
    assert r.classes.count() >= 1
    if r.determined:
        assert truth in r.classes
        assert r.classes.contains_path(sim.path)
        # a representative path of the true class produces the same word (Fig. 22b)
        rep = r.representative_path(truth)
        assert tuple(c.observation for c in polyline_crossings(d, rep)) == sim.word
        assert crossing_word(basis, rep) == truth
    _check_representatives(d, basis, r, sim.word)
    w = winding_vectors(g, sim.word, x0, method="general")
    assert w.generators == keep
    assert {k: angles[k] for k in keep} in w.vectors
    # the vectors are exactly the abelianised classes when the classes are exact
    if r.determined:
        expect = sorted({tuple(abelianize(c, keep).values()) for c in r.classes})
        assert [tuple(v.values()) for v in w.vectors] == expect


@given(env=environments(), seed=seeds, steps=st.integers(1, 12))
def test_general_method_contains_the_truth(env: Environment, seed: int, steps: int) -> None:
    _check_sound(env, seed, steps)


@given(env=undirected_environments(), seed=seeds, steps=st.integers(1, 12))
def test_general_method_contains_the_truth_with_indistinguishable_beams(
        env: Environment, seed: int, steps: int) -> None:
    _check_sound(env, seed, steps)


@given(env=sufficient_ddd_environments(), seed=seeds, steps=st.integers(1, 12))
def test_sufficient_ddd_gives_exactly_the_truth_by_every_method(
        env: Environment, seed: int, steps: int) -> None:
    d, g, basis = _setup(env)
    assert d.sufficient
    sim = _loop(d, seed, steps)
    x0 = sim.path[0]
    truth = crossing_word(basis, sim.path)
    angles = winding_by_angles(basis, sim.path)
    methods = ["general", "forest"] + (["perfect"] if choose_method(g) == "perfect" else [])
    assert choose_method(g) in ("perfect", "forest")
    for method in methods:
        r = homotopy_classes(g, sim.word, x0, method=method)
        assert r.determined and r.method == method
        assert [str(c) for c in r.classes] == [str(truth)], method
        w = winding_vectors(g, sim.word, x0, method=method)
        assert w.vectors == (angles,), method
    inv = invariants(g, sim.word, x0, method="general", order=2)
    assert inv == [word_invariants(truth, basis.generators, 2)]
    assert invariants(g, sim.word, x0, method="forest", order=2) == inv


@given(env=environments(), seed=seeds, steps=st.integers(1, 10))
def test_open_paths_are_closed_by_the_reported_closing_path(
        env: Environment, seed: int, steps: int) -> None:
    d, g, basis = _setup(env)
    sim = _loop(d, seed, steps, closed=False)
    x0, x1 = sim.path[0], sim.path[-1]
    r = homotopy_classes(g, sim.word, x0, end=x1, method="general")
    closed = list(sim.path) + list(r.closing[1:])
    truth = crossing_word(basis, closed)
    assert r.check(truth) != "impossible"
    assert r.classes.path_class(sim.path) == truth
    # independently of the rays: the exponent sums are the angle sums around the anchors
    assert abelianize(r.classes.path_class(sim.path), basis.generators) == \
        winding_by_angles(basis, closed)
    _check_representatives(d, basis, r, sim.word)
    if r.determined:
        assert truth in r.classes
        w = winding_vectors(g, sim.word, x0, end=x1)
        assert winding_by_angles(basis, closed) in w.vectors


@given(env=sufficient_ddd_environments(), seed=seeds, steps=st.integers(1, 10))
def test_open_paths_agree_across_methods(env: Environment, seed: int, steps: int) -> None:
    d, g, basis = _setup(env)
    sim = _loop(d, seed, steps, closed=False)
    x0, x1 = sim.path[0], sim.path[-1]
    general = homotopy_classes(g, sim.word, x0, end=x1, method="general")
    forest = homotopy_classes(g, sim.word, x0, end=x1, method="forest")
    assert list(general.classes) == list(forest.classes)
    assert general.classes.count() == 1
    truth = crossing_word(basis, list(sim.path) + list(general.closing[1:]))
    assert next(iter(general.classes)) == truth
    vectors = winding_vectors(g, sim.word, x0, end=x1, method="forest").vectors
    assert vectors == winding_vectors(g, sim.word, x0, end=x1, method="general").vectors


@given(env=environments(), seed=seeds, data=st.data())
def test_class_loops_stay_strictly_inside_x_with_the_exact_class(
        env: Environment, seed: int, data: st.DataObject) -> None:
    d, g, basis = _setup(env)
    assume(basis.generators)
    try:
        x0 = random_free_point(d, np.random.default_rng(seed))
    except BeamfilterError:  # a cramped environment with no room away from the beams
        assume(False)
        raise
    letters = data.draw(st.lists(st.tuples(st.sampled_from(basis.generators),
                                           st.sampled_from([1, -1])), min_size=1, max_size=4))
    w = FreeWord.from_letters(letters)
    assume(w.letters)
    try:
        loop = class_loop(g, w, x0)
    except HomotopySetError as exc:  # refused by design: x0 within a ray's cut strip
        assume("imaginary ray" not in str(exc))
        raise
    assert loop[0] == loop[-1] == x0
    assert crossing_word(basis, loop) == w
    assert winding_by_angles(basis, loop) == abelianize(w, basis.generators)
    line = LineString(loop)
    assert env.free_space.contains(line)
    # X is open: the loop keeps at least the simulator's clearance from every obstacle and wall
    keep = 0.95 * CLEARANCE * d.environment.tolerance
    assert all(o.shape.distance(line) >= keep for o in d.environment.obstacles)
    assert d.environment.free_space.exterior.distance(line) >= keep
    # a path the simulator accepts, whose sensor word allows the class drawn
    word = [c.observation for c in polyline_crossings(d, loop)]
    r = homotopy_classes(g, word, x0, method="general")
    assert r.check(w) != "impossible"
    if r.determined:
        assert w in r.classes
