"""Device mapping, edge detection with a hold time, and pairs of devices (offline, pure parts)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter import examples
from beamfilter.errors import DeviceMapError, ReadingError
from beamfilter.io.geojson import load_environment
from beamfilter.io.sources.devices import Device, load_device_map
from beamfilter.io.sources.edges import Crossing, EdgeDetector, Pairer, Unpaired

HOME = examples.path("home")


def _home_map(tmp_path: Path, devices: dict[str, object], **extra: object) -> Path:
    path = tmp_path / "map.json"
    path.write_text(json.dumps({"devices": devices, **extra}), encoding="utf-8")
    return path


# --- the mapping -----------------------------------------------------------------------------


def test_the_shipped_mapping_reads_as_documented() -> None:
    env = load_environment(HOME)
    m = load_device_map(env, path=examples.path("home-devices.json"))
    assert m is not None
    topics = {d.name: (d.topic, d.field, d.broken, d.availability) for d in m.devices}
    assert topics == {
        "door_outer": ("zigbee2mqtt/door_outer", "contact", False,
                       "zigbee2mqtt/door_outer/availability"),
        "door_inner": ("zigbee2mqtt/door_inner", "contact", False,
                       "zigbee2mqtt/door_inner/availability"),
        "kitchen_beam": ("kitchen/binary_sensor/beam/state", None, "ON", "kitchen/status"),
    }
    assert dict(m.pairs) == {"door": ("door_outer", "door_inner")}
    assert m.site == "home" and m.hold == 0.25 and m.pair_gap == 2.0


def test_dialect_defaults() -> None:
    env = load_environment(HOME)
    plan = json.loads(HOME.read_text())
    for f in plan["features"]:
        if f["id"] == "kitchen":
            f["properties"]["device"] = {"tasmota": "kbeam", "field": "Switch1"}
        if f["id"] == "door_outer":
            f["properties"]["device"] = {"zigbee2mqtt": "pir", "field": "occupancy"}
        if f["id"] == "door_inner":
            f["properties"]["device"] = {"tasmota": "mat"}
    m = load_device_map(env, plan=plan)
    assert m is not None
    got = {d.beam: (d.topic, d.field, d.broken, d.clear, d.availability) for d in m.devices}
    assert got["kitchen"] == ("tele/kbeam/SENSOR", "Switch1", "ON", "OFF", "tele/kbeam/LWT")
    assert got["door_outer"] == ("zigbee2mqtt/pir", "occupancy", True, False,
                                 "zigbee2mqtt/pir/availability")
    assert got["door_inner"] == ("stat/mat/POWER", None, "ON", "OFF", "tele/mat/LWT")


@pytest.mark.parametrize(("devices", "needle"), [
    ({"x": {"beam": "nope", "zigbee2mqtt": "x"}}, "'beam' must name a beam"),
    ({"x": {"beam": "kitchen", "zigbee2mqtt": "x", "colour": 1}}, "unknown key(s) colour"),
    ({"x": {"beam": "kitchen"}}, "give exactly one of"),
    ({"x": {"beam": "kitchen", "zigbee2mqtt": "x", "esphome": "y"}}, "give exactly one of"),
    ({"x": {"beam": "kitchen", "topic": "a/b"}}, "needs 'broken'"),
    ({"x": {"beam": "kitchen", "zigbee2mqtt": "x/#"}}, "without wildcards"),
    ({"x": {"beam": "door_outer", "zigbee2mqtt": "x"}}, "map both beams of a pair"),
    ({"x": {"beam": "kitchen", "topic": "t", "broken": True}}, "'broken' must be a string"),
    ({"x": {"beam": "kitchen", "zigbee2mqtt": "a"}, "y": {"beam": "kitchen",
                                                          "zigbee2mqtt": "b"}},
     "already has device"),
    ({"x": {"beam": "door_outer", "zigbee2mqtt": "a"}, "y": {"beam": "door_inner",
                                                             "zigbee2mqtt": "a"}},
     "is also used by"),
])
def test_bad_mappings_name_the_device_and_the_problem(tmp_path: Path, devices: dict[str, object],
                                                      needle: str) -> None:
    env = load_environment(HOME)
    with pytest.raises(DeviceMapError) as info:
        load_device_map(env, path=_home_map(tmp_path, devices))
    assert needle in str(info.value)
    assert "map.json" in str(info.value)


def test_a_directed_beam_cannot_take_one_device(tmp_path: Path) -> None:
    env = load_environment(examples.path("fig7"))  # beam a is directed
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"devices": {"d": {"beam": "a", "zigbee2mqtt": "d"}}}))
    with pytest.raises(DeviceMapError, match="directed"):
        load_device_map(env, path=path)


def test_bad_mapping_files(tmp_path: Path) -> None:
    env = load_environment(HOME)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DeviceMapError, match="not JSON"):
        load_device_map(env, path=bad)
    with pytest.raises(DeviceMapError, match="cannot read"):
        load_device_map(env, path=tmp_path / "missing.json")
    with pytest.raises(DeviceMapError, match="debounce_ms"):
        load_device_map(env, path=_home_map(tmp_path, {}, debounce_ms=-1))
    assert load_device_map(env) is None


# --- readings ----------------------------------------------------------------------------------

Z2M = Device("hall", "a", "a", "zigbee2mqtt/hall", "contact", False, True, None)
ESP = Device("n/s", "a", "a", "n/binary_sensor/s/state", None, "ON", "OFF", None)

extras = st.dictionaries(st.sampled_from(["battery", "linkquality", "voltage", "tamper",
                                          "battery_low"]),
                         st.one_of(st.integers(0, 300), st.booleans()), max_size=5)


@given(contact=st.booleans(), extra=extras)
def test_zigbee2mqtt_state_objects_read_the_field_only(contact: bool,
                                                       extra: dict[str, object]) -> None:
    payload = json.dumps({**extra, "contact": contact}).encode()
    assert Z2M.read(payload).broken is (not contact)


@given(value=st.one_of(st.text(max_size=5), st.integers(), st.none(),
                       st.lists(st.booleans(), max_size=2)))
def test_a_field_of_another_type_is_an_error_naming_it(value: object) -> None:
    with pytest.raises(ReadingError, match="field 'contact' is"):
        Z2M.read(json.dumps({"contact": value, "battery": 90}).encode())


@pytest.mark.parametrize(("payload", "needle"), [
    (b"not json", "not JSON"), (b"[1, 2]", "not a JSON object"),
    (b'{"battery": 80}', "no field 'contact'"), (b"\xff\xfe", "not UTF-8"),
])
def test_malformed_zigbee2mqtt_payloads(payload: bytes, needle: str) -> None:
    with pytest.raises(ReadingError, match=needle):
        Z2M.read(payload)


def test_plain_payloads_and_last_seen() -> None:
    assert ESP.read(b"ON").broken and not ESP.read(b" off\n").broken
    with pytest.raises(ReadingError, match="neither broken"):
        ESP.read(b"MAYBE")
    r = Z2M.read(b'{"contact": false, "last_seen": "2026-01-01T00:00:00.250Z"}')
    assert r.broken and r.t == pytest.approx(1767225600.25)
    assert Z2M.availability_of(b'{"state": "offline"}') == "offline"
    assert ESP.availability_of(b"online") == "online" and ESP.availability_of(b"?") is None


# --- edge detection: the truth is a list of broken spells ------------------------------------

HOLD = 0.25


@st.composite
def spells(draw: st.DrawFn) -> tuple[list[float], list[tuple[float, bool]]]:
    """True crossings (broken spells at least HOLD apart) and the reports a bridge sends for
    them: the break, the clear, repeated reports of the same state, and flickers shorter than
    the hold time while broken."""
    n = draw(st.integers(0, 8))
    t = draw(st.floats(0, 5))
    starts: list[float] = []
    reports: list[tuple[float, bool]] = []
    for _ in range(n):
        starts.append(t)
        reports.append((t, True))
        length = draw(st.floats(0.01, 3.0))
        inside = sorted(draw(st.lists(st.floats(0.001, 0.999), max_size=4)))
        for frac in inside:
            x = t + frac * length
            if draw(st.booleans()):
                reports.append((x, True))  # a repeated report (battery, linkquality)
            else:  # a flicker: clear, then broken again sooner than the hold time
                reports.append((x, False))
                back = x + min(draw(st.floats(0.0, HOLD * 0.9)), (t + length - x) / 2)
                reports.append((back, True))
        t += length
        reports.append((t, False))
        gap = draw(st.floats(HOLD * 1.01, 10.0))
        for frac in sorted(draw(st.lists(st.floats(0.001, 0.999), max_size=3))):
            reports.append((t + frac * gap, False))
        t += gap
    reports.sort(key=lambda r: r[0])
    return starts, reports


@given(spells())
def test_edges_with_a_hold_time_are_exactly_the_true_crossings(
        case: tuple[list[float], list[tuple[float, bool]]]) -> None:
    starts, reports = case
    e = EdgeDetector(HOLD)
    got = [t for t, broken in reports if e.report("d", broken, t) == "crossing"]
    assert got == starts


def test_retained_states_and_a_person_standing_in_the_beam() -> None:
    e = EdgeDetector(HOLD)
    assert e.report("d", True, 0.0, retained=True) == "baseline"  # the broker's stored state
    assert [e.report("d", True, t) for t in (1.0, 2.0, 30.0)] == ["unchanged"] * 3
    assert e.report("d", False, 31.0) == "clear"
    assert e.report("d", True, 32.0) == "crossing"
    s = e.states["d"]
    assert (s.crossings, s.unchanged, s.reports) == (1, 3, 6)


# --- pairs: the truth is the intended word -----------------------------------------------------

GAP = 2.0
FIRST, SECOND = "outer", "inner"


@st.composite
def doorway(draw: st.DrawFn) -> tuple[list[int], list[tuple[str, float]]]:
    """Directed crossings (+1 outer→inner, -1 inner→outer) and turn-backs (one member broken,
    the body backs out), with their edges in time order."""
    items = draw(st.lists(st.one_of(st.sampled_from([1, -1]),
                                    st.sampled_from([FIRST, SECOND])), max_size=12))
    t = 0.0
    word: list[int] = []
    edges: list[tuple[str, float]] = []
    previous: str | None = None  # the member of a turn-back just before
    for item in items:
        order = ((FIRST, SECOND) if item == 1 else (SECOND, FIRST)) if isinstance(item, int) \
            else (item,)
        # a turn-back followed within the gap by its partner would be a crossing: keep apart
        if previous is not None and order[0] != previous:
            t += GAP + draw(st.floats(0.01, 1.0))
        else:
            t += draw(st.floats(0.01, 3.0))
        for k, member in enumerate(order):
            edges.append((member, t + k * draw(st.floats(0.0, GAP * 0.99))))
        t = edges[-1][1]
        if isinstance(item, int):
            word.append(item)
            previous = None
        else:
            previous = item
    return word, edges


@given(doorway())
def test_a_pair_of_devices_gives_the_intended_directed_crossings(
        case: tuple[list[int], list[tuple[str, float]]]) -> None:
    word, edges = case
    p = Pairer({"door": (FIRST, SECOND)}, GAP)
    out: list[Crossing | Unpaired] = []
    for member, t in edges:
        out += p.edge(member, member, t)
    out += p.expire(edges[-1][1] + GAP + 1 if edges else 0.0)
    assert [o.dir for o in out if isinstance(o, Crossing)] == word
    halves = sum(1 for e in edges) - 2 * len(word)
    assert sum(1 for o in out if isinstance(o, Unpaired)) == halves == p.unpaired


def test_another_beam_between_the_halves_leaves_the_half_unpaired() -> None:
    p = Pairer({"door": (FIRST, SECOND)}, GAP)
    assert p.edge(FIRST, "door", 0.0) == []
    out = p.edge("kitchen", "kitchen", 0.5)
    assert isinstance(out[0], Unpaired) and "another beam" in out[0].reason
    assert out[1] == Crossing("kitchen", None, 0.5, ("kitchen",))


def test_sensors_of_one_esphome_node_share_its_status_topic(tmp_path: Path) -> None:
    env = load_environment(HOME)
    m = load_device_map(env, path=_home_map(tmp_path, {
        n: {"beam": b, "esphome": "house", "sensor": n}
        for n, b in (("o", "door_outer"), ("i", "door_inner"), ("k", "kitchen"))}))
    assert m is not None
    assert m.by_availability == {"house/status": list(m.devices)}


def test_a_negative_hold_time_is_a_source_error() -> None:
    from beamfilter.errors import SourceError

    with pytest.raises(SourceError, match="hold time must be >= 0"):
        EdgeDetector(-0.1)
