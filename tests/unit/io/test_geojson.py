"""GeoJSON dialects written by real tools (issue 9, point 6): GDAL/fiona/QGIS and the `geojson`
package — 3-D positions, null properties, integer ids, missing ids, a byte order mark."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from beamfilter import examples
from beamfilter.errors import InvalidEnvironmentError
from beamfilter.geometry.decomposition import decompose
from beamfilter.io.geojson import dump_environment, environment_from_geojson, load_environment


def feature(fid: Any, props: dict[str, Any] | None, geometry: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "Feature", "properties": props, "geometry": geometry}
    if fid is not None:
        out["id"] = fid
    return out


def room(*features: dict[str, Any]) -> dict[str, Any]:
    wall = feature("wall", {"kind": "boundary"}, {
        "type": "Polygon", "coordinates": [[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]})
    return {"type": "FeatureCollection", "features": [wall, *features]}


def line(p: list[float], q: list[float]) -> dict[str, Any]:
    return {"type": "LineString", "coordinates": [p, q]}


def test_three_dimensional_positions_ignore_the_height() -> None:
    data = room(feature("a", {"kind": "beam"}, line([5, 0, 2.5], [5, 10, 2.5])))
    data["features"][0]["geometry"]["coordinates"] = [
        [[x, y, 0.0] for x, y in [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]]
    env = load_environment(data)
    assert env.beams[0].p == (5.0, 0.0) and env.boundary == ((0, 0), (10, 0), (10, 10), (0, 10))
    assert len(decompose(env).regions) == 2


def test_null_properties_count_as_absent() -> None:
    data = room(feature("a", {"kind": "beam", "label": None, "directed": None, "ray": None,
                              "pair": None, "note": None}, line([5, 0], [5, 10])),
                feature("o", {"kind": "obstacle", "anchor": None}, {
                    "type": "Polygon", "coordinates": [[[1, 1], [2, 1], [2, 2], [1, 1]]]}))
    env = load_environment(data)
    b = env.beams[0]
    assert (b.label, b.directed, b.ray, b.pair) == ("a", False, False, None)
    assert env.obstacles[0].anchor is None


def test_integer_feature_ids_become_strings() -> None:
    env = load_environment(room(feature(7, {"kind": "beam"}, line([5, 0], [5, 10]))))
    assert env.beams[0].id == "7" and env.beams[0].label == "7"


@pytest.mark.parametrize("key", ["id", "fid", "name"])
def test_missing_id_comes_from_a_property(key: str) -> None:
    env = load_environment(room(feature(None, {"kind": "beam", key: "door"},
                                        line([5, 0], [5, 10]))))
    assert env.beams[0].id == "door"


def test_missing_id_without_a_property_gets_a_stable_generated_one() -> None:
    data = room(feature(None, {"kind": "beam"}, line([5, 0], [5, 10])),
                feature(None, {"kind": "beam"}, line([0, 5], [10, 5])),
                feature(None, {"kind": "obstacle"}, {
                    "type": "Polygon", "coordinates": [[[1, 1], [2, 1], [2, 2], [1, 1]]]}))
    env = load_environment(data)
    assert [b.id for b in env.beams] == ["beam1", "beam2"]
    assert [o.id for o in env.obstacles] == ["obstacle1"]
    assert load_environment(data) == env


def test_generated_ids_do_not_collide_with_given_ones() -> None:
    env = load_environment(room(feature("beam1", {"kind": "beam"}, line([5, 0], [5, 10])),
                                feature(None, {"kind": "beam"}, line([0, 5], [10, 5]))))
    ids = [b.id for b in env.beams]
    assert ids[0] == "beam1" and ids[1] != "beam1"


def test_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.geojson"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(
        room(feature("a", {"kind": "beam"}, line([5, 0], [5, 10])))).encode())
    assert load_environment(path).beams[0].id == "a"


def test_crs_member_is_ignored() -> None:
    data = room(feature("a", {"kind": "beam"}, line([5, 0], [5, 10])))
    data["crs"] = {"type": "name", "properties": {"name": "EPSG:3857"}}
    assert load_environment(data).beams[0].id == "a"


def test_boolean_id_is_still_refused() -> None:
    with pytest.raises(InvalidEnvironmentError, match="features\\[1\\]"):
        environment_from_geojson(room(feature(True, {"kind": "beam"}, line([5, 0], [5, 10]))))


def test_round_trip_through_the_geojson_package() -> None:
    geojson = pytest.importorskip("geojson")
    env = load_environment(examples.path("fig3b"))
    text = dump_environment(env)
    obj = geojson.loads(text)
    assert obj.is_valid, obj.errors()
    again = load_environment(geojson.dumps(obj))
    assert again == env
    # and a collection built with the package itself, as a user's script would
    fc = geojson.FeatureCollection([
        geojson.Feature(id="wall", geometry=geojson.Polygon(
            [[(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)]]), properties={"kind": "boundary"}),
        geojson.Feature(geometry=geojson.LineString([(5, 0, 1.0), (5, 10, 1.0)]),
                        properties={"kind": "beam", "label": None})])
    built = load_environment(geojson.dumps(fc))
    assert [b.id for b in built.beams] == ["beam1"]
    assert len(decompose(built).regions) == 2
