"""goal sufficient: fewest beams, least total length, every region simply connected after."""

from __future__ import annotations

import json
import math

import pytest

from beamfilter import examples
from beamfilter.advise import advise
from beamfilter.advise.sufficient import enclosed_components
from beamfilter.environment import Environment, Obstacle
from beamfilter.geometry.decomposition import decompose
from beamfilter.io.geojson import load_environment


def square(oid: str, x0: float, y0: float, x1: float, y1: float) -> Obstacle:
    return Obstacle(oid, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def test_insufficient_example_gets_its_enclosing_region_fixed() -> None:
    env = examples.plan("insufficient").environment
    before = decompose(env)
    assert any(r.encloses == ("o2",) for r in before.regions)
    advice = advise(env, "sufficient")
    assert len(advice.added) == 1
    beam = advice.added[0]
    # o2 is [8, 10] x [3, 5] in a 12 x 8 room: its right edge is 2 from the wall, nearer than
    # any other wall, and the beam leaves from the middle of that edge, not a corner
    assert beam.joins == ("o2", "wall")
    assert beam.length == pytest.approx(2.0)
    assert beam.beam.p == pytest.approx((10.0, 4.0)) and beam.beam.q == pytest.approx((12.0, 4.0))
    assert beam.beam.directed
    after = decompose(advice.environment)
    assert all(r.simply_connected for r in after.regions)
    assert advice.achieved == "sufficient" and advice.exact


def test_goal_already_met_adds_nothing() -> None:
    advice = advise(examples.plan("fig1"), "sufficient")
    assert advice.already_met and advice.added == () and advice.achieved == "sufficient"


def test_chain_through_an_obstacle_is_shorter_than_two_beams_to_the_wall() -> None:
    # o1 is 1 from the left wall; o2 is 2 from o1 but 4 from every wall
    env = Environment(boundary=((0, 0), (20, 0), (20, 10), (0, 10)),
                      obstacles=(square("o1", 1, 4, 3, 6), square("o2", 5, 4, 7, 6)))
    advice = advise(env, "sufficient")
    assert sorted(a.joins for a in advice.added) == [("o1", "wall"), ("o2", "o1")]
    assert advice.total_length == pytest.approx(3.0)
    assert "o1" in next(a.reason for a in advice.added if a.joins[0] == "o2")
    assert decompose(advice.environment).sufficient


def test_obstacles_chained_by_a_beam_count_as_one_component() -> None:
    base = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "id": "wall", "properties": {"kind": "boundary"},
         "geometry": {"type": "Polygon",
                      "coordinates": [[[0, 0], [20, 0], [20, 10], [0, 10], [0, 0]]]}},
        {"type": "Feature", "id": "o1", "properties": {"kind": "obstacle"},
         "geometry": {"type": "Polygon",
                      "coordinates": [[[4, 4], [6, 4], [6, 6], [4, 6], [4, 4]]]}},
        {"type": "Feature", "id": "o2", "properties": {"kind": "obstacle"},
         "geometry": {"type": "Polygon",
                      "coordinates": [[[12, 4], [14, 4], [14, 6], [12, 6], [12, 4]]]}},
        {"type": "Feature", "id": "j", "properties": {"kind": "beam"},
         "geometry": {"type": "LineString", "coordinates": [[6, 5], [12, 5]]}}]}
    env = load_environment(base)
    assert [c.obstacles for c in enclosed_components(env)] == [("o1", "o2")]
    advice = advise(env, "sufficient")
    assert len(advice.added) == 1 and advice.total_length == pytest.approx(4.0)
    out = advice.to_geojson(base)
    # every input feature is written back exactly as it was, then the added beam
    assert out["features"][:4] == base["features"]
    added = out["features"][4]
    assert added["properties"]["added"] is True and added["properties"]["kind"] == "beam"
    again = load_environment(json.loads(json.dumps(out)))
    assert decompose(again).sufficient


def test_unbounded_plan_gets_rays() -> None:
    env = Environment(obstacles=(square("o1", 0, 0, 2, 2),), beams=())
    from beamfilter.environment import Beam

    # a loop of beams around o1 at a distance makes the surrounding region enclose it
    ring = [(-1, -1), (3, -1), (3, 3), (-1, 3)]
    beams = tuple(Beam(f"b{k}", ring[k], ring[(k + 1) % 4], label=f"b{k}") for k in range(4))
    env = Environment(obstacles=env.obstacles, beams=beams)
    assert not decompose(env).sufficient
    advice = advise(env, "sufficient")
    assert advice.achieved == "sufficient"
    assert 1 <= len(advice.added) <= 2  # o1 and the loop of beams that touches nothing
    assert any(a.beam.ray for a in advice.added)
    assert any("loop" in n for n in advice.notes)
    assert math.isfinite(advice.total_length)
