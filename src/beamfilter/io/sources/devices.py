"""Which smart-home device is which beam: the device mapping of ``watch --devices``.

Consumer beams (IR break-beams, door contacts, PIR detectors, pressure mats) reach MQTT through a
bridge — Zigbee2MQTT, ESPHome or Tasmota — each with its own topics and payloads. A *device*
says which topic (and which field of a JSON payload) one beam of the plan listens to, and which
value means "the beam is broken". See ``docs/smart-home.md`` for the how-to.

A mapping comes from the plan (a beam feature's ``device`` property) or from a mapping file
(JSON, ``--devices FILE``; its entries win over the plan's for the same beam)::

    {"site": "home", "debounce_ms": 250, "pair_gap_ms": 2000,
     "devices": {
       "door_outer": {"beam": "d1", "zigbee2mqtt": "door_outer", "field": "contact",
                      "broken": false},
       "hall_pir":   {"beam": "h", "zigbee2mqtt": "hall_pir", "field": "occupancy"},
       "stairs":     {"beam": "s", "esphome": "stairs", "sensor": "beam"},
       "garage":     {"beam": "g", "tasmota": "garage"},
       "mat":        {"beam": "m", "tasmota": "mat", "field": "Switch1"},
       "other":      {"beam": "o", "topic": "house/o/state", "field": "state.tripped",
                      "broken": 1, "availability": "house/o/online"}}}

========================  =====================================  ==========================
dialect (key)             state topic, field                     broken / availability
========================  =====================================  ==========================
``zigbee2mqtt``: NAME     ``zigbee2mqtt/NAME``, ``field``         ``contact``: ``false``,
                          (default ``contact``)                  else ``true``;
                                                                 ``zigbee2mqtt/NAME/availability``
``esphome``: NODE         ``NODE/binary_sensor/SENSOR/state``,   ``ON`` (clear: ``OFF``);
(``sensor``: SENSOR)      the whole payload                      ``NODE/status``
``tasmota``: DEVICE       ``stat/DEVICE/POWER`` (whole payload)  ``ON`` (clear: ``OFF``);
                          or, with ``field``,                    ``tele/DEVICE/LWT``
                          ``tele/DEVICE/SENSOR`` field
``topic``: TOPIC          the topic; ``field`` optional           ``broken`` required;
                                                                 ``availability`` optional
========================  =====================================  ==========================

``prefix`` changes the Zigbee2MQTT base topic (default ``zigbee2mqtt``); ``topic``,
``availability``, ``broken`` and ``clear`` may override any dialect's defaults. A ``field`` is a
dotted path into a JSON object (``"state.tripped"``). Every beam has at most one device; the two
beams of a declared pair (the plan's ``pair`` property) must both have one, and together they
give the directed crossings of the pair (see :mod:`beamfilter.io.sources.edges`). A directed beam
that is not a pair cannot be mapped: a single binary device does not see a direction.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from beamfilter.environment import Environment
from beamfilter.errors import DeviceMapError, ReadingError

__all__ = [
    "DIALECTS",
    "Device",
    "DeviceMap",
    "Reading",
    "load_device_map",
    "payload_time",
]

DIALECTS = ("zigbee2mqtt", "esphome", "tasmota", "topic")
_KEYS = {"beam", "zigbee2mqtt", "esphome", "tasmota", "topic", "sensor", "field", "broken",
         "clear", "availability", "prefix", "name"}
_FILE_KEYS = {"site", "debounce_ms", "pair_gap_ms", "devices"}
#: Default hold time: a beam must have been clear this long before a new break counts.
DEFAULT_HOLD = 0.25
#: Default largest gap between the two edges of a pair that make one directed crossing.
DEFAULT_PAIR_GAP = 2.0
_SHOWN = 60


@dataclass(frozen=True, slots=True)
class Reading:
    """What one state message says: ``broken`` and, when the payload carries one, its time."""

    broken: bool
    t: float | None = None


@dataclass(frozen=True)
class Device:
    """One device: the beam it watches, where its state arrives, and what "broken" looks like.

    ``field`` is a dotted path into a JSON object payload, or ``None`` for a plain payload (the
    whole text, compared without case). ``clear`` is the value meaning "not broken"; ``None``
    accepts any other value of the same type as ``broken``.

    Examples
    --------
    >>> d = Device("hall", "a", "a", "zigbee2mqtt/hall", "contact", False, True, None)
    >>> d.read(b'{"battery": 97, "contact": false, "linkquality": 120}').broken
    True
    >>> try:
    ...     d.read(b'{"contact": "no"}')
    ... except ReadingError as exc:
    ...     print(exc)
    wrong type: field 'contact' is a string ('no'), expected a boolean
    """

    name: str
    beam: str
    label: str
    topic: str
    field: str | None
    broken: Any
    clear: Any = None
    availability: str | None = None
    dialect: str = "topic"
    online: tuple[str, ...] = ("online",)
    offline: tuple[str, ...] = ("offline",)

    def read(self, payload: bytes) -> Reading:
        """The state a message on :attr:`topic` reports; :class:`ReadingError` says why not."""
        try:
            text = payload.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ReadingError(f"not UTF-8: byte {exc.start}") from None
        if self.field is None:
            return Reading(self._compare(text.strip(), "payload"))
        try:
            data = json.loads(text)
        except (ValueError, RecursionError):
            raise ReadingError(f"not JSON: {_shown(text)!r} (expected an object with "
                               f"{self.field!r})") from None
        if not isinstance(data, dict):
            raise ReadingError(f"not a JSON object: {_shown(text)!r}")
        value: Any = data
        for part in self.field.split("."):
            if not isinstance(value, dict) or part not in value:
                raise ReadingError(f"missing field: no field {self.field!r} in "
                                   f"{_shown(text)!r}")
            value = value[part]
        return Reading(self._compare(value, f"field {self.field!r}"), payload_time(data))

    def _compare(self, value: Any, what: str) -> bool:
        expected = _kind(self.broken)
        if _kind(value) != expected:
            raise ReadingError(f"wrong type: {what} is {_article(_kind(value))} "
                               f"({_shown_value(value)}), expected {_article(expected)}")
        if _same(value, self.broken):
            return True
        if self.clear is None or _same(value, self.clear):
            return False
        raise ReadingError(f"unexpected value: {what} is {_shown_value(value)}, neither broken "
                           f"({_shown_value(self.broken)}) nor clear ({_shown_value(self.clear)})")

    def availability_of(self, payload: bytes) -> str | None:
        """``"online"``, ``"offline"`` or ``None`` (not understood) for an availability message
        (plain ``online``/``offline`` or Zigbee2MQTT's ``{"state": "online"}``)."""
        text = payload.decode("utf-8", "replace").strip()
        if text.startswith("{"):
            try:
                data = json.loads(text)
            except ValueError:
                return None
            text = str(data.get("state", "")) if isinstance(data, dict) else ""
        low = text.lower()
        if low in (s.lower() for s in self.online):
            return "online"
        if low in (s.lower() for s in self.offline):
            return "offline"
        return None

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "beam": self.beam, "label": self.label, "topic": self.topic,
                "field": self.field, "broken": self.broken, "clear": self.clear,
                "availability": self.availability, "dialect": self.dialect}


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if value is None:
        return "null"
    return "object" if isinstance(value, dict) else "list"


