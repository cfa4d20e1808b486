"""Smart-home devices in, Home Assistant answers out, through a real Mosquitto.

A publisher replays Zigbee2MQTT and ESPHome messages as the bridges send them (full state
objects with battery and link quality, repeated reports, flapping, a person standing in a beam,
garbage); the watcher (``beamfilter watch`` as a subprocess) must apply exactly the intended
crossings, and its retained answers and Home Assistant discovery configurations are read back by
a subscriber and checked against Home Assistant's documented keys (value templates rendered
with Jinja, as Home Assistant does).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import paho.mqtt.client as mqtt
import pytest
from live_helpers import EXAMPLES, Broker, free_port

from beamfilter.cli.common import load
from beamfilter.filters.paired import paired_environment
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.words import Alphabet, parse_word

HOME = EXAMPLES / "home.geojson"
CLI = [sys.executable, "-c", "from beamfilter.cli import main; main()"]
SITE = "home"

#: Keys Home Assistant documents for MQTT discovery of these platforms
#: (https://www.home-assistant.io/integrations/binary_sensor.mqtt/,
#: https://www.home-assistant.io/integrations/sensor.mqtt/): a configuration may use no other.
COMMON_KEYS = {"availability", "availability_mode", "availability_template", "availability_topic",
               "default_entity_id", "device", "enabled_by_default", "encoding",
               "entity_category", "entity_picture", "expire_after", "force_update", "icon",
               "json_attributes_template", "json_attributes_topic", "name", "object_id",
               "payload_available", "payload_not_available", "platform", "qos", "state_topic",
               "unique_id", "value_template", "device_class"}
BINARY_SENSOR_KEYS = COMMON_KEYS | {"off_delay", "payload_off", "payload_on"}
SENSOR_KEYS = COMMON_KEYS | {"last_reset_value_template", "options", "state_class",
                             "suggested_display_precision", "unit_of_measurement"}
DEVICE_KEYS = {"configuration_url", "connections", "hw_version", "identifiers", "manufacturer",
               "model", "model_id", "name", "serial_number", "suggested_area", "sw_version",
               "via_device"}


class Recorder:
    """A subscriber keeping every message (topic, payload, retain flag) of a topic filter."""

    def __init__(self, broker: Broker, topic: str = "#") -> None:
        self.messages: list[tuple[str, bytes, bool]] = []
        self.lock = threading.Lock()
        self.ready = threading.Event()
        self.client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv311)
        self.client.on_connect = lambda c, *a: c.subscribe(topic, qos=1)
        self.client.on_subscribe = lambda *a: self.ready.set()
        self.client.on_message = self._on_message
        self.client.connect("127.0.0.1", broker.port)
        self.client.loop_start()
        assert self.ready.wait(10)

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        with self.lock:
            self.messages.append((message.topic, bytes(message.payload), bool(message.retain)))

    def last(self, topic: str) -> bytes | None:
        with self.lock:
            found = [p for t, p, _ in self.messages if t == topic]
        return found[-1] if found else None

    def wait_for(self, test: Any, timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if test(self):
                return
            time.sleep(0.05)
        raise AssertionError(f"not seen within {timeout} s; got {self.messages[-10:]}")

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()


def retained(broker: Broker, topic: str = "#", settle: float = 0.7) -> dict[str, bytes]:
    """The broker's retained messages under ``topic`` now (a fresh subscription)."""
    r = Recorder(broker, topic)
    time.sleep(settle)
    r.close()
    return {t: p for t, p, ret in r.messages if ret}


class Publisher:
    """Publishes like a bridge, QoS 1, waiting until the broker has each message."""

    def __init__(self, broker: Broker) -> None:
        self.client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv311)
        self.client.connect("127.0.0.1", broker.port)
        self.client.loop_start()

    def send(self, topic: str, payload: str | bytes, *, retain: bool = False) -> None:
        self.client.publish(topic, payload, qos=1, retain=retain).wait_for_publish(10)

    def z2m(self, device: str, contact: bool, *, battery: int = 97, linkquality: int = 120,
            **extra: Any) -> None:
        """A full Zigbee2MQTT state object, ``last_seen`` now (ISO 8601)."""
        seen = datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")
        self.send(f"zigbee2mqtt/{device}", json.dumps({
            "battery": battery, "contact": contact, "linkquality": linkquality,
            "voltage": 3000, "last_seen": seen, **extra}))

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()


