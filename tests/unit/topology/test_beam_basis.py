"""Perfect and sufficient DDD collections (Props. 5.1–5.3, Sec. 6.1–6.2), against the simulator."""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import given

import beamfilter as bf
from beamfilter.environment import Beam, Environment, Obstacle
from beamfilter.errors import InconsistentWordError, MethodError, NotALoopError, UnknownNameError
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.io.geojson import load_environment
from beamfilter.observation import Observation
from beamfilter.simulate import polyline_crossings, simulate
from beamfilter.topology.basis import (
    HomotopyBasis,
    crossing_word,
    true_class,
    winding_around,
    winding_by_angles,
)
from beamfilter.topology.beam_basis import (
    beam_loop_paths,
    beam_loop_words,
    edge_words,
    forest_class,
    perfect_class,
    sufficient_forest,
)
from beamfilter.topology.beam_collections import (
    ddd_problem,
    is_perfect,
    is_sufficient_ddd,
    perfect_problem,
)
from beamfilter.topology.beam_winding import (
    WindingCounter,
    beam_counts,
    winding_counters,
    winding_table,
)
from beamfilter.topology.freegroup import FreeWord, abelianize, substitute
from beamfilter.words import Alphabet, parse_word
from strategies import seeds, sufficient_ddd_environments

# The strategy's upward rays can cross each other beyond the wall of an unbounded environment,
# which makes the beams not disjoint; those draws are not what these tests are about.
SUFFICIENT_DDD = sufficient_ddd_environments().filter(is_sufficient_ddd)
# The strategy's first beams join every obstacle upwards to the wall: alone, they are a perfect
# collection unless a join ends on another obstacle.
PERFECT = sufficient_ddd_environments().map(
    lambda env: replace(env, beams=env.beams[:len(env.obstacles)])).filter(is_perfect)


def _load(name: str) -> Environment:
    env = load_environment(bf.examples.path(name))  # as read: replaced below, then validated
    if name == "sufficient_tree":
        # o1 and o3 both have their topmost-leftmost vertex at x = 2 (docs/homotopy-basis.md refuses
        # that)
        obstacles = tuple(replace(o, anchor=(2.5, 3.5)) if o.id == "o3" else o
                          for o in env.obstacles)
        env = replace(env, obstacles=obstacles)
    return env


def _setup(env: Environment) -> tuple[RegionGraph, HomotopyBasis]:
    g = region_graph(decompose(env))
    return g, HomotopyBasis.of(env)


# --- recognising the collections ---------------------------------------------------------------


def test_example_collections_are_recognised() -> None:
    assert is_perfect(_load("perfect")) and is_sufficient_ddd(_load("perfect"))
    assert not is_perfect(_load("sufficient_tree")) and is_sufficient_ddd(_load("sufficient_tree"))
    assert "undirected" in (ddd_problem(_load("fig1")) or "")
    assert "undirected" in (ddd_problem(_load("fig3b")) or "")
    assert "encloses obstacle(s) o2" in (ddd_problem(_load("insufficient")) or "")
    assert "undirected" in (perfect_problem(_load("fig11")) or "")


def _square(cx: float, cy: float) -> tuple[tuple[float, float], ...]:
    return ((cx - 1, cy - 1), (cx + 1, cy - 1), (cx + 1, cy + 1), (cx - 1, cy + 1))


BOX = ((0.0, 0.0), (12.0, 0.0), (12.0, 12.0), (0.0, 12.0))


@pytest.mark.parametrize("beams, why", [
    ((Beam("a", (3, 4), (3, 12), label="a", directed=True),), "'o2' has no beam"),
    ((Beam("a", (3, 4), (3, 12), label="a", directed=True),
      Beam("b", (4, 3), (8, 3), label="b", directed=True)), "joins o1 and o2"),
    ((Beam("a", (3, 4), (3, 12), label="a", directed=True),
      Beam("b", (3, 2), (3, 0), label="b", directed=True),
      Beam("c", (9, 4), (9, 12), label="c", directed=True)), "two beams"),
    ((Beam("a", (3, 4), (3, 12), label="a", directed=True),
      Beam("b", (9, 4), (9, 8), label="b", directed=True)), "joins o2 and nothing"),
])
def test_perfect_needs_one_outer_beam_per_obstacle(beams: tuple, why: str) -> None:
    env = Environment(boundary=BOX, obstacles=(Obstacle("o1", _square(3, 3)),
                                               Obstacle("o2", _square(9, 3))), beams=beams)
    problem = perfect_problem(env)
    assert problem is not None and why in problem
    assert not is_perfect(env)