def _article(kind: str) -> str:
    return "an object" if kind == "object" else f"a {kind}"


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, str) and isinstance(b, str):
        return a.casefold() == b.casefold()
    return bool(a == b)


def _shown(text: str) -> str:
    text = text.strip()
    return text if len(text) <= _SHOWN else text[: _SHOWN - 1] + "…"


def _shown_value(value: Any) -> str:
    try:
        return _shown(json.dumps(value)) if not isinstance(value, str) else repr(_shown(value))
    except (TypeError, ValueError):
        return "?"


def payload_time(data: Mapping[str, Any]) -> float | None:
    """Seconds since the epoch from Zigbee2MQTT's ``last_seen`` (ISO 8601 text, or epoch
    milliseconds as a number), when the payload has it.

    Examples
    --------
    >>> payload_time({"last_seen": "1970-01-01T00:00:02.500Z"}), payload_time({"last_seen": 1500})
    (2.5, 1.5)
    >>> payload_time({"contact": True}) is None
    True
    """
    seen = data.get("last_seen")
    if isinstance(seen, bool):
        return None
    if isinstance(seen, int | float) and math.isfinite(seen):
        return float(seen) / 1000.0
    if isinstance(seen, str):
        try:
            dt = datetime.fromisoformat(seen.replace("Z", "+00:00"))
        except ValueError:
            return None
        return (dt if dt.tzinfo else dt.replace(tzinfo=UTC)).timestamp()
    return None