def watch(broker: Broker, tmp_path: Path, *args: str, env: Path = HOME,
          mapping: Path | None = None) -> subprocess.Popen[str]:
    cmd = [*CLI, "watch", str(env),
           "--source", broker.url("#"), "--no-view", "--json",
           "--devices", str(mapping or EXAMPLES / "home-devices.json"), *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)


def stop(proc: subprocess.Popen[str]) -> tuple[dict[str, Any], str]:
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    return json.loads(out), err


def offline(word: str) -> list[str]:
    """The possible regions after ``word`` (over the paired home plan), offline."""
    env = paired_environment(load(str(HOME)).environment)
    run = RegionFilter(region_graph(decompose(env))).run(parse_word(word, Alphabet.of(env)))
    return list(run.states[-1].ids)


def state_of(rec: Recorder) -> dict[str, Any] | None:
    raw = rec.last(f"beamfilter/{SITE}/state")
    return None if not raw else json.loads(raw)


def _events(state: Path) -> list[str]:
    import sqlite3

    with sqlite3.connect(state) as db:
        return [r[0] for r in db.execute("SELECT observation FROM events ORDER BY id")]


def _reasons(state: Path) -> list[str]:
    import sqlite3

    with sqlite3.connect(state) as db:
        return [r[0] for r in db.execute("SELECT reason FROM rejected ORDER BY id")]


def test_zigbee_pair_and_esphome_beam_give_the_intended_word(mosquitto: Broker,
                                                             tmp_path: Path) -> None:
    mapping = tmp_path / "map.json"
    data = json.loads((EXAMPLES / "home-devices.json").read_text())
    data["pair_gap_ms"] = 1000  # so that an unfinished half is given up quickly
    mapping.write_text(json.dumps(data))
    pub = Publisher(mosquitto)
    # what the broker holds from before: retained availability and a retained state
    pub.send("zigbee2mqtt/door_outer/availability", '{"state": "online"}', retain=True)
    pub.send("kitchen/status", "online", retain=True)
    pub.send("zigbee2mqtt/door_outer", json.dumps({"contact": False, "battery": 99}),
             retain=True)  # broken when the watcher starts: a baseline, not a crossing
    rec = Recorder(mosquitto)
    state = tmp_path / "run.sqlite"
    port = free_port()
    proc = watch(mosquitto, tmp_path, "--state", str(state), "--publish",
                 f"mqtt://127.0.0.1:{mosquitto.port}/beamfilter/{SITE}", "--serve",
                 f"127.0.0.1:{port}", mapping=mapping)
    try:
        rec.wait_for(lambda r: r.last(f"beamfilter/{SITE}/availability") == b"online")
        rec.wait_for(lambda r: state_of(r) is not None)
        pub.z2m("door_outer", True)  # clear now
        time.sleep(0.4)
        # 1. hall → living: outer then inner, with repeated reports and a flap on the inner
        pub.z2m("door_outer", False)
        time.sleep(0.15)
        pub.z2m("door_inner", False)
        pub.z2m("door_outer", False, linkquality=96)  # repeated report, unchanged
        time.sleep(0.1)
        pub.z2m("door_outer", True)
        time.sleep(0.1)
        pub.z2m("door_inner", True)
        pub.z2m("door_inner", False)  # flap within the hold time (250 ms)
        pub.z2m("door_inner", True)
        time.sleep(0.5)
        # 2. garbage of every kind, an unknown device, and the bridge's own chatter
        pub.send("zigbee2mqtt/door_outer", "not json {")
        pub.send("zigbee2mqtt/door_outer", json.dumps({"contact": "false", "battery": 90}))
        pub.send("zigbee2mqtt/door_inner", json.dumps({"battery": 90, "linkquality": 3}))
        pub.send("zigbee2mqtt/garage_door", json.dumps({"contact": False}))
        pub.send("zigbee2mqtt/bridge/state", '{"state": "online"}')
        pub.send("kitchen/binary_sensor/beam/state", "MAYBE")
        pub.send("zigbee2mqtt/door_inner/availability", '{"state": "offline"}')
        # 3. living → kitchen and back (ESPHome), the second with a flap
        pub.send("kitchen/binary_sensor/beam/state", "ON")
        time.sleep(0.1)
        pub.send("kitchen/binary_sensor/beam/state", "OFF")
        time.sleep(1.0)  # ESPHome is timed by arrival: well beyond the hold time
        pub.send("kitchen/binary_sensor/beam/state", "ON")
        pub.send("kitchen/binary_sensor/beam/state", "OFF")
        pub.send("kitchen/binary_sensor/beam/state", "ON")  # flap
        pub.send("kitchen/binary_sensor/beam/state", "OFF")
        time.sleep(0.5)
        # 4. a person stands in the outer beam (reports keep coming), then steps back
        pub.z2m("door_outer", False)
        for lq in (80, 70, 60):
            time.sleep(0.2)
            pub.z2m("door_outer", False, linkquality=lq, battery=96)
        pub.z2m("door_outer", True)
        time.sleep(1.4)  # more than the pair gap: the half is given up
        # 5. living → hall: inner then outer
        pub.z2m("door_inner", False)
        time.sleep(0.2)
        pub.z2m("door_outer", False)
        time.sleep(0.1)
        pub.z2m("door_inner", True)
        pub.z2m("door_outer", True)
        rec.wait_for(lambda r: (state_of(r) or {}).get("events") == 4)
        # the fourth event completes on the outer beam's break; its clearing report may still be
        # on its way: read the dashboard once the watcher has taken it (bounded wait)
        deadline = time.monotonic() + 10
        while True:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state",
                                        timeout=10) as resp:
                dashboard = json.loads(resp.read())
            outer = {d["name"]: d for d in dashboard["devices"]}["door_outer"]
            if outer["state"] == "clear" or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        result, _ = stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
        pub.close()
    word = "door kitchen kitchen door'"
    assert _events(state) == word.split()
    assert result["possible"] == offline(word) == state_of(rec)["possible"]  # type: ignore[index]
    assert result["events"] == 4 and result["consistent"]
    reasons = _reasons(state)
    expected = ["flap", "not JSON", "field 'contact' is a string", "no field 'contact'",
                "unknown device", "neither broken", "flap", "unpaired half"]
    assert len(reasons) == len(expected), reasons
    for reason, needle in zip(reasons, expected, strict=True):
        assert needle in reason, (reason, needle)
    assert result["rejected_by_reason"] == {
        "flap": 2, "not JSON": 1, "wrong type": 1, "missing field": 1, "unknown device": 1,
        "unexpected value": 1, "unpaired half of pair 'door'": 1}
    # availability and counts per device, as the dashboard shows them
    devices = {d["name"]: d for d in dashboard["devices"]}
    assert {n: d["availability"] for n, d in devices.items()} == {
        "door_outer": "online", "door_inner": "offline", "kitchen_beam": "online"}
    assert {n: (d["crossings"], d["flaps"]) for n, d in devices.items()} == {
        "door_outer": (3, 0), "door_inner": (2, 1), "kitchen_beam": (2, 1)}
    assert devices["door_outer"]["unchanged"] == 4 and devices["door_outer"]["state"] == "clear"
    # every answer published after each event, retained; the last one is the final state
    states = [json.loads(p) for t, p, _ in rec.messages if t == f"beamfilter/{SITE}/state"]
    assert [s["possible"] for s in states if s["events"] > 0][-1] == offline(word)
    seen = {s["events"]: s["possible"] for s in states}
    for k in range(1, 5):  # one state after each event, also when a batch holds several
        assert seen[k] == offline(" ".join(word.split()[:k]))
    kept = retained(mosquitto, f"beamfilter/{SITE}/#")
    assert json.loads(kept[f"beamfilter/{SITE}/state"])["possible"] == offline(word)
    assert kept[f"beamfilter/{SITE}/availability"] == b"offline"  # a clean stop says so


