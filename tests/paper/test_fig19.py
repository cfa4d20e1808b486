"""The paper's Fig. 19: a commutator loop whose winding numbers vanish but whose class does not.

docs/homotopy.md: the loop σ1 σ2 σ1⁻¹ σ2⁻¹ has winding numbers (0, 0) and order-2 winding number
c_12 = 1. Checked with beams one per obstacle (the figure's own setting, where every method applies)
and with the undirected beams of Fig. 1, where only the general method does.
"""

from __future__ import annotations

import pytest

from beamfilter import examples
from beamfilter.environment import Beam, Environment, Obstacle
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.plan import Plan
from beamfilter.simulate import polyline_crossings
from beamfilter.topology.basis import HomotopyBasis, crossing_word, winding_by_angles
from beamfilter.topology.homotopy import homotopy_classes, invariants, winding_vectors
from beamfilter.topology.loops import class_loop

COMMUTATOR = "o1 o2 o1^-1 o2^-1"


def fig19() -> RegionGraph:
    """Two obstacles, each with a directed beam up to the wall (a perfect collection)."""
    env = Environment(
        boundary=((0, 0), (10, 0), (10, 6), (0, 6)),
        obstacles=(Obstacle("o1", ((2, 2), (4, 2), (3, 3))),
                   Obstacle("o2", ((6, 2), (8, 2), (7, 3)))),
        beams=(Beam("a", (3, 3), (3, 6), label="a", directed=True),
               Beam("b", (7, 3), (7, 6), label="b", directed=True)))
    return Plan(env).graph


@pytest.mark.parametrize("method", ["perfect", "forest", "general"])
def test_fig19_word_gives_the_commutator(method: str) -> None:
    g = fig19()
    x0 = (5.0, 1.0)
    r = homotopy_classes(g, "a b a' b'", x0, method=method)
    assert r.method == method and r.determined
    assert [str(w) for w in r.classes] == [COMMUTATOR]
    assert winding_vectors(g, "a b a' b'", x0, method=method).vectors == ({"o1": 0, "o2": 0},)
    assert invariants(g, "a b a' b'", x0, method=method, order=2) == [
        {"winding": {"o1": 0, "o2": 0}, "order2": {"o1 o2": 1}}]


def test_fig19_loop_is_not_null_homotopic_although_it_winds_zero_times() -> None:
    g = fig19()
    basis = HomotopyBasis.of(g)
    loop = class_loop(g, COMMUTATOR, (5.0, 1.0))
    assert winding_by_angles(basis, loop) == {"o1": 0, "o2": 0}
    word = [str(c.observation) for c in polyline_crossings(g.decomposition, loop)]
    r = homotopy_classes(g, word, (5.0, 1.0))
    assert r.method == "perfect"
    assert [str(w) for w in r.classes] == [COMMUTATOR] != ["1"]


def test_fig19_with_undirected_beams_by_the_general_method() -> None:
    g = examples.plan("fig1").graph
    loop = class_loop(g, COMMUTATOR, (1, 1))
    word = [str(c.observation) for c in polyline_crossings(g.decomposition, loop)]
    r = homotopy_classes(g, word, (1, 1))
    assert r.method == "general"
    assert crossing_word(r.basis, loop) in r.classes
    assert {"winding": {"o1": 0, "o2": 0}, "order2": {"o1 o2": 1}} in invariants(
        g, word, (1, 1), order=2)