@pytest.mark.parametrize("beams, why", [
    ((Beam("a", (3, 4), (3, 12), label="a", directed=True),
      Beam("b", (9, 4), (9, 12), label="a", directed=True)), "share the label"),
    ((Beam("a", (3, 4), (3, 12), label="a", directed=True),
      Beam("b", (9, 4), (9, 12), label="b", directed=True),
      Beam("c", (0, 8), (12, 8), label="c", directed=True)), "cut into 2 intervals"),
])
def test_ddd_needs_distinguishable_disjoint_beams(beams: tuple, why: str) -> None:
    env = Environment(boundary=BOX, obstacles=(Obstacle("o1", _square(3, 3)),
                                               Obstacle("o2", _square(9, 3))), beams=beams)
    assert why in (ddd_problem(env) or "") and not is_sufficient_ddd(env)


def test_methods_refuse_collections_they_do_not_cover() -> None:
    g, basis = _setup(_load("sufficient_tree"))
    with pytest.raises(MethodError, match="not a perfect collection"):
        perfect_class(g, (), basis)
    g7 = region_graph(decompose(_load("fig7")))
    with pytest.raises(MethodError, match="undirected"):
        sufficient_forest(g7)
    with pytest.raises(MethodError, match="undirected"):
        winding_counters(g7, ())


# --- the forest --------------------------------------------------------------------------------


def check_forest(g: RegionGraph, basis: HomotopyBasis | None) -> None:
    f = sufficient_forest(g)
    env = g.decomposition.environment
    labels = set(env.labels)
    assert set(f.tree) | set(f.beams) | set(f.dangling) == labels
    assert len(f.tree) + len(f.beams) + len(f.dangling) == len(labels)
    assert len(f.tree) == g.n_regions - 1  # a spanning tree of G
    for u in range(g.n_regions):  # tree paths really lead from the root to every region
        region = f.root
        for k in f.path_to(u):
            assert g.edges[k].source == region
            region = g.edges[k].target
        assert region == u
    loops = beam_loop_paths(g, f)
    assert sorted(loops) == sorted(f.beams)
    table = winding_table(g, f)
    anchors = {o.id: o.anchor_point for o in env.obstacles}
    for label, path in loops.items():
        assert path[0] == path[-1] == g.decomposition.regions[f.root].sample
        kept = [c for c in polyline_crossings(g.decomposition, path) if c.beam in f.beams]
        assert [(c.beam, c.forward) for c in kept] == [(label, True)]
        # a forest beam's loop encloses something (that is why it is in the forest)
        assert any(table[label].values())
        assert table[label] == winding_around(anchors, path)
    if basis is not None:
        words = beam_loop_words(g, basis, f)
        for label, w in words.items():
            assert abelianize(w, basis.generators) == table[label]


def test_forest_of_sufficient_tree() -> None:
    g, basis = _setup(_load("sufficient_tree"))
    check_forest(g, basis)
    f = sufficient_forest(g)
    table = winding_table(g, f)
    # the paper's Fig. 17 reading: every beam's loop goes round what hangs below it in its tree
    assert {b: sorted(o for o, n in row.items() if n) for b, row in table.items()} == {
        "b": ["o1", "o3"], "c": ["o1", "o2", "o3"], "d": ["o3"], "e": ["o4"]}


@given(SUFFICIENT_DDD)
def test_forest_on_random_sufficient_collections(env: Environment) -> None:
    check_forest(region_graph(decompose(env)), HomotopyBasis.of(env))


