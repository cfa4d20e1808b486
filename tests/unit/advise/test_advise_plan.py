"""The advisor's answer: fresh names, the GeoJSON it writes, JSON shape."""

from __future__ import annotations

import json

from beamfilter import examples
from beamfilter.advise import advise
from beamfilter.advise.geometry import Mounts, components, nearest_pair, nudged
from beamfilter.advise.plan import fresh_names
from beamfilter.environment import Beam, Environment, Obstacle
from beamfilter.io.geojson import load_environment


def test_fresh_names_avoid_every_id_and_label() -> None:
    env = Environment(boundary=((0, 0), (4, 0), (4, 4), (0, 4)),
                      obstacles=(Obstacle("n1", ((1, 1), (2, 1), (2, 2))),),
                      beams=(Beam("x", (3, 0), (3, 4), label="n2"),
                             Beam("n3", (3.5, 0), (3.5, 4), label="y")))
    assert fresh_names(env, 3) == ["n4", "n5", "n6"]


def test_geojson_without_the_source_still_round_trips() -> None:
    advice = advise(examples.plan("insufficient"), "sufficient")
    doc = json.loads(json.dumps(advice.to_geojson()))
    ids = [f["id"] for f in doc["features"]]
    assert ids == ["boundary", "o1", "o2", "a", "b", "n1"]
    assert load_environment(doc).beam("n1").directed
    assert json.loads(json.dumps(advice.to_json()))["added"][0]["joins"] == ["o2", "wall"]


def test_nearest_pair_takes_the_middle_of_parallel_edges() -> None:
    env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
                      obstacles=(Obstacle("o1", ((6, 2), (8.5, 2), (8.5, 6), (6, 6))),))
    m = Mounts(env)
    p, q = nearest_pair(m.ring_of("o1"), m.ring_of("wall"))
    assert p == (8.5, 4.0) and q == (10.0, 4.0)


def test_nudged_moves_a_vertex_end_into_the_steeper_edge() -> None:
    ring = Obstacle("o", ((0, 0), (4, 0), (4, 1), (0, 1))).shape.exterior
    # a beam from the corner (4, 0) going right: the vertical edge is the perpendicular one
    moved = nudged(ring, (4.0, 0.0), (10.0, 0.0))
    assert moved[0] == 4.0 and 0 < moved[1] < 0.1
    assert nudged(ring, (2.0, 0.0), (2.0, -5.0)) == (2.0, 0.0)


def test_components_join_through_crossing_beams() -> None:
    env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
                      obstacles=(Obstacle("o1", ((2, 2), (3, 2), (3, 3), (2, 3))),),
                      beams=(Beam("a", (3, 2.5), (6, 2.5), label="a"),
                             Beam("b", (5, 0), (5, 5), label="b")))
    comps = components(env)
    assert comps[0].wall and comps[0].obstacles == ("o1",) and set(comps[0].beams) == {"a", "b"}
