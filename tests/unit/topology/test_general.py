"""The general method (Sec. 5.3) and the front door on the example environments."""

from __future__ import annotations

import dataclasses
import itertools
import json

import pytest
from shapely.geometry import LineString

import beamfilter as bf
from beamfilter.errors import (
    HomotopySetError,
    InconsistentWordError,
    LocationError,
    MethodError,
    NoLoopError,
)
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.simulate import polyline_crossings, simulate
from beamfilter.topology.basis import HomotopyBasis, crossing_word, winding_by_angles
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.general import (
    closing_path,
    edge_words,
    general_classes,
    general_classes_by_regions,
    general_walks,
)
from beamfilter.topology.homotopy import (
    choose_method,
    homotopy_classes,
    homotopy_classes_by_regions,
    invariants,
    winding_vectors,
)
from beamfilter.topology.loops import class_loop
from beamfilter.topology.results import HomotopyResult, WindingResult


def graph(name: str) -> RegionGraph:
    return bf.examples.plan(name).graph


def brute_classes(g: RegionGraph, word: str, x0: tuple[float, float]) -> set[FreeWord]:
    """Every walk of H multiplied out one by one (the paper's steps 1-5 of Sec. 5.3)."""
    walks, _ = general_walks(g, word, x0)
    out = set()
    for path in itertools.product(*walks.steps):
        if path and (path[0][0] not in walks.starts or path[-1][1] not in walks.ends):
            continue
        if any(a[1] != b[0] for a, b in itertools.pairwise(path)):
            continue
        start = path[0][0] if path else next(iter(walks.starts))
        end = path[-1][1] if path else start
        out.add(FreeWord.product([walks.starts[start], *(walks.edge_words[e] for *_, e in path),
                                  walks.ends[end]]))
    return out


def test_edge_words_of_the_two_directions_are_inverse() -> None:
    for name in ("fig1", "fig3b", "ambiguous", "unbounded_rays", "insufficient"):
        g = graph(name)
        words = edge_words(g)
        assert len(words) == len(g.edges)
        by_interval: dict[str, list[FreeWord]] = {}
        for e, w in zip(g.edges, words, strict=True):
            by_interval.setdefault(e.interval, []).append(w)
        for pair in by_interval.values():
            assert pair[0] == pair[1].inverse()


def test_ambiguous_fixture_matches_brute_force() -> None:
    g = graph("ambiguous")
    for k in range(0, 7, 2):  # loops cross the row of beams an even number of times
        word = " ".join(["a"] * k)
        s = general_classes(g, word, (13, 7))
        truth = brute_classes(g, word, (13, 7))
        assert set(s) == truth and s.count() == len(truth)


def test_ambiguous_fixture_grows_exponentially() -> None:
    g = graph("ambiguous")
    r = homotopy_classes(g, " ".join(["a"] * 24), (13, 7))
    assert r.walks is not None and r.walks.walk_count() == 5**24 >= 2**40
    assert r.count() >= 2**20
    assert r.classes.states < 200
    # the class of a simulated loop is in the set
    d = g.decomposition
    sim = simulate(d, 30, seed=3, closed=True, start=(13, 7))
    truth = crossing_word(HomotopyBasis.of(g), sim.path)
    assert truth in homotopy_classes(g, sim.word, (13, 7)).classes


def test_fig11_ring_each_way() -> None:
    g = graph("fig11")
    x0 = (2.5, 8.5)  # r2, top left
    clockwise = homotopy_classes(g, "a c b", x0)
    counter = homotopy_classes(g, "b c a", x0)
    assert [str(w) for w in clockwise.classes] == ["o1^-1"]
    assert [str(w) for w in counter.classes] == ["o1"]
    twice = homotopy_classes(g, "b c a b c a", x0)
    assert [str(w) for w in twice.classes] == ["o1 o1"]
    assert winding_vectors(g, "b c a b c a", x0).vectors == ({"o1": 2},)


def test_open_path_is_closed_by_the_straight_segment() -> None:
    g = graph("fig11")
    # from r2 across a and c into r1, closed by the segment back up through b
    r = homotopy_classes(g, "a c", (2.5, 8.5), end=(1, 2))
    assert r.closing == ((1.0, 2.0), (2.5, 8.5))
    assert [str(w) for w in r.classes] == ["o1^-1"]
    assert r.classes.path_class([(2.5, 8.5), (8, 8.5), (8, 1.5), (1, 2)]) == \
        FreeWord.parse("o1^-1")
    with pytest.raises(HomotopySetError, match="basepoint"):
        r.classes.path_class([(2, 8.5), (8, 8.5), (8, 1.5), (1, 2)])