@dataclass(frozen=True)
class DeviceMap:
    """Every device of a site, with the settings of the mapping (see the module docstring).

    ``pairs`` maps the label of each paired beam's first member to the two devices
    ``(first, second)``: an edge of the first then the second is a positive crossing.
    """

    devices: tuple[Device, ...]
    site: str | None = None
    hold: float = DEFAULT_HOLD
    pair_gap: float = DEFAULT_PAIR_GAP
    pairs: Mapping[str, tuple[str, str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # a state topic is one device's; an availability topic may be shared (the sensors of
        # one ESPHome node share NODE/status) but is nobody's state topic
        state: dict[str, str] = {}
        for d in self.devices:
            if d.topic in state:
                raise DeviceMapError(d.name, f"topic {d.topic!r} is also used by "
                                             f"{state[d.topic]!r}")
            state[d.topic] = d.name
        for d in self.devices:
            if d.availability in state:
                raise DeviceMapError(d.name, f"availability topic {d.availability!r} is the "
                                             f"state topic of {state[d.availability]!r}")

    @property
    def by_topic(self) -> dict[str, Device]:
        return {d.topic: d for d in self.devices}

    @property
    def by_availability(self) -> dict[str, list[Device]]:
        out: dict[str, list[Device]] = {}
        for d in self.devices:
            if d.availability is not None:
                out.setdefault(d.availability, []).append(d)
        return out

    def topics(self) -> list[str]:
        """Every topic to subscribe to: state and availability topics, sorted."""
        return sorted({d.topic for d in self.devices}
                      | {d.availability for d in self.devices if d.availability})

    def to_json(self) -> dict[str, Any]:
        return {"site": self.site, "hold_ms": round(1000 * self.hold, 3),
                "pair_gap_ms": round(1000 * self.pair_gap, 3),
                "devices": [d.to_json() for d in self.devices],
                "pairs": {k: list(v) for k, v in self.pairs.items()}}


def _device(name: str, spec: Any, beam_label: Mapping[str, str], where: str) -> Device:
    if not isinstance(spec, dict):
        raise DeviceMapError(where, f"a device must be a JSON object, got {spec!r}")
    unknown = set(spec) - _KEYS
    if unknown:
        raise DeviceMapError(where, f"unknown key(s) {', '.join(sorted(unknown))} (known: "
                                    f"{', '.join(sorted(_KEYS))})")
    beam = spec.get("beam")
    if not isinstance(beam, str) or beam not in beam_label:
        raise DeviceMapError(where, f"'beam' must name a beam of the plan, got {beam!r} "
                                    f"(beams: {', '.join(sorted(beam_label))})")
    dialects = [k for k in DIALECTS if k in spec]
    if len(dialects) != 1:
        raise DeviceMapError(where, "give exactly one of " + ", ".join(DIALECTS) +
                             (f" (got {', '.join(dialects)})" if dialects else ""))
    dialect = dialects[0]
    ident = spec[dialect]
    if not isinstance(ident, str) or not ident or any(c in ident for c in "+#\0"):
        raise DeviceMapError(where, f"{dialect!r} must be a topic name without wildcards, "
                                    f"got {ident!r}")
    for key in ("field", "availability", "sensor", "prefix", "topic"):
        if key in spec and spec[key] is not None and (not isinstance(spec[key], str)
                                                     or not spec[key]):
            raise DeviceMapError(where, f"{key!r} must be a non-empty string, got {spec[key]!r}")
    fld: str | None = spec.get("field")
    online, offline = ("online",), ("offline",)
    if dialect == "zigbee2mqtt":
        topic = f"{spec.get('prefix', 'zigbee2mqtt')}/{ident}"
        fld = fld or "contact"
        broken: Any = fld != "contact"
        clear: Any = not broken
        availability: str | None = f"{topic}/availability"
    elif dialect == "esphome":
        sensor = spec.get("sensor") or name
        topic = f"{ident}/binary_sensor/{sensor}/state"
        broken, clear, availability = "ON", "OFF", f"{ident}/status"
    elif dialect == "tasmota":
        topic = f"tele/{ident}/SENSOR" if fld else f"stat/{ident}/POWER"
        broken, clear, availability = "ON", "OFF", f"tele/{ident}/LWT"
        online, offline = ("Online",), ("Offline",)
    else:
        topic, availability = ident, None
        if "broken" not in spec:
            raise DeviceMapError(where, "a device given by 'topic' needs 'broken' (the value "
                                        "that means the beam is broken)")
        broken = spec["broken"]
        clear = None
    if "broken" in spec:
        broken = spec["broken"]
        clear = spec.get("clear", (not broken) if isinstance(broken, bool) else None)
    elif "clear" in spec:
        clear = spec["clear"]
    if _kind(broken) not in ("boolean", "number", "string"):
        raise DeviceMapError(where, f"'broken' must be a boolean, number or string, got "
                                    f"{broken!r}")
    if clear is not None and _kind(clear) != _kind(broken):
        raise DeviceMapError(where, f"'clear' ({clear!r}) must have the type of 'broken' "
                                    f"({broken!r})")
    if clear is not None and _same(clear, broken):
        raise DeviceMapError(where, f"'clear' and 'broken' are the same value {broken!r}")
    if fld is None and not isinstance(broken, str):
        raise DeviceMapError(where, "a plain payload (no 'field') is text: 'broken' must be a "
                                    f"string, got {broken!r}")
    topic = spec.get("topic", topic) if dialect != "topic" else topic
    availability = spec.get("availability", availability)
    return Device(str(spec.get("name") or name), beam, beam_label[beam], topic, fld, broken,
                  clear, availability, dialect, online, offline)


def _plan_devices(plan: Mapping[str, Any] | None) -> dict[str, Any]:
    """``{beam id: device spec}`` from the beams' ``device`` properties of raw GeoJSON."""
    out: dict[str, Any] = {}
    if not isinstance(plan, Mapping):
        return out
    for feature in plan.get("features") or ():
        if not isinstance(feature, dict):
            continue
        props = feature.get("properties") or {}
        if isinstance(props, dict) and props.get("kind") == "beam" and "device" in props:
            spec = props["device"]
            if isinstance(spec, dict):
                spec = {"beam": str(feature.get("id")), **spec}
            out[str(feature.get("id"))] = spec
    return out


def load_device_map(env: Environment, *, plan: Mapping[str, Any] | None = None,
                    path: str | Path | None = None, hold: float | None = None,
                    site: str | None = None) -> DeviceMap | None:
    """The device mapping of ``env``: the plan's ``device`` properties, then the mapping file.

    Returns ``None`` when neither maps any device. ``hold`` (seconds) overrides the file's
    ``debounce_ms``; ``site`` its ``site``.

    Raises
    ------
    DeviceMapError
        A file that is missing or not JSON, an unknown key, a device naming an unknown beam, two
        devices on one beam or one topic, a directed beam that is not a pair, half a pair mapped.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> env = Environment(beams=(Beam("a", (0, 0), (0, 1), label="a"),))
    >>> plan = {"features": [{"id": "a", "properties": {"kind": "beam",
    ...         "device": {"zigbee2mqtt": "hall_pir", "field": "occupancy"}}}]}
    >>> m = load_device_map(env, plan=plan)
    >>> [(d.name, d.topic, d.field, d.broken, d.availability) for d in m.devices]
    [('hall_pir', 'zigbee2mqtt/hall_pir', 'occupancy', True, 'zigbee2mqtt/hall_pir/availability')]
    """
    beam_label = {b.id: b.label for b in env.beams}
    specs: dict[str, tuple[str, Any, str]] = {}  # beam -> (device name, spec, where)
    for beam, spec in _plan_devices(plan).items():
        name = _default_name(spec, beam)
        specs[beam] = (name, spec, f"plan: beam {beam!r} device")
    data: dict[str, Any] = {}
    if path is not None:
        data = _read_file(Path(path))
        for name, spec in (data.get("devices") or {}).items():
            where = f"{path}: device {name!r}"
            target: Any = spec.get("beam") if isinstance(spec, dict) else None
            key = target if isinstance(target, str) else f"?{name}"
            if key in specs and specs[key][2].startswith(str(path)):
                raise DeviceMapError(where, f"beam {key!r} already has device "
                                            f"{specs[key][0]!r}")
            specs[key] = (name, spec, where)
    hold_s = hold if hold is not None else _millis(data, "debounce_ms", DEFAULT_HOLD, path)
    gap = _millis(data, "pair_gap_ms", DEFAULT_PAIR_GAP, path)
    site_name: Any = site or data.get("site")
    if site_name is not None and not isinstance(site_name, str):
        raise DeviceMapError(str(path), f"'site' must be a string, got {site_name!r}")
    if not specs:
        return None
    devices = tuple(_device(n, s, beam_label, w) for n, s, w in specs.values())
    where_of = {d.name: w for d, (_, _, w) in zip(devices, specs.values(), strict=True)}
    names = [d.name for d in devices]
    for d in devices:
        if names.count(d.name) > 1:
            raise DeviceMapError(where_of[d.name], "two devices have this name")
    by_beam = {d.beam: d for d in devices}
    pairs: dict[str, tuple[str, str]] = {}
    order = [b.id for b in env.beams]
    for b in env.beams:
        if b.id not in by_beam:
            continue
        if b.directed:
            raise DeviceMapError(where_of[by_beam[b.id].name], f"beam {b.id!r} is directed: "
                                 "one binary device cannot see a direction; declare two "
                                 "undirected beams as a pair and map both")
        if b.pair is not None:
            if b.pair not in by_beam:
                raise DeviceMapError(where_of[by_beam[b.id].name],
                                     f"beam {b.id!r} is paired with {b.pair!r}, which has no "
                                     "device: map both beams of a pair")
            if order.index(b.id) < order.index(b.pair):
                first, second = by_beam[b.id], by_beam[b.pair]
                pairs[first.label] = (first.name, second.name)
    try:
        return DeviceMap(devices, site_name, hold_s, gap, pairs)
    except DeviceMapError as exc:  # two devices on one topic: say in which file
        raise DeviceMapError(where_of.get(exc.where, exc.where), exc.problem) from None


def _default_name(spec: Any, beam: str) -> str:
    if isinstance(spec, dict):
        for key in ("name", "zigbee2mqtt", "tasmota"):
            if isinstance(spec.get(key), str):
                return str(spec[key])
        if isinstance(spec.get("esphome"), str):
            return f"{spec['esphome']}/{spec.get('sensor') or beam}"
    return beam


def _read_file(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DeviceMapError(str(path), f"cannot read the mapping file ({exc.strerror})") from None
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise DeviceMapError(str(path), f"not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise DeviceMapError(str(path), "a mapping file is a JSON object with 'devices'")
    unknown = set(data) - _FILE_KEYS
    if unknown:
        raise DeviceMapError(str(path), f"unknown key(s) {', '.join(sorted(unknown))} (known: "
                                        f"{', '.join(sorted(_FILE_KEYS))})")
    if not isinstance(data.get("devices", {}), dict):
        raise DeviceMapError(str(path), "'devices' must be an object: device name → device")
    return data


def _millis(data: Mapping[str, Any], key: str, default: float, path: Any) -> float:
    if key not in data:
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and value >= 0):
        raise DeviceMapError(str(path), f"{key!r} must be a number of milliseconds >= 0, got "
                                        f"{value!r}")
    return float(value) / 1000.0