def test_dangling_beams_are_deleted_because_their_loops_are_trivial() -> None:
    env = Environment(boundary=BOX, obstacles=(Obstacle("o1", _square(4, 4)),), beams=(
        Beam("a", (4, 5), (4, 12), label="a", directed=True),
        Beam("d", (5, 4), (8, 4), label="d", directed=True),       # from o1 into the room
        Beam("e", (8, 8), (10, 10), label="e", directed=True),     # floating
    ))
    g, basis = _setup(env)
    f = sufficient_forest(g)
    assert f.beams == ("a",) and f.dangling == ("d", "e") and f.tree == ()
    by_edge = {(e.observation.label, e.forward): w for e, w in zip(g.edges, edge_words(g, basis),
                                                                   strict=True)}
    assert by_edge[("d", True)].is_identity and by_edge[("e", True)].is_identity
    assert by_edge[("a", True)] == FreeWord.parse("o1")


# --- tightness against the simulator -----------------------------------------------------------


def check_loops(env: Environment, seed: int, n: int, *, perfect: bool = False) -> None:
    g, basis = _setup(env)
    d = g.decomposition
    f = sufficient_forest(g)
    for k in range(n):
        sim = simulate(d, 12, seed=seed + k, closed=True)
        truth = crossing_word(basis, sim.path)
        assert forest_class(g, sim.word, f, basis, basepoint=sim.path[0]) == truth
        if perfect:
            assert perfect_class(g, sim.word, basis, basepoint=sim.path[0]) == truth
        angles = winding_by_angles(basis, sim.path)
        assert winding_counters(g, sim.word, f) == angles
        assert abelianize(truth, basis.generators) == angles
        # an open path, closed by the straight segment back (docs/homotopy-basis.md)
        open_sim = simulate(d, 8, seed=seed + 1000 + k)
        got = forest_class(g, open_sim.word, f, basis, basepoint=open_sim.path[0],
                           end=open_sim.path[-1])
        assert got == true_class(basis, open_sim.path)


@pytest.mark.parametrize("name", ["perfect", "sufficient_tree"])
def test_examples_give_exactly_the_true_class(name: str) -> None:
    check_loops(_load(name), seed=11, n=12, perfect=name == "perfect")


@given(SUFFICIENT_DDD, seeds)
def test_random_sufficient_collections_give_exactly_the_true_class(env: Environment,
                                                                   seed: int) -> None:
    check_loops(env, seed, 2, perfect=is_perfect(env))


@given(PERFECT, seeds)
def test_random_perfect_collections_give_exactly_the_true_class(env: Environment,
                                                                seed: int) -> None:
    g, basis = _setup(env)
    # every loop is a conjugate of one generator or its inverse: Prop. 5.1's renaming
    for label, word in beam_loop_words(g, basis).items():
        assert sorted(abs(n) for n in abelianize(word, basis.generators).values()) == [
            0] * (len(basis.generators) - 1) + [1], label
    check_loops(env, seed, 2, perfect=True)


def test_without_basepoint_the_loop_is_based_at_the_root_sample() -> None:
    env = _load("sufficient_tree")
    g, basis = _setup(env)
    d = g.decomposition
    f = sufficient_forest(g)
    root = d.regions[f.root].sample
    for seed in range(5):
        sim = simulate(d, 10, seed=seed, start=root, closed=True)
        assert forest_class(g, sim.word, f, basis) == crossing_word(basis, sim.path)


def test_perfect_class_is_the_renaming_of_prop_5_1() -> None:
    env = _load("perfect")
    g, basis = _setup(env)
    loops = beam_loop_words(g, basis)
    assert {k: str(v) for k, v in loops.items()} == {"a": "o1", "b": "o2", "c": "o3"}
    alphabet = Alphabet.of(env)
    for text in ["", "a", "a b' c", "a a' b", "c c b a' b' c'"]:
        word = parse_word(text, alphabet)
        beam_word = FreeWord.from_letters((o.label, -1 if o.negative else 1) for o in word)
        assert perfect_class(g, word, basis) == substitute(beam_word, loops)


