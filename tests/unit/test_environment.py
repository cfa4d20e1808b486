"""Environment files: every bad-input case of docs/environments.md names its feature; valid files
round-trip."""

from __future__ import annotations

import json
from typing import Any

import pytest

from beamfilter.environment import SNAP_TOLERANCE
from beamfilter.errors import InvalidEnvironmentError
from beamfilter.geometry.decomposition import decompose
from beamfilter.io.geojson import dump_environment, load_environment


def poly(fid: str, kind: str, ring: list[tuple[float, float]], **props: Any) -> dict[str, Any]:
    coords = [list(p) for p in ring]
    return {"type": "Feature", "id": fid, "properties": {"kind": kind, **props},
            "geometry": {"type": "Polygon", "coordinates": [coords + coords[:1]]}}


def beam(fid: str, p: tuple[float, float], q: tuple[float, float], **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "id": fid, "properties": {"kind": "beam", **props},
            "geometry": {"type": "LineString", "coordinates": [list(p), list(q)]}}


def square(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


BOX = poly("wall", "boundary", square(0, 0, 10, 10))


def collection(*features: dict[str, Any]) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": list(features)}


BAD_CASES = {
    "self-intersecting obstacle": (
        collection(BOX, poly("o1", "obstacle", [(2, 2), (4, 4), (4, 2), (2, 4)])),
        "o1", "not a simple polygon"),
    "degenerate obstacle": (
        collection(BOX, poly("o1", "obstacle", [(2, 2), (3, 3), (4, 4)])), "o1", "degenerate"),
    "overlapping obstacles": (
        collection(BOX, poly("o1", "obstacle", square(2, 2, 4, 4)),
                   poly("o2", "obstacle", square(3, 3, 5, 5))), "o2", "overlaps obstacle 'o1'"),
    "touching obstacles": (
        collection(BOX, poly("o1", "obstacle", square(2, 2, 4, 4)),
                   poly("o2", "obstacle", square(4, 2, 6, 4))), "o2", "touches obstacle 'o1'"),
    "obstacle leaving the boundary": (
        collection(BOX, poly("o1", "obstacle", square(8, 8, 12, 12))), "o1",
        "touches or leaves the boundary"),
    "obstacle touching the boundary": (
        collection(BOX, poly("o1", "obstacle", square(0, 2, 2, 4))), "o1",
        "touches or leaves the boundary"),
    "beam through an obstacle": (
        collection(BOX, poly("o1", "obstacle", square(4, 4, 6, 6)), beam("a", (0, 5), (10, 5))),
        "a", "passes through obstacle 'o1'"),
    "beam leaving W": (
        collection(BOX, beam("a", (5, 5), (15, 5))), "a", "leaves the workspace"),
    "zero-length beam": (collection(BOX, beam("a", (5, 5), (5, 5))), "a", "zero-length"),
    "overlapping collinear beams": (
        collection(BOX, beam("a", (0, 5), (6, 5)), beam("b", (4, 5), (10, 5))), "b",
        "overlaps beam 'a'"),
    "duplicate ids": (collection(BOX, beam("a", (0, 5), (10, 5)), beam("a", (5, 0), (5, 10))),
                      "a", "duplicate feature id"),
    "label shared without directedness": (
        collection(BOX, beam("a", (0, 5), (10, 5), label="x", directed=True),
                   beam("b", (5, 0), (5, 10), label="x")), "b", "not directedness"),
    "unknown kind": (
        collection(BOX, {"type": "Feature", "id": "z", "properties": {"kind": "door"},
                         "geometry": {"type": "Point", "coordinates": [1, 1]}}),
        "z", "unknown kind 'door'"),
    "wrong geometry type": (
        collection(BOX, {"type": "Feature", "id": "a", "properties": {"kind": "beam"},
                         "geometry": {"type": "Point", "coordinates": [1, 1]}}),
        "a", "needs a LineString"),
    "beam with three points": (
        collection(BOX, {"type": "Feature", "id": "a", "properties": {"kind": "beam"},
                         "geometry": {"type": "LineString",
                                      "coordinates": [[0, 1], [1, 1], [2, 1]]}}),
        "a", "exactly two points"),
    "polygon with a hole": (
        collection(BOX, {"type": "Feature", "id": "o1", "properties": {"kind": "obstacle"},
                         "geometry": {"type": "Polygon", "coordinates": [
                             [[2, 2], [6, 2], [6, 6], [2, 6], [2, 2]],
                             [[3, 3], [4, 3], [4, 4], [3, 3]]]}}),
        "o1", "holes"),
    "two boundaries": (collection(BOX, poly("wall2", "boundary", square(0, 0, 5, 5))), "wall2",
                       "more than one boundary"),
    "self-intersecting boundary": (
        collection(poly("wall", "boundary", [(0, 0), (10, 10), (10, 0), (0, 10)])), "wall",
        "not a simple polygon"),
    "directed not boolean": (collection(BOX, beam("a", (0, 5), (10, 5), directed="yes")), "a",
                             "'directed' must be true or false"),
    "paired with a directed beam": (
        collection(BOX, beam("x", (4, 0), (4, 10), pair="y"),
                   beam("y", (4.2, 0), (4.2, 10), directed=True)), "x", "both be undirected"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_environment_names_feature_and_problem(case: str) -> None:
    data, feature, problem = BAD_CASES[case]
    with pytest.raises(InvalidEnvironmentError) as info:
        load_environment(data)
    assert info.value.feature_id == feature
    assert problem in info.value.problem


def test_not_json_reports_position(tmp_path: Any) -> None:
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "FeatureCollection", "features": [}')
    with pytest.raises(InvalidEnvironmentError, match="line 1"):
        load_environment(bad)


def test_missing_file_is_a_clear_error(tmp_path: Any) -> None:
    with pytest.raises(InvalidEnvironmentError, match="cannot read"):
        load_environment(tmp_path / "nope.geojson")


def test_beam_end_near_wall_is_snapped_onto_it() -> None:
    gap = SNAP_TOLERANCE * 0.1  # a tenth of the tolerance, times the diameter (about 14)
    env = load_environment(collection(BOX, beam("a", (5, gap), (5, 10 - gap))))
    b = env.beams[0]
    assert b.p[1] == pytest.approx(0.0, abs=1e-12)
    assert b.q[1] == pytest.approx(10.0, abs=1e-12)


def test_beam_end_beyond_tolerance_is_left_dangling() -> None:
    env = load_environment(collection(BOX, beam("a", (5, 0.01), (5, 10))))
    assert env.beams[0].p == (5.0, 0.01)


def test_ray_is_cut_at_the_first_obstacle_or_wall() -> None:
    env = load_environment(collection(
        BOX, poly("o1", "obstacle", square(4, 6, 6, 8)),
        beam("r", (5, 1), (5, 2), ray=True), beam("s", (1, 1), (2, 1), ray=True)))
    assert env.beams[0].q == pytest.approx((5.0, 6.0))
    assert env.beams[1].q == pytest.approx((10.0, 1.0))


def test_round_trip_through_geojson(examples_dir: Any) -> None:
    for path in sorted(examples_dir.glob("*.geojson")):
        env = load_environment(path)
        text = dump_environment(env)
        again = load_environment(json.loads(text))
        assert again == env, path.name
        # what is written is what was read: rays stay rays, ends stay as drawn
        assert json.loads(dump_environment(again)) == json.loads(text), path.name
        assert [(r.simply_connected, r.encloses) for r in decompose(again).regions] == [
            (r.simply_connected, r.encloses) for r in decompose(env).regions], path.name


def test_saving_an_unbounded_plane_keeps_its_rays() -> None:
    env = load_environment(collection(poly("o1", "obstacle", square(0, 0, 2, 2)),
                                      beam("r", (1, 2), (1, 3), ray=True)))
    text = dump_environment(env)
    assert json.loads(text)["features"][1]["properties"]["ray"] is True
    again = load_environment(json.loads(text))
    assert [r.simply_connected for r in decompose(again).regions] == [True]


def test_tiny_plans_scale_their_tolerances() -> None:
    side = 4e-6
    env = load_environment(collection(poly("wall", "boundary", square(0, 0, side, side)),
                                      beam("a", (side / 2, 0), (side / 2, side))))
    d = decompose(env)
    assert len(d.regions) == 2
    assert [d.locate(*r.sample).id for r in d.regions] == ["r1", "r2"]


def test_overflowing_coordinates_are_bad_input() -> None:
    with pytest.raises(InvalidEnvironmentError, match="too large"):
        load_environment(collection(poly("wall", "boundary",
                                         [(-1e308, -1e308), (1e308, -1e308), (1e308, 1e308)])))


def test_ring_without_nesting_is_explained() -> None:
    bad = collection({"type": "Feature", "id": "o1", "properties": {"kind": "obstacle"},
                      "geometry": {"type": "Polygon", "coordinates": [[1, 1], [2, 1], [2, 2]]}})
    with pytest.raises(InvalidEnvironmentError, match="list of rings"):
        load_environment(bad)


def test_anchor_defaults_to_topmost_then_leftmost_vertex() -> None:
    env = load_environment(collection(
        BOX, poly("o1", "obstacle", [(2, 2), (4, 2), (4, 5), (3, 4), (2, 5)]),
        poly("o2", "obstacle", square(6, 6, 8, 8), anchor=[7, 7])))
    assert env.obstacles[0].anchor_point == (2.0, 5.0)
    assert env.obstacles[1].anchor_point == (7.0, 7.0)


def test_anchor_outside_its_obstacle_is_rejected() -> None:
    with pytest.raises(InvalidEnvironmentError, match="anchor"):
        load_environment(collection(BOX, poly("o1", "obstacle", square(2, 2, 4, 4),
                                              anchor=[8, 8])))


def test_paired_beams_own_their_labels() -> None:
    with pytest.raises(InvalidEnvironmentError, match="also used by 'z'"):
        load_environment(collection(
            BOX, beam("x", (4, 0), (4, 10), pair="y"), beam("y", (4.2, 0), (4.2, 10)),
            beam("z", (7, 0), (7, 10), label="x")))


def test_non_utf8_file_is_bad_input(tmp_path: Any) -> None:
    bad = tmp_path / "bad.geojson"
    bad.write_bytes(b"\xff\xfe{}")
    with pytest.raises(InvalidEnvironmentError, match="not UTF-8"):
        load_environment(bad)