def test_closing_through_the_regions_when_the_segment_leaves_x() -> None:
    g = graph("fig1")
    d = g.decomposition
    a, b = (7.0, 3.0), (1.5, 4.0)  # the segment between them passes through o1
    assert not d.environment.free_space.covers(LineString([b, a]))
    closing = closing_path(g, a, b)
    assert closing[0] == b and closing[-1] == a
    assert d.environment.free_space.covers(LineString(closing))
    sim = simulate(d, 8, seed=11, start=a)
    x1 = sim.path[-1]
    r = homotopy_classes(g, sim.word, a, end=x1)
    truth = crossing_word(HomotopyBasis.of(g), list(sim.path) + list(r.closing[1:]))
    assert truth in r.classes


def test_insufficient_environment_reports_what_is_determined() -> None:
    g = graph("insufficient")
    basis = HomotopyBasis.of(g)
    x0 = (1, 4)
    r = homotopy_classes(g, "b' b", x0)
    assert not r.sufficient and not r.determined
    assert r.enclosing == {"r2": ("o2",)} and r.visited == {"r2": ("o2",)}
    assert r.undetermined == ("o2",) and r.determined_generators == ("o1",)
    # a loop that went round o2 in r2 gives the same word; its class is undetermined, not
    # impossible, and its o1 part is exact
    loop = [(1, 4), (1, 1), (7, 1), (11, 1), (11, 7), (7, 7), (7, 1), (1, 1), (1, 4)]
    d = g.decomposition
    assert [str(c.observation) for c in polyline_crossings(d, loop)] == ["b'", "b"]
    truth = crossing_word(basis, loop)
    assert truth == FreeWord.parse("o2")
    assert truth not in r.classes and r.check(truth) == "undetermined"
    assert r.check("o1") == "impossible" and r.check("1") == "possible"
    assert winding_vectors(g, "b' b", x0).vectors == ({"o1": 0},)
    assert winding_vectors(g, "b' b", x0).undetermined == ("o2",)
    # staying west of b never visits r2: then everything is determined
    west = homotopy_classes(g, "a a'", x0)
    assert not west.sufficient and west.determined and west.visited == {}


def test_inconsistent_words_are_reported_with_their_index() -> None:
    g = graph("insufficient")
    with pytest.raises(InconsistentWordError) as err:
        homotopy_classes(g, "b' b b", (1, 4))
    assert err.value.index == 2
    with pytest.raises(NoLoopError, match="r1"):
        homotopy_classes(g, "b'", (1, 4))
    with pytest.raises(LocationError):
        homotopy_classes(g, "", (3, 4))  # inside o1


def test_methods_and_their_reasons() -> None:
    assert choose_method(graph("perfect")) == "perfect"
    assert choose_method(graph("fig1")) == "general"
    with pytest.raises(MethodError, match="undirected"):
        homotopy_classes(graph("fig1"), "a", (1, 1), method="forest")
    with pytest.raises(MethodError, match="unknown method"):
        choose_method(graph("fig1"), "fastest")


def test_perfect_forest_and_general_agree_on_the_perfect_example() -> None:
    g = graph("perfect")
    d = g.decomposition
    basis = HomotopyBasis.of(g)
    for seed in range(8):
        sim = simulate(d, 12, seed=seed, closed=True, start=(0.5, 0.5))
        truth = crossing_word(basis, sim.path)
        answers = {m: list(homotopy_classes(g, sim.word, (0.5, 0.5), method=m).classes)
                   for m in ("perfect", "forest", "general")}
        assert answers == {m: [truth] for m in answers}
        vectors = {m: winding_vectors(g, sim.word, (0.5, 0.5), method=m).vectors
                   for m in answers}
        assert vectors == {m: (winding_by_angles(basis, sim.path),) for m in answers}


def test_grouped_by_start_and_end_region() -> None:
    g = graph("fig11")
    groups = homotopy_classes_by_regions(g, "b c")
    # only r2 -(b)-> r1 -(c)-> r3 spells the word; closed from r3's sample point straight back
    # to r2's (across beam a, which only the rays matter for), it goes once round o1
    assert list(groups) == [("r2", "r3")]
    assert [str(w) for w in groups[("r2", "r3")].classes] == ["o1"]
    assert list(general_classes_by_regions(g, "b c", starts=["r2", "r3"])) == [("r2", "r3")]
    with pytest.raises(InconsistentWordError):
        general_classes_by_regions(g, "b c", starts=["r1"])


def test_invariants_of_a_set() -> None:
    g = graph("ambiguous")
    inv = invariants(g, "a a", (13, 7), order=2)
    classes = homotopy_classes(g, "a a", (13, 7)).classes
    winds = {tuple(abelianize(c, classes.generators).values()) for c in classes}
    assert {tuple(i["winding"].values()) for i in inv} == winds


