"""Home Assistant discovery configurations and the state document (offline)."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter import examples
from beamfilter.cli.common import load
from beamfilter.errors import BeamfilterError
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.logs import Event
from beamfilter.io.sources.base import Item, Received, Source
from beamfilter.io.sources.devices import Device
from beamfilter.live.publish import Publisher, discovery_configs, parse_publish_url, state_payload
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher
from beamfilter.words import parse_word

REGIONS = [f"r{k}" for k in range(1, 8)]
EXAMPLES = examples.path("fig1").parent  # the shipped examples (package data)


def _render(template: str, state: dict[str, object]) -> str:
    """A value template rendered as Home Assistant renders it (Jinja, ``value_json``)."""
    jinja2 = pytest.importorskip("jinja2", reason="renders the templates as Home Assistant")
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


class _Batch(Source):
    """A source that yields one batch of events, then finishes."""

    name = "batch"

    def __init__(self, labels: list[tuple[str, int | None]]) -> None:
        self.items: list[Item] = [Received(Event(label, d, source="batch"), 0.0, f"#{k}")
                                  for k, (label, d) in enumerate(labels)]

    def poll(self, timeout: float) -> list[Item]:
        items, self.items = self.items, []
        self.finished = True
        return items


class _Client:
    def __init__(self) -> None:
        self.sent: list[tuple[str, str]] = []

    def publish(self, topic: str, payload: str, **kwargs: object) -> None:
        self.sent.append((topic, payload))


def test_one_state_per_event_also_within_a_batch() -> None:
    loaded = load(str(EXAMPLES / "fig3b.geojson"))
    word = "a' b a a' b a c d d' c"
    obs = parse_word(word, loaded.alphabet)
    directed = loaded.alphabet.directed
    labels = [(o.label, (-1 if o.negative else 1) if directed[o.label] else None) for o in obs]
    pub = Publisher(parse_publish_url("mqtt://127.0.0.1:1/beamfilter/lab"), ["r1"])
    client = _Client()
    pub.client = client
    watcher = Watcher(loaded.graph, _Batch(labels), Store(None), on_change=pub.on_change)
    watcher.run()
    states = [json.loads(p) for t, p in client.sent if t == "beamfilter/lab/state"]
    run = RegionFilter(loaded.graph).run(obs)
    assert [s["events"] for s in states] == list(range(1, len(obs) + 1))
    assert [s["possible"] for s in states] == [list(state.ids) for state in run.states[1:]]
    assert [s["last_event"]["observation"] for s in states] == [str(o) for o in obs]
    assert states[-1]["sequences"] is not None and states[0]["sequences"] is None
