"""Answers published back to MQTT, with Home Assistant discovery (``watch --publish URL``).

``--publish mqtt://HOST:PORT/beamfilter/SITE`` makes the watcher publish, under the URL's topic
``BASE`` (here ``beamfilter/SITE``; the site's name is its last level):

================================================  ===========================================
topic (all retained, QoS 1)                       payload
================================================  ===========================================
``BASE/state``                                    the answers after every applied event:
                                                  ``{"site", "possible", "count",
                                                  "regions", "sequences", "consistent",
                                                  "impossible", "events", "rejected",
                                                  "last_event", "t"}``
``BASE/availability``                             ``online`` while the watcher runs;
                                                  ``offline`` when it stops, also as the last
                                                  will the broker sends when it dies
``homeassistant/binary_sensor/NODE/rK/config``    one per region: "rK possibly occupied",
                                                  device class ``occupancy``
``homeassistant/sensor/NODE/possible_regions/``   the number of possible regions
``config``
``homeassistant/sensor/NODE/consistency/config``  ``consistent`` / ``inconsistent``
================================================  ===========================================

``NODE`` is ``beamfilter_SITE``; every entity belongs to one Home Assistant device named after
the site. The configurations use only keys documented for Home Assistant's MQTT binary sensor
and sensor (https://www.home-assistant.io/integrations/binary_sensor.mqtt/,
https://www.home-assistant.io/integrations/sensor.mqtt/). A configuration of this site that is
no longer wanted (a region the plan lost, a site no longer published) is cleared with an empty
retained payload, which is how Home Assistant removes a discovered entity. ``?discovery=PREFIX``
changes the discovery prefix (default ``homeassistant``).

The publisher has its own MQTT connection, with paho's network thread (it publishes a few
messages a second at most), and retries a lost broker by itself.
"""

from __future__ import annotations

import contextlib
import json
import re
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs, urlencode

from beamfilter.errors import PublishError
from beamfilter.io.sources.mqtt import MqttSpec, parse_mqtt_url
from beamfilter.live.snapshot import Snapshot

__all__ = ["PublishTarget", "Publisher", "clear_site", "discovery_configs",
           "parse_publish_url", "state_payload"]


@dataclass(frozen=True)
class PublishTarget:
    """Where answers go: the broker, the base topic, the site and the discovery prefix."""

    spec: MqttSpec
    base: str
    site: str
    discovery: str = "homeassistant"

    @property
    def node(self) -> str:
        return "beamfilter_" + re.sub(r"[^A-Za-z0-9_-]", "_", self.site)

    @property
    def state_topic(self) -> str:
        return f"{self.base}/state"

    @property
    def availability_topic(self) -> str:
        return f"{self.base}/availability"

    @property
    def config_filter(self) -> str:
        """Every discovery configuration of this site (retained ones included)."""
        return f"{self.discovery}/+/{self.node}/+/config"


def parse_publish_url(url: str) -> PublishTarget:
    """Read ``mqtt[s]://[USER@]HOST[:PORT]/BASE[?discovery=PREFIX]``.

    Examples
    --------
    >>> t = parse_publish_url("mqtt://127.0.0.1:1883/beamfilter/home")
    >>> t.base, t.site, t.node, t.state_topic, t.config_filter
    ('beamfilter/home', 'home', 'beamfilter_home', 'beamfilter/home/state', \
'homeassistant/+/beamfilter_home/+/config')
    """
    head, _, query = url.partition("?")
    opts = {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}
    discovery = opts.pop("discovery", "homeassistant")
    rest = urlencode(opts)
    spec = parse_mqtt_url(head + (f"?{rest}" if rest else ""))
    base = spec.topic.strip("/")
    if any(c in base for c in "+#") or not base:
        raise PublishError(f"{spec.name}: the --publish topic must be a plain topic such as "
                           "beamfilter/SITE (no wildcards)")
    if not discovery or any(c in discovery for c in "+#/"):
        raise PublishError(f"{spec.name}: discovery must be one topic level, got {discovery!r}")
    return PublishTarget(spec, base, base.rsplit("/", 1)[-1], discovery)