def test_class_loop_draws_any_class() -> None:
    for name, x0 in (("fig1", (1, 1)), ("ambiguous_grid", (2, 2)), ("unbounded_rays", (8, 3))):
        g = graph(name)
        basis = HomotopyBasis.of(g)
        gens = basis.generators
        words = [FreeWord.from_letters([(gens[i % len(gens)], (-1) ** (i // 2))
                                        for i in range(n)]) for n in range(0, 5)]
        for w in words:
            loop = class_loop(g, w, x0)
            assert loop[0] == loop[-1] == (float(x0[0]), float(x0[1]))
            assert crossing_word(basis, loop) == w
            if len(loop) > 1:
                assert g.decomposition.environment.free_space.covers(LineString(loop))
            assert winding_by_angles(basis, loop) == abelianize(w, gens)


def test_class_loop_refuses_a_basepoint_on_a_ray() -> None:
    g = graph("fig1")
    with pytest.raises(HomotopySetError, match="ray"):
        class_loop(g, "o1", (3.0, 7.0))  # on o1's ray (anchor (3, 6))


def test_representative_paths_produce_the_word() -> None:
    g = graph("ambiguous")
    d = g.decomposition
    word = "a a a a"
    r = homotopy_classes(g, word, (13, 7))
    for c in r.classes.enumerate(20):
        path = r.representative_path(c)
        assert [str(x.observation) for x in polyline_crossings(d, path)] == word.split()
        assert crossing_word(r.basis, path) == c


def test_an_open_path_in_one_holed_region_is_drawn_through_the_sample_point() -> None:
    # The region of both ends encloses an obstacle: the direct path between them winds
    # differently from x0 -> sample -> x1, which is what the classes are computed along.
    from beamfilter.testing import random_environment

    env = random_environment(2, "general")
    d = decompose(env)
    g = region_graph(d)
    sim = simulate(d, 5, seed=1, closed=False)
    r = homotopy_classes(g, sim.word, sim.path[0], end=sim.path[-1], method="general")
    classes = list(r.classes.enumerate(5))
    assert classes
    for c in classes:
        rep = r.representative_path(c)
        assert r.classes.path_class(rep) == c
        assert r.classes.contains_path(rep)
        assert tuple(x.observation for x in polyline_crossings(d, rep)) == sim.word


def test_path_class_refuses_a_path_through_an_obstacle() -> None:
    g = graph("perfect")
    r = homotopy_classes(g, "", (4, 0.5), method="general")
    around = [(4, 0.5), (4, 1), (8, 1), (8, 0.5), (4, 0.5)]
    assert r.classes.contains_path(around)
    with pytest.raises(HomotopySetError, match=r"segment 2 .*\(4, 2\.5\) to \(8, 2\.5\)"):
        r.classes.path_class([(4, 0.5), (4, 2.5), (8, 2.5), (8, 0.5), (4, 0.5)])
    with pytest.raises(HomotopySetError, match="segment 1"):
        r.classes.contains_path([(4, 0.5), (13, 0.5), (4, 0.5)])  # out through the wall


def test_check_refuses_a_generator_not_in_the_basis() -> None:
    g = graph("insufficient")
    r = homotopy_classes(g, "", (7, 4))
    with pytest.raises(HomotopySetError, match="'o9'"):
        r.check("o1 o9^2")
    assert r.check("o1") == "impossible"


def test_results_are_keyword_only_frozen_values() -> None:
    g = graph("perfect")
    w = winding_vectors(g, "a b a b'", (0.5, 0.5), order=2)
    assert hash(w) == hash(winding_vectors(g, "a b a b'", (0.5, 0.5), order=2))
    assert w == winding_vectors(g, "a b a b'", (0.5, 0.5), order=2)
    assert w != winding_vectors(g, "a b", (0.5, 0.5), order=2)
    with pytest.raises(TypeError):
        w.vectors[0]["o1"] = 5  # type: ignore[index]
    assert w.invariants is not None
    with pytest.raises(TypeError):
        w.invariants[0]["winding"]["o1"] = 5  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        w.method = "general"  # type: ignore[misc]
    assert json.loads(json.dumps(w.to_json()))["vectors"] == [{"o1": 2, "o2": 0, "o3": 0}]
    r = homotopy_classes(g, "a b a' b'", (0.5, 0.5))
    with pytest.raises(TypeError):
        r.enclosing["r1"] = ()  # type: ignore[index]
    with pytest.raises(TypeError):
        HomotopyResult(r.classes, r.classes)  # type: ignore[misc]
    with pytest.raises(TypeError):
        WindingResult(w.vectors, w.generators)  # type: ignore[misc]