def test_discovery_configs_follow_home_assistants_documented_keys(mosquitto: Broker,
                                                                  tmp_path: Path) -> None:
    jinja2 = pytest.importorskip("jinja2", reason="renders the templates as Home Assistant")
    url = f"mqtt://127.0.0.1:{mosquitto.port}/beamfilter/{SITE}"
    proc = watch(mosquitto, tmp_path, "--publish", url)
    try:
        rec = Recorder(mosquitto, "homeassistant/#")
        rec.wait_for(lambda r: len({t for t, p, _ in r.messages if p}) >= 5)
        pub = Publisher(mosquitto)
        pub.z2m("door_outer", False)
        time.sleep(0.1)
        pub.z2m("door_inner", False)
        pub.close()
        time.sleep(0.5)
        configs = retained(mosquitto, "homeassistant/#")
        kept = retained(mosquitto, f"beamfilter/{SITE}/#")
        stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
        rec.close()
    regions = ["r1", "r2", "r3"]
    node = f"beamfilter_{SITE}"
    expected = {f"homeassistant/binary_sensor/{node}/{r}/config" for r in regions} | {
        f"homeassistant/sensor/{node}/possible_regions/config",
        f"homeassistant/sensor/{node}/consistency/config"}
    assert set(configs) == expected
    state = json.loads(kept[f"beamfilter/{SITE}/state"])
    # outer then inner is hall → living room: the region of a point in the living room
    living = decompose(paired_environment(load(str(HOME)).environment)).locate(7.5, 4.0).id
    assert state["possible"] == offline("door") == [living]
    unique = set()
    for topic, raw in configs.items():
        cfg = json.loads(raw)
        component = topic.split("/")[1]
        allowed = BINARY_SENSOR_KEYS if component == "binary_sensor" else SENSOR_KEYS
        assert set(cfg) <= allowed, set(cfg) - allowed
        assert set(cfg["device"]) <= DEVICE_KEYS
        assert cfg["device"]["name"] == SITE and cfg["device"]["identifiers"] == [node]
        assert cfg["state_topic"] == f"beamfilter/{SITE}/state"
        assert cfg["availability_topic"] == f"beamfilter/{SITE}/availability"
        assert (cfg["payload_available"], cfg["payload_not_available"]) == ("online", "offline")
        unique.add(cfg["unique_id"])
        # the value template, rendered as Home Assistant renders it, on the retained state
        value = jinja2.Environment().from_string(cfg["value_template"]).render(
            value_json=state, value=kept[f"beamfilter/{SITE}/state"].decode()).strip()
        if component == "binary_sensor":
            region = topic.split("/")[3]
            assert cfg["device_class"] == "occupancy"
            assert (cfg["payload_on"], cfg["payload_off"]) == ("ON", "OFF")
            assert cfg["name"] == f"{region} possibly occupied"
            assert value == ("ON" if region in state["possible"] else "OFF")
        elif topic.endswith("possible_regions/config"):
            assert value == str(len(state["possible"]))
        else:
            assert cfg["device_class"] == "enum" and value in cfg["options"]
            assert value == "consistent"
    assert len(unique) == len(configs)