def discovery_configs(target: PublishTarget, regions: Sequence[str], *,
                      version: str = "") -> dict[str, dict[str, Any]]:
    """``{config topic: configuration}`` of every entity of the site.

    Examples
    --------
    >>> cfg = discovery_configs(parse_publish_url("mqtt://h/beamfilter/home"), ["r1", "r2"])
    >>> sorted(cfg)[0], cfg["homeassistant/binary_sensor/beamfilter_home/r1/config"]["name"]
    ('homeassistant/binary_sensor/beamfilter_home/r1/config', 'r1 possibly occupied')
    """
    device = {"identifiers": [target.node], "name": target.site, "manufacturer": "beamfilter",
              "model": "combinatorial filter", "sw_version": version or "unknown"}
    common = {"state_topic": target.state_topic, "availability_topic":
              target.availability_topic, "payload_available": "online",
              "payload_not_available": "offline", "device": device, "qos": 1}
    out: dict[str, dict[str, Any]] = {}
    for r in regions:
        out[f"{target.discovery}/binary_sensor/{target.node}/{r}/config"] = {
            "name": f"{r} possibly occupied", "unique_id": f"{target.node}_{r}",
            "device_class": "occupancy",
            "value_template": "{{ 'ON' if '" + r + "' in value_json.possible else 'OFF' }}",
            "payload_on": "ON", "payload_off": "OFF", **common}
    out[f"{target.discovery}/sensor/{target.node}/possible_regions/config"] = {
        "name": "possible regions", "unique_id": f"{target.node}_possible_regions",
        "value_template": "{{ value_json.count }}", "unit_of_measurement": "regions",
        "state_class": "measurement", "icon": "mdi:floor-plan", **common}
    out[f"{target.discovery}/sensor/{target.node}/consistency/config"] = {
        "name": "consistency", "unique_id": f"{target.node}_consistency",
        "device_class": "enum", "options": ["consistent", "inconsistent"],
        "value_template": "{{ 'consistent' if value_json.consistent else 'inconsistent' }}",
        "icon": "mdi:check-decagram", **common}
    return out


def state_payload(site: str, snap: Mapping[str, Any]) -> dict[str, Any]:
    """The retained state document of a watcher's snapshot."""
    latest = snap.get("latest") or []
    last = latest[-1] if latest else None
    return {"site": site, "possible": list(snap["possible"]), "count": len(snap["possible"]),
            "regions": list(snap["regions"]), "sequences": snap.get("sequences"),
            "consistent": bool(snap["consistent"]), "impossible": snap["impossible"],
            "events": snap["events"], "rejected": snap["rejected"],
            "last_event": None if last is None else
            {k: last.get(k) for k in ("id", "observation", "label", "dir", "t")},
            "t": time.time()}


def steps_of(snap: Mapping[str, Any], after: int) -> list[dict[str, Any]]:
    """The snapshots after each event of ``snap["latest"]`` with an id above ``after``, except
    the last (which is ``snap`` itself): the regions possible after each (from the event list),
    the number of events and impossible events up to it; ``sequences`` is only known at the
    end (``None``).

    Examples
    --------
    >>> snap = {"events": 5, "impossible": 0, "consistent": True, "possible": ["r2"],
    ...         "latest": [{"id": 4, "possible": ["r1"], "flag": None},
    ...                    {"id": 5, "possible": ["r2"], "flag": None}]}
    >>> [(s["events"], s["possible"]) for s in steps_of(snap, 3)]
    [(4, ['r1'])]
    """
    latest = [e for e in snap.get("latest") or []
              if isinstance(e.get("id"), int) and e["id"] > after and e.get("possible")
              is not None]
    out = []
    for k, e in enumerate(latest[:-1]):
        later = latest[k + 1:]
        impossible = snap["impossible"] - sum(1 for x in later if x.get("flag"))
        out.append({**snap, "events": snap["events"] - len(later), "possible": e["possible"],
                    "impossible": impossible, "consistent": impossible == 0,
                    "sequences": None, "latest": latest[:k + 1]})
    return out


def _client(target: PublishTarget, client_id: str = "") -> Any:
    import paho.mqtt.client as mqtt

    client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=client_id,
                         protocol=mqtt.MQTTv311)
    target.spec.configure(client)
    return client


