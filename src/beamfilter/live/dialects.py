"""The emulator speaking smart-home dialects (``emulate --dialect zigbee2mqtt|esphome``).

Each crossing of a simulated body becomes what the bridges publish for the mapped devices
(:mod:`beamfilter.io.sources.devices`): the device's state turns *broken*, stays so for a moment
and turns *clear* again; a pair's two devices do so one after the other, in the order of the
crossing's direction. Payloads follow each device's mapping (a JSON object holding the field, or
a plain ``ON``/``OFF``); the dialect adds what real bridges add:

- ``zigbee2mqtt``: full state objects — ``battery``, ``linkquality``, ``voltage`` and
  ``last_seen`` (ISO 8601) beside the mapped field — and, after each crossing, one repeated
  report with the state unchanged but a new link quality; availability ``{"state": "online"}``;
- ``esphome``: plain payloads; availability ``online``.

``flap`` is the chance, per crossing, of a flicker (clear and broken again 20 ms later) while
the beam is broken, which the watcher's hold time must absorb.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np

from beamfilter.errors import DialectError
from beamfilter.io.sources.devices import Device, DeviceMap
from beamfilter.io.sources.mqtt import parse_mqtt_url
from beamfilter.observation import Word

__all__ = ["DIALECTS", "DeviceMessage", "device_messages", "payload", "send_device_messages"]

DIALECTS = ("zigbee2mqtt", "esphome")
_FLICKER = 0.02


@dataclass(frozen=True, slots=True)
class DeviceMessage:
    """One message to send at ``at`` seconds after the start."""

    at: float
    topic: str
    payload: str
    retain: bool = False


def payload(device: Device, broken: bool, dialect: str, *, t: float,
            linkquality: int = 120, battery: int = 97) -> str:
    """What ``device`` publishes for a state, in ``dialect``.

    Examples
    --------
    >>> d = Device("hall", "a", "a", "zigbee2mqtt/hall", "contact", False, True, None)
    >>> json.loads(payload(d, True, "zigbee2mqtt", t=0.0))["contact"]
    False
    >>> e = Device("n/s", "a", "a", "n/binary_sensor/s/state", None, "ON", "OFF", None)
    >>> payload(e, False, "esphome", t=0.0)
    'OFF'
    """
    value = device.broken if broken else device.clear
    if value is None:  # "anything else": the opposite of a boolean, else a plain word
        value = (not device.broken) if isinstance(device.broken, bool) else (
            0 if isinstance(device.broken, int | float) and device.broken != 0 else
            1 if isinstance(device.broken, int | float) else "OFF")
    if device.field is None:
        return str(value)
    obj: dict[str, Any] = {}
    if dialect == "zigbee2mqtt":
        obj = {"battery": battery, "linkquality": linkquality, "voltage": 2900 + battery,
               "last_seen": datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds")
               .replace("+00:00", "Z")}
    node = obj
    parts = device.field.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return json.dumps(obj)


def _devices_of(devices: DeviceMap, label: str, negative: bool) -> list[Device]:
    by_name = {d.name: d for d in devices.devices}
    if label in devices.pairs:
        first, second = devices.pairs[label]
        return [by_name[second], by_name[first]] if negative else [by_name[first],
                                                                   by_name[second]]
    for d in devices.devices:
        if d.label == label:
            return [d]
    raise DialectError(f"no device is mapped to beam label {label!r}")


def device_messages(devices: DeviceMap, word: Word, dialect: str, *, rate: float,
                    seed: int | None = None, flap: float = 0.0,
                    start: float | None = None) -> Iterator[DeviceMessage]:
    """The messages of ``word``, in time order, ``1 / rate`` seconds per crossing.

    ``start`` is the wall-clock time of the first message (for ``last_seen``).
    """
    if dialect not in DIALECTS:
        raise DialectError(f"unknown dialect {dialect!r} (known: {', '.join(DIALECTS)})")
    rng = np.random.default_rng(seed)
    period = 1.0 / rate if rate > 0 else 0.0
    # a crossing lasts a third of its period (at most 0.3 s); a pair's second edge comes after
    # a sixth of it; both well inside the pair gap, and breaks stay apart by more than the hold
    spell = min(0.3, period / 3) if period else 0.0
    step = min(0.15, period / 6) if period else 0.0
    t0 = time.time() if start is None else start
    lq = {d.name: 120 for d in devices.devices}
    for d in devices.devices:
        if d.availability is not None:
            body = json.dumps({"state": "online"}) if dialect == "zigbee2mqtt" else "online"
            yield DeviceMessage(0.0, d.availability, body, retain=True)
    for k, obs in enumerate(word):
        base = k * period
        msgs: list[DeviceMessage] = []
        group = _devices_of(devices, obs.label, obs.negative)
        for i, d in enumerate(group):
            on = base + i * step
            msgs.append(DeviceMessage(on, d.topic, payload(d, True, dialect, t=t0 + on,
                                                           linkquality=lq[d.name])))
            if flap > 0 and rng.random() < flap:
                mid = on + min(_FLICKER, spell / 4)
                msgs.append(DeviceMessage(mid, d.topic, payload(d, False, dialect, t=t0 + mid)))
                msgs.append(DeviceMessage(mid + 1e-3, d.topic,
                                          payload(d, True, dialect, t=t0 + mid + 1e-3)))
            off = on + spell
            msgs.append(DeviceMessage(off, d.topic, payload(d, False, dialect, t=t0 + off,
                                                            linkquality=lq[d.name])))
            if dialect == "zigbee2mqtt":
                lq[d.name] = int(rng.integers(60, 200))
                msgs.append(DeviceMessage(off + 1e-3, d.topic,
                                          payload(d, False, dialect, t=t0 + off + 1e-3,
                                                  linkquality=lq[d.name])))
        yield from sorted(msgs, key=lambda m: m.at)


def send_device_messages(to: str, messages: Iterator[DeviceMessage], *,
                         stop: threading.Event | None = None, timeout: float = 30.0,
                         qos: int = 1) -> int:
    """Publish ``messages`` to the broker of ``to`` (``mqtt[s]://HOST:PORT[/ignored]``) at their
    times; return how many were sent. Waits until the broker has taken every one (QoS 1)."""
    import paho.mqtt.client as mqtt

    url = to if "/" in to.split("://", 1)[-1] else to + "/-"
    spec = parse_mqtt_url(url)
    client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv311)
    spec.configure(client)
    client.max_inflight_messages_set(100)
    client.max_queued_messages_set(0)
    connected = threading.Event()
    refused: list[str] = []

    def on_connect(client: Any, userdata: Any, flags: Any, reason: Any,
                   properties: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            refused.append(str(reason))
        connected.set()

    client.on_connect = on_connect
    client.connect_async(spec.host, spec.port, keepalive=30)
    client.loop_start()
    infos = []
    try:
        if not connected.wait(timeout) or refused:
            raise DialectError(f"{spec.name}: no connection to the broker"
                               + (f" ({refused[0]})" if refused else f" within {timeout:g} s"))
        started = time.monotonic()
        for m in messages:
            delay = started + m.at - time.monotonic()
            if delay > 0:
                if stop is None:
                    time.sleep(delay)
                elif stop.wait(delay):
                    break
            if stop is not None and stop.is_set():
                break
            infos.append(client.publish(m.topic, m.payload, qos=qos, retain=m.retain))
        for info in infos:
            info.wait_for_publish(timeout)
        return len(infos)
    finally:
        client.disconnect()
        client.loop_stop()