def test_last_will_after_kill_9(mosquitto: Broker, tmp_path: Path) -> None:
    url = f"mqtt://127.0.0.1:{mosquitto.port}/beamfilter/{SITE}"
    rec = Recorder(mosquitto, f"beamfilter/{SITE}/availability")
    proc = watch(mosquitto, tmp_path, "--publish", url, "--state", str(tmp_path / "s.sqlite"))
    try:
        rec.wait_for(lambda r: r.last(f"beamfilter/{SITE}/availability") == b"online")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        rec.wait_for(lambda r: r.last(f"beamfilter/{SITE}/availability") == b"offline")
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=10)
        rec.close()
    assert retained(mosquitto, f"beamfilter/{SITE}/availability") == {
        f"beamfilter/{SITE}/availability": b"offline"}


def test_configs_are_cleared_for_a_lost_region_and_without_publish(mosquitto: Broker,
                                                                   tmp_path: Path) -> None:
    url = f"mqtt://127.0.0.1:{mosquitto.port}/beamfilter/{SITE}"
    node = f"beamfilter_{SITE}"
    state = tmp_path / "s.sqlite"
    proc = watch(mosquitto, tmp_path, "--publish", url, "--state", str(state))
    rec = Recorder(mosquitto, "homeassistant/#")
    try:
        rec.wait_for(lambda r: len({t for t, p, _ in r.messages if p}) >= 5)
    finally:
        stop(proc)
    assert f"homeassistant/binary_sensor/{node}/r3/config" in retained(mosquitto,
                                                                       "homeassistant/#")
    # the same site from a plan without the kitchen beam: two regions, r3 must go
    plan = json.loads(HOME.read_text())
    plan["features"] = [f for f in plan["features"] if f["id"] != "kitchen"]
    smaller = tmp_path / "smaller.geojson"
    smaller.write_text(json.dumps(plan))
    mapping = tmp_path / "map.json"
    data = json.loads((EXAMPLES / "home-devices.json").read_text())
    del data["devices"]["kitchen_beam"]
    mapping.write_text(json.dumps(data))
    proc = watch(mosquitto, tmp_path, "--publish", url, env=smaller, mapping=mapping)
    try:
        rec.wait_for(lambda r: (f"homeassistant/binary_sensor/{node}/r3/config", b"")
                     in [(t, p) for t, p, _ in r.messages])
    finally:
        stop(proc)
    assert set(retained(mosquitto, "homeassistant/#")) == {
        f"homeassistant/binary_sensor/{node}/r1/config",
        f"homeassistant/binary_sensor/{node}/r2/config",
        f"homeassistant/sensor/{node}/possible_regions/config",
        f"homeassistant/sensor/{node}/consistency/config"}
    # the first state file again, without --publish: everything it published is cleared
    proc = watch(mosquitto, tmp_path, "--state", str(state))
    _, err = stop_after(proc, lambda: not retained(mosquitto, "homeassistant/#", 0.3))
    rec.close()
    assert "--publish is gone" in err
    assert retained(mosquitto, f"beamfilter/{SITE}/#") == {}