class Publisher:
    """Publish a watcher's answers and their discovery configurations (module docstring).

    Call :meth:`start`, then :meth:`update` with each snapshot (``Watcher(on_change=...)``
    via :meth:`on_change`), and :meth:`close` at the end (``offline``, retained).
    """

    def __init__(self, target: PublishTarget, regions: Sequence[str], *, version: str = "",
                 timeout: float = 10.0) -> None:
        self.target = target
        self.configs = discovery_configs(target, regions, version=version)
        self.timeout = timeout
        self.published = 0
        self.cleared: list[str] = []
        self.last_error: str | None = None
        self._last_version: tuple[Any, ...] | None = None
        self._last_id = 0
        self._state: str | None = None
        self._lock = threading.Lock()
        self.connected = threading.Event()
        self.client = _client(target)
        self.client.will_set(target.availability_topic, "offline", qos=1, retain=True)
        self.client.on_connect = self._on_connect
        self.client.on_message = self._on_message
        self.client.on_disconnect = lambda *a: self.connected.clear()
        self.client.reconnect_delay_set(1, 30)

    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason: Any,
                    properties: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            self.last_error = f"connection refused: {reason}"
            return
        # on every (re)connection: the broker may have lost retained messages meanwhile
        client.publish(self.target.availability_topic, "online", qos=1, retain=True)
        for topic, cfg in self.configs.items():
            client.publish(topic, json.dumps(cfg), qos=1, retain=True)
        with self._lock:
            state = self._state
        if state is not None:
            client.publish(self.target.state_topic, state, qos=1, retain=True)
        client.subscribe(self.target.config_filter, qos=1)
        self.connected.set()

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        # a configuration of this site that is not ours (any more): clear it
        if message.payload and message.topic not in self.configs:
            client.publish(message.topic, b"", qos=1, retain=True)
            self.cleared.append(message.topic)

    def start(self) -> Publisher:
        """Connect (waiting up to ``timeout`` seconds; then it keeps trying by itself)."""
        self.client.connect_async(self.target.spec.host, self.target.spec.port, keepalive=30)
        self.client.loop_start()
        self.connected.wait(self.timeout)
        return self

    def update(self, snap: Snapshot | Mapping[str, Any]) -> bool:
        """Publish the state of ``snap`` (a watcher's snapshot, or its JSON) when it changed;
        return whether it did."""
        if isinstance(snap, Snapshot):
            snap = snap.to_json()
        latest = snap.get("latest") or []
        if latest and isinstance(latest[-1].get("id"), int):
            self._last_id = max(self._last_id, latest[-1]["id"])
        version = snap.get("events"), snap.get("impossible"), tuple(snap["possible"])
        if version == self._last_version:
            return False
        self._last_version = version
        payload = json.dumps(state_payload(self.target.site, snap))
        with self._lock:
            self._state = payload
        self.client.publish(self.target.state_topic, payload, qos=1, retain=True)
        self.published += 1
        return True

    def on_change(self, watcher: Any) -> None:
        """A ``Watcher(on_change=...)`` callback: one state per event applied since the last
        call (a batch of events is applied at once; its events come from the snapshot's list of
        latest events, the last 50), the last one with everything the snapshot says."""
        snap = watcher.snapshot().to_json()
        for step in steps_of(snap, self._last_id):
            self.update(step)
        self.update(snap)

    def close(self) -> None:
        """``offline`` (retained), wait for the broker to take what is queued, disconnect."""
        with contextlib.suppress(Exception):
            info = self.client.publish(self.target.availability_topic, "offline", qos=1,
                                       retain=True)
            if self.connected.is_set():
                info.wait_for_publish(self.timeout)
        with contextlib.suppress(Exception):
            self.client.disconnect()
        self.client.loop_stop()


def clear_site(target: PublishTarget, *, extra: Iterable[str] = (),
               timeout: float = 10.0, settle: float = 0.5) -> list[str]:
    """Remove everything a publisher left for ``target``: every retained discovery
    configuration of the site, its state and its availability (empty retained payloads).

    Returns the topics cleared.
    """
    client = _client(target)
    found: list[str] = []
    subscribed = threading.Event()
    last = [time.monotonic()]

    def on_connect(client: Any, userdata: Any, flags: Any, reason: Any, props: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            found.append(f"!refused: {reason}")
            subscribed.set()
            return
        client.subscribe(target.config_filter, qos=1)

    def on_subscribe(*args: Any) -> None:
        last[0] = time.monotonic()
        subscribed.set()

    def on_message(client: Any, userdata: Any, message: Any) -> None:
        last[0] = time.monotonic()
        if message.payload and message.topic not in found:
            found.append(message.topic)

    client.on_connect, client.on_subscribe, client.on_message = on_connect, on_subscribe, \
        on_message
    client.connect_async(target.spec.host, target.spec.port, keepalive=30)
    client.loop_start()
    try:
        if not subscribed.wait(timeout):
            raise PublishError(f"{target.spec.name}: no answer from the broker within "
                               f"{timeout:g} s")
        if found and found[0].startswith("!refused"):
            raise PublishError(f"{target.spec.name}: {found[0][1:]}")
        # retained messages follow the subscription's acknowledgement: wait until they stop
        deadline = time.monotonic() + timeout
        while time.monotonic() - last[0] < settle and time.monotonic() < deadline:
            time.sleep(0.05)
        topics = [*found, *extra, target.state_topic, target.availability_topic]
        infos = [client.publish(t, b"", qos=1, retain=True) for t in topics]
        for info in infos:
            info.wait_for_publish(timeout)
        return topics
    finally:
        client.disconnect()
        client.loop_stop()
