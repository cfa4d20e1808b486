"""Home Assistant discovery configurations and the state document (offline)."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter.errors import BeamfilterError
from beamfilter.io.sources.devices import Device
from beamfilter.live.publish import discovery_configs, parse_publish_url, state_payload

jinja2 = pytest.importorskip("jinja2")

REGIONS = [f"r{k}" for k in range(1, 8)]


def _render(template: str, state: dict[str, object]) -> str:
    """A value template rendered as Home Assistant renders it (Jinja, ``value_json``)."""
    return str(jinja2.Environment().from_string(template).render(
        value_json=state, value=json.dumps(state))).strip()


@given(possible=st.lists(st.sampled_from(REGIONS), unique=True), consistent=st.booleans())
def test_templates_read_the_state_document(possible: list[str], consistent: bool) -> None:
    target = parse_publish_url("mqtt://127.0.0.1:1883/beamfilter/flat 2")
    snap = {"possible": possible, "regions": REGIONS, "consistent": consistent,
            "impossible": 0 if consistent else 1, "events": 3, "rejected": 0,
            "sequences": "2", "latest": []}
    state = json.loads(json.dumps(state_payload(target.site, snap)))
    configs = discovery_configs(target, REGIONS)
    assert target.node == "beamfilter_flat_2"
    for topic, cfg in configs.items():
        value = _render(cfg["value_template"], state)
        if "/binary_sensor/" in topic:
            region = topic.split("/")[3]
            assert value == (cfg["payload_on"] if region in possible else cfg["payload_off"])
        elif topic.endswith("/possible_regions/config"):
            assert value == str(len(possible))
        else:
            assert value == ("consistent" if consistent else "inconsistent")
            assert value in cfg["options"]


@pytest.mark.parametrize("url", ["mqtt://h:1883/beamfilter/#", "mqtt://h:1883/",
                                 "mqtt://h:1883/b/s?discovery=a/b", "http://h/b"])
def test_bad_publish_urls(url: str) -> None:
    with pytest.raises(BeamfilterError):
        parse_publish_url(url)


def test_discovery_prefix_option() -> None:
    t = parse_publish_url("mqtt://h:1883/beamfilter/home?discovery=ha&qos=1")
    assert t.discovery == "ha" and t.spec.qos == 1
    assert all(k.startswith("ha/") for k in discovery_configs(t, ["r1"]))


def test_tasmota_sensor_field() -> None:
    d = Device("mat", "m", "m", "tele/mat/SENSOR", "Switch1", "ON", "OFF", "tele/mat/LWT",
               "tasmota", ("Online",), ("Offline",))
    assert d.read(b'{"Time": "2026-03-01T18:00:00", "Switch1": "ON"}').broken
    assert not d.read(b'{"Time": "2026-03-01T18:00:01", "Switch1": "OFF"}').broken
    assert d.availability_of(b"Offline") == "offline"