def stop_after(proc: subprocess.Popen[str], done: Any, timeout: float = 20.0
               ) -> tuple[dict[str, Any], str]:
    deadline = time.monotonic() + timeout
    try:
        while not done() and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        result = stop(proc)
    return result


def test_unpublish_clears_a_site(mosquitto: Broker, tmp_path: Path) -> None:
    url = f"mqtt://127.0.0.1:{mosquitto.port}/beamfilter/{SITE}"
    proc = watch(mosquitto, tmp_path, "--publish", url)
    stop_after(proc, lambda: len(retained(mosquitto, "homeassistant/#", 0.3)) == 5)
    out = subprocess.run([*CLI, "unpublish", url],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("cleared") == 7
    assert retained(mosquitto, "homeassistant/#") == {}
    assert retained(mosquitto, f"beamfilter/{SITE}/#") == {}


@pytest.mark.parametrize("dialect", ["zigbee2mqtt", "esphome"])
def test_emulated_dialects_reach_the_watcher(mosquitto: Broker, tmp_path: Path,
                                             dialect: str) -> None:
    mapping = tmp_path / "map.json"
    data = json.loads((EXAMPLES / "home-devices.json").read_text())
    if dialect == "esphome":  # every device an ESPHome binary sensor
        data["devices"] = {
            name: {"beam": spec["beam"], "esphome": "house", "sensor": name}
            for name, spec in data["devices"].items()}
    mapping.write_text(json.dumps(data))
    proc = watch(mosquitto, tmp_path, "--debounce", "100", mapping=mapping)
    try:
        time.sleep(1.5)  # connected and subscribed (the watcher waits for the broker)
        sent = subprocess.run(
            [*CLI, "emulate", str(HOME), "--to",
             f"mqtt://127.0.0.1:{mosquitto.port}", "--dialect", dialect, "--devices",
             str(mapping), "--events", "6", "--rate", "1.5", "--seed", "3", "--garbage", "0.5",
             "--json"], capture_output=True, text=True, timeout=60)
        assert sent.returncode == 0, sent.stderr
        emulated = json.loads(sent.stdout)
        time.sleep(1.0)
        result, _ = stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    word = " ".join(emulated["word"])
    assert result["events"] == 6
    assert result["possible"] == offline(word)
    assert emulated["regions"][-1] in result["possible"]


def test_kill_9_and_restart_loses_no_crossing(mosquitto: Broker, tmp_path: Path) -> None:
    """Crossings sent while the watcher is dead wait in its persistent session; after the
    restart they are applied once, and the broker's retained states are only baselines."""
    state = tmp_path / "s.sqlite"
    pub = Publisher(mosquitto)
    pub.send("kitchen/binary_sensor/beam/state", "OFF", retain=True)
    rec = Recorder(mosquitto, f"beamfilter/{SITE}/#")
    url = f"mqtt://127.0.0.1:{mosquitto.port}/beamfilter/{SITE}"
    proc = watch(mosquitto, tmp_path, "--state", str(state), "--publish", url)
    try:
        rec.wait_for(lambda r: state_of(r) is not None)
        pub.z2m("door_outer", False)
        time.sleep(0.1)
        pub.z2m("door_inner", False)
        pub.z2m("door_outer", True)
        pub.z2m("door_inner", True)
        rec.wait_for(lambda r: (state_of(r) or {}).get("events") == 1)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        # while it is dead: living room → hall → living room (Zigbee2MQTT's last_seen times
        # the queued messages, which arrive together after the restart)
        for first, second in (("door_inner", "door_outer"), ("door_outer", "door_inner")):
            pub.z2m(first, False)
            time.sleep(0.1)
            pub.z2m(second, False)
            pub.z2m(first, True)
            pub.z2m(second, True)
            time.sleep(0.4)
        proc.communicate(timeout=10)
        proc = watch(mosquitto, tmp_path, "--state", str(state), "--publish", url)
        rec.wait_for(lambda r: (state_of(r) or {}).get("events", 0) >= 3)
        time.sleep(1.0)
        result, _ = stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
        pub.close()
        rec.close()
    word = "door door' door"
    assert _events(state) == word.split()
    assert result["possible"] == offline(word) == ["r2"]
    assert not any("flap" in r for r in _reasons(state))
