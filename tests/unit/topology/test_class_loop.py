"""Loops drawn from a class alone (`class_loop`): exact class, and strictly inside the open X."""

from __future__ import annotations

import math

import pytest
from shapely.geometry import LineString, Point

import beamfilter as bf
from beamfilter.environment import Environment, Obstacle
from beamfilter.geometry.decomposition import decompose
from beamfilter.geometry.region_paths import TOP_CLEARANCE
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.simulate import polyline_crossings
from beamfilter.topology.basis import HomotopyBasis, crossing_word, winding_by_angles
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.loops import class_loop


def _clearance(env: Environment, loop: tuple[tuple[float, float], ...]) -> float:
    """Distance from the loop to the nearest obstacle or wall."""
    line = LineString(loop)
    dists = [o.shape.distance(line) for o in env.obstacles]
    if env.bounded:
        dists.append(env.wall.exterior.distance(line))
    return min(dists)


def _check(g: RegionGraph, w: FreeWord, loop: tuple[tuple[float, float], ...]) -> None:
    env = g.decomposition.environment
    basis = HomotopyBasis.of(g)
    assert crossing_word(basis, loop) == w
    assert winding_by_angles(basis, loop) == abelianize(w, basis.generators)
    assert env.free_space.contains(LineString(loop))
    polyline_crossings(g.decomposition, loop)  # raises for a path the simulator would refuse


def _graph(name: str) -> RegionGraph:
    return bf.examples.plan(name).graph


@pytest.mark.parametrize(("name", "x0"), [("fig1", (1.0, 1.0)), ("ambiguous_grid", (2.0, 2.0)),
                                          ("unbounded_rays", (8.0, 3.0)),
                                          ("perfect", (0.5, 0.5))])
def test_class_loops_keep_a_visible_clearance_from_obstacles_and_wall(
        name: str, x0: tuple[float, float]) -> None:
    g = _graph(name)  # perfect: triangles, and beams running up the rays
    env = g.decomposition.environment
    gens = HomotopyBasis.of(g).generators
    # the clearance promised: the sample paths' one, unless the basepoint is closer to the wall;
    # the shrunk space's rounded corners are chords of circles, which keep over 95% of it
    room = env.free_space.boundary.distance(Point(x0))
    promised = 0.95 * min(TOP_CLEARANCE * env.diameter, room / 2)
    for w in (FreeWord.parse(f"{gens[0]}"), FreeWord.parse(f"{gens[-1]}^-1 {gens[0]}"),
              FreeWord.from_letters([(gens[i % len(gens)], (-1) ** (i // 2)) for i in range(4)])):
        loop = class_loop(g, w, x0)
        _check(g, w, loop)
        assert _clearance(env, loop) >= promised, (w, _clearance(env, loop), promised)
        # in particular the loop never touches an anchor, where the rays start
        anchors = [Point(a) for a in HomotopyBasis.of(g).anchors.values()]
        assert min(LineString(loop).distance(a) for a in anchors) >= promised


def test_class_loops_squeeze_through_a_passage_narrower_than_the_clearance() -> None:
    # o1 and o2 are 0.01 apart: a loop around o1 alone must pass between them
    env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
                      obstacles=(Obstacle("o1", ((2, 2), (4, 2), (4, 4), (2, 4))),
                                 Obstacle("o2", ((4.01, 2), (6, 2), (6, 4), (4.01, 4)))))
    g = region_graph(decompose(env))
    for w in ("o1", "o2^-1", "o1 o2^-1 o1"):
        loop = class_loop(g, w, (1, 1))
        _check(g, FreeWord.parse(w), loop)
        assert 0 < _clearance(env, loop) < 0.005


def test_the_identity_is_the_basepoint_alone() -> None:
    assert class_loop(_graph("perfect"), "1", (4, 1)) == ((4.0, 1.0),)


def test_class_loop_near_the_wall_keeps_half_the_basepoints_room() -> None:
    g = _graph("perfect")
    x0 = (4.0, 0.02)
    loop = class_loop(g, "o1 o2", x0)
    _check(g, FreeWord.parse("o1 o2"), loop)
    assert _clearance(g.decomposition.environment, loop) >= 0.95 * 0.01
    assert math.isclose(loop[0][1], 0.02) and loop[0] == loop[-1]


def test_a_loop_bending_at_a_corner_on_a_beam_is_moved_off_it() -> None:
    # found by the property test: a shortest path inside a piece bent at a corner that a beam
    # (b3) passes through, so a vertex of the loop lay on the beam and the simulator refused it
    import numpy as np

    from beamfilter.simulate import random_free_point
    from beamfilter.testing import random_environment

    env = random_environment(0, "general", bounded=False, max_obstacles=4, max_beams=7)
    g = region_graph(decompose(env))
    x0 = random_free_point(g.decomposition, np.random.default_rng(1))
    _check(g, FreeWord.from_letters([("o1", 1)]), class_loop(g, "o1", x0))