def test_prop_5_3_delete_tree_letters_and_map_the_rest_to_loops() -> None:
    """From the root's sample point, the class is the plain image product (no conjugation)."""
    env = _load("sufficient_tree")
    g, basis = _setup(env)
    f = sufficient_forest(g)
    images = beam_loop_words(g, basis, f)
    root = g.decomposition.regions[f.root].sample
    seen_tree_letter = False
    for seed in range(8):
        sim = simulate(g.decomposition, 14, seed=seed, start=root, closed=True)
        seen_tree_letter |= any(o.label in f.tree for o in sim.word)
        product = FreeWord.product([images[o.label].inverse() if o.negative
                                    else images[o.label]
                                    for o in sim.word if o.label in f.beams])
        assert product == crossing_word(basis, sim.path)
    assert seen_tree_letter


def test_words_that_are_not_loops_are_reported() -> None:
    env = _load("sufficient_tree")
    g, basis = _setup(env)
    f = sufficient_forest(g)
    d = g.decomposition
    sim = simulate(d, 10, seed=5)
    if d.locate(*sim.path[-1]).index != d.locate(*sim.path[0]).index:
        with pytest.raises(NotALoopError, match="not a loop"):
            forest_class(g, sim.word, f, basis, basepoint=sim.path[0])
    with pytest.raises(NotALoopError, match="end point"):
        forest_class(g, (), f, basis, basepoint=d.regions[0].sample, end=d.regions[1].sample)
    a = Observation("a")
    with pytest.raises(InconsistentWordError):
        forest_class(g, (a, a), f, basis)


# --- winding counters --------------------------------------------------------------------------


def test_perfect_counters_are_the_winding_numbers() -> None:
    env = _load("perfect")
    g, _ = _setup(env)
    table = winding_table(g)
    assert table == {"a": {"o1": 1, "o2": 0, "o3": 0}, "b": {"o1": 0, "o2": 1, "o3": 0},
                     "c": {"o1": 0, "o2": 0, "o3": 1}}
    word = parse_word("a b a' b' b b c' a", Alphabet.of(env))
    assert beam_counts(g, word) == {"a": 1, "b": 2, "c": -1}
    assert winding_counters(g, word) == {"o1": 1, "o2": 2, "o3": -1}


def test_incremental_counter_matches_the_batch_one() -> None:
    env = _load("sufficient_tree")
    g, basis = _setup(env)
    sim = simulate(g.decomposition, 30, seed=8, closed=True)
    counter = WindingCounter(g)
    for obs in sim.word:
        counter.update(obs)
    assert counter.winding() == winding_counters(g, sim.word) == winding_by_angles(basis, sim.path)
    with pytest.raises(UnknownNameError, match="unknown observation 'zz'") as info:
        counter.update(Observation("zz"))
    assert info.value.name == "zz" and "a" in info.value.known


def test_winding_counters_need_no_valid_basis() -> None:
    # the shipped sufficient_tree has two anchors with the same x: no docs/homotopy-basis.md basis,
    # but the winding numbers are defined all the same
    plan = bf.examples.plan("sufficient_tree")
    env, g = plan.environment, plan.graph
    sim = simulate(g.decomposition, 20, seed=2, closed=True)
    anchors = {o.id: o.anchor_point for o in env.obstacles}
    assert winding_counters(g, sim.word) == winding_around(anchors, sim.path)


def test_forest_words_are_read_by_the_shared_encoder() -> None:
    # one reading of words for every method: an unknown observation is a ParseError naming
    # its position, as in the general method and the filters
    from beamfilter.errors import ParseError
    from beamfilter.topology.homotopy import homotopy_classes

    g, basis = _setup(_load("sufficient_tree"))
    f = sufficient_forest(g)
    sim = simulate(g.decomposition, 6, seed=3)
    word = (*sim.word, Observation("zz"))
    where = f"position {len(sim.word) + 1}: 'zz'"  # the message counts from 1
    with pytest.raises(ParseError, match=where):
        forest_class(g, word, f, basis, basepoint=sim.path[0])
    with pytest.raises(ParseError, match=where):
        beam_counts(g, word)
    with pytest.raises(ParseError, match=where):
        homotopy_classes(g, word, sim.path[0], method="general")
