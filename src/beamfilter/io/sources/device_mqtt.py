"""Smart-home devices on MQTT as a live source: bridge messages in, beam crossings out.

:class:`DeviceMqttSource` is the MQTT source of :mod:`beamfilter.io.sources.mqtt` (the same
connection, reconnection, TLS, login and acknowledgement after the commit) that reads the
topics of a :class:`~beamfilter.io.sources.devices.DeviceMap` instead of beamfilter's own
events. It subscribes to the URL's topic filter (a wildcard such as ``zigbee2mqtt/#`` catches
devices that are not mapped, which are then reported) and to every mapped state and
availability topic the filter does not cover.

What each message becomes:

- a state message of a mapped device → :class:`~beamfilter.io.sources.edges.EdgeDetector`;
  a ``crossing`` goes on (through the :class:`~beamfilter.io.sources.edges.Pairer` for paired
  beams) as an event ``{"label", "dir", "t"}``, ``t`` being Zigbee2MQTT's ``last_seen`` when the
  payload has it, else the time of receipt; ``unchanged`` reports, clears and retained states
  are counted per device and yield nothing; a ``flap`` is a rejected input (``flap: ...``);
- an availability message → the device's availability (``online``/``offline``), shown on the
  dashboard (:meth:`DeviceMqttSource.device_snapshot`);
- anything else is a rejected input with its reason: a topic no device is mapped to
  (``unknown device``), a payload that is not JSON, lacks the field or has the wrong type, an
  unpaired half of a pair. Nothing stops the watcher. Topics that a wide filter brings but that
  are nobody's beam (Home Assistant's discovery, beamfilter's answers, a bridge's own topics,
  unmapped devices' availability; :data:`IGNORED`) are only counted.

Messages that yield no item are acknowledged at once: they hold nothing the store must keep.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from beamfilter.errors import ReadingError
from beamfilter.io.logs import Event
from beamfilter.io.sources.base import Item, Received, Rejected, now
from beamfilter.io.sources.devices import Device, DeviceMap
from beamfilter.io.sources.edges import Crossing, EdgeDetector, Pairer, Unpaired
from beamfilter.io.sources.mqtt import MqttSource, MqttSpec

__all__ = ["DeviceMqttSource", "topic_matches"]

_SHOWN = 80
#: Topics a wide filter (``#``) brings that are nobody's beam and not bad input: Home
#: Assistant's discovery, beamfilter's own answers, the bridges' own topics and the
#: availability of devices that are not mapped. They are counted (``ignored``), not rejected.
IGNORED = ("homeassistant/#", "beamfilter/#", "+/bridge/#", "+/availability", "+/+/availability",
           "+/status", "tele/+/LWT", "tele/+/STATE", "tele/+/INFO1", "tele/+/INFO2",
           "tele/+/INFO3", "stat/+/RESULT", "stat/+/STATUS", "+/debug")


class _Retained(bytes):
    """A payload the broker sent from its store on subscribing (the message's retain flag)."""


def topic_matches(pattern: str, topic: str) -> bool:
    """Whether an MQTT topic filter (with ``+`` and ``#``) matches ``topic``.

    Examples
    --------
    >>> [topic_matches(f, "zigbee2mqtt/hall/availability")
    ...  for f in ("zigbee2mqtt/#", "zigbee2mqtt/+", "+/+/availability", "#")]
    [True, False, True, True]
    """
    fp, tp = pattern.split("/"), topic.split("/")
    for i, part in enumerate(fp):
        if part == "#":
            return True
        if i >= len(tp) or (part != "+" and part != tp[i]):
            return False
    return len(fp) == len(tp)


class DeviceMqttSource(MqttSource):
    """An MQTT source reading smart-home devices (see the module docstring).

    Parameters
    ----------
    spec
        The broker; its topic is the subscription filter (``#`` wildcards welcome).
    devices
        The device mapping.
    options
        As for :class:`~beamfilter.io.sources.mqtt.MqttSource`.
    """

    def __init__(self, spec: MqttSpec, devices: DeviceMap, **options: Any) -> None:
        self.devices = devices
        self._by_topic = devices.by_topic
        self._by_availability = devices.by_availability
        self.edges = EdgeDetector(devices.hold)
        self.pairer = Pairer(devices.pairs, devices.pair_gap)
        self._lock = threading.Lock()
        self.availability: dict[str, str] = {}
        self._crossing_at: dict[str, float] = {}
        self.unknown = 0
        self.malformed = 0
        self.ignored = 0
        self._news = False
        super().__init__(spec, **options)

    def _subscriptions(self) -> list[tuple[str, int]]:
        qos = self.spec.qos
        subs = [(self.spec.topic, qos)]
        subs += [(t, qos) for t in self.devices.topics() if not topic_matches(self.spec.topic, t)]
        return subs

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        payload = _Retained(message.payload) if message.retain else message.payload
        self._inbox.append((self._generation, payload, message.mid, message.qos, message.topic,
                            now()))

    def poll(self, timeout: float) -> list[Item]:
        items = super().poll(timeout)
        late = self.pairer.expire(time.time())
        return items + [self._outcome(o, None, "pair", time.time()) for o in late]

    def _items(self, raw: list[tuple[int, bytes, int, int, str, float]]) -> list[Item]:
        out: list[Item] = []
        silent: list[tuple[int, int, int]] = []
        for entry in raw:
            generation, payload, mid, qos, topic, at = entry
            n = self._messages
            token = (generation, mid, qos)
            try:
                made = self._message(payload, topic, n, at, token)
            except Exception as exc:  # one bad message must never stop a watcher
                made = [Rejected(self.name, f"message {n} (topic {topic})", payload[:40].hex(" "),
                                 f"unreadable ({type(exc).__name__}: {str(exc)[:_SHOWN]})", at,
                                 token=token)]
            self._messages += 1
            if made:
                out.extend(made)
            else:
                silent.append(token)
                self._news = True  # a device's state, counts or availability moved
        # messages that made no item hold nothing to store: acknowledge them now (commit only
        # looks at the tokens), or they would fill the broker's window of unacknowledged ones
        self.commit([Rejected("", "", "", "", 0.0, token=t) for t in silent])
        return out

    def _message(self, payload: bytes, topic: str, n: int, at: float,
                 token: tuple[int, int, int]) -> list[Item]:
        where = f"message {n} (topic {topic})"
        device = self._by_topic.get(topic)
        if device is None:
            watchers = self._by_availability.get(topic)
            if watchers is not None:
                return self._availability(watchers, payload, where, at, token)
            if any(topic_matches(p, topic) for p in IGNORED):
                with self._lock:
                    self.ignored += 1
                return []
            with self._lock:
                self.unknown += 1
            return [Rejected(self.name, where, _shown(payload), "unknown device: no device is "
                             f"mapped to topic {topic!r}", at, token=token)]
        try:
            reading = device.read(bytes(payload))
        except ReadingError as exc:
            with self._lock:
                self.malformed += 1
            return [Rejected(self.name, where, _shown(payload), f"{exc} (device {device.name})",
                             at, token=token)]
        t = reading.t if reading.t is not None else at
        with self._lock:
            verdict = self.edges.report(device.name, reading.broken, t,
                                        retained=isinstance(payload, _Retained))
        if verdict == "flap":
            return [Rejected(self.name, where, _shown(payload),
                             f"flap: {device.name} broken again within the hold time "
                             f"({1000 * self.devices.hold:g} ms) after it cleared", at,
                             token=token)]
        if verdict != "crossing":
            return []
        outcomes = self.pairer.edge(device.name, device.label, t, arrival=at)
        return [self._outcome(o, token, where, at) for o in outcomes]

    def _outcome(self, o: Crossing | Unpaired, token: Any, where: str, at: float) -> Item:
        if isinstance(o, Unpaired):
            # the token goes with the message at hand; the half's own message was acked already
            return Rejected(self.name, f"{where} ({o.device})", f"{o.device} broken",
                            f"unpaired half of pair {o.label!r}: {o.reason}", at, token=token)
        with self._lock:
            for d in o.devices:
                self._crossing_at[d] = o.t
        event = Event(o.label, o.dir, o.t, None, self.name, 0)
        return Received(event, at, f"{where} ({'→'.join(o.devices)})", token=token)

    def _availability(self, watchers: list[Device], payload: bytes, where: str, at: float,
                      token: tuple[int, int, int]) -> list[Item]:
        state = watchers[0].availability_of(bytes(payload))
        if state is None:
            return [Rejected(self.name, where, _shown(payload),
                             "unexpected availability: neither online nor offline (device "
                             f"{watchers[0].name})",
                             at, token=token)]
        with self._lock:
            for d in watchers:
                self.availability[d.name] = state
        return []

    def take_news(self) -> bool:
        """Whether messages that made no item changed what :meth:`device_snapshot` shows
        since the last call (the watcher then refreshes its views)."""
        news, self._news = self._news, False
        return news

    def device_snapshot(self) -> list[dict[str, Any]]:
        """Per device, for the dashboard: availability, state, counts (thread-safe)."""
        with self._lock:
            out = []
            for d in self.devices.devices:
                s = self.edges.states.get(d.name)
                out.append({
                    "name": d.name, "beam": d.beam, "label": d.label, "topic": d.topic,
                    "availability": self.availability.get(d.name, "unknown"),
                    "state": None if s is None or s.broken is None else
                    ("broken" if s.broken else "clear"),
                    "since": None if s is None else s.changed,
                    "reports": 0 if s is None else s.reports,
                    "crossings": 0 if s is None else s.crossings,
                    "unchanged": 0 if s is None else s.unchanged,
                    "flaps": 0 if s is None else s.flaps,
                    "last_crossing": self._crossing_at.get(d.name),
                })
            return out

    @property
    def stats(self) -> dict[str, int]:
        base = dict(super().stats)
        with self._lock:
            states = list(self.edges.states.values())
            base.update({"crossings": sum(s.crossings for s in states),
                         "unchanged": sum(s.unchanged for s in states),
                         "flaps": sum(s.flaps for s in states), "unknown": self.unknown,
                         "malformed": self.malformed, "ignored": self.ignored,
                         "unpaired": self.pairer.unpaired})
        return base


def _shown(payload: bytes) -> str:
    text = bytes(payload).decode("utf-8", "replace").strip()
    return text if len(text) <= _SHOWN else text[: _SHOWN - 1] + "…"
