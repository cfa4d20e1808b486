"""An MQTT topic as a live source: one JSON message per crossing (SPEC §4), via paho-mqtt 2.x.

Delivery. The source subscribes with QoS 1 and, when it is given a ``client_id`` with
``clean_session=False`` (what ``beamfilter watch --state`` does), uses a *persistent session*:
while the watcher is away the broker queues the messages for it, and a message is acknowledged
(PUBACK) only when the consumer calls :meth:`MqttSource.commit` after writing it to its store
(paho's ``manual_ack``). A watcher killed between receiving and storing a message therefore
gets it again after a restart; the store's ``(source, seq)`` key makes the second copy a no-op.
Publishers should put a ``seq`` in every message for that reason (the emulator does); without one
a redelivered message cannot be recognised and is counted again.

Reconnection. paho's network thread reconnects by itself with exponential backoff (from
``reconnect_min`` up to ``reconnect_max`` seconds), also when the broker is not up yet when the
watcher starts. After a reconnect, acknowledgements of messages received on the old connection
are dropped (their packet ids belong to the old connection); the broker sends those messages again.

Bad messages (not UTF-8, not JSON, not an event) are rejected items naming the message number
and topic; they are acknowledged too, so the broker does not send them again.
"""

from __future__ import annotations

import hashlib
import json
import math
import queue
import re
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import parse_qs, unquote

from beamfilter.errors import ParseError
from beamfilter.io.logs import SEQ_LIMIT, Event, parse_event
from beamfilter.io.sources.base import Item, Received, Rejected, Source, SourceError, now, stamp

__all__ = ["MqttSource", "MqttSpec", "parse_mqtt_url", "session_client_id"]

_SHOWN = 80
_BATCH = 5000


@dataclass(frozen=True)
class MqttSpec:
    """The parts of ``mqtt://HOST:PORT/TOPIC?qos=1&client_id=ID&clean=0``."""

    host: str
    port: int
    topic: str
    qos: int = 1
    client_id: str | None = None
    clean_session: bool | None = None

    @property
    def name(self) -> str:
        return f"mqtt://{self.host}:{self.port}/{self.topic}"


def parse_mqtt_url(url: str) -> MqttSpec:
    """Read an ``mqtt://`` URL. The topic is everything after the first ``/`` (wildcards ``+`` and
    ``#`` allowed, ``%23`` too); the port defaults to 1883.

    Examples
    --------
    >>> spec = parse_mqtt_url("mqtt://127.0.0.1:1884/beams/#?qos=0")
    >>> spec.host, spec.port, spec.topic, spec.qos
    ('127.0.0.1', 1884, 'beams/#', 0)
    """
    if not url.startswith("mqtt://"):
        raise SourceError(f"{url!r} is not an mqtt:// URL")
    rest = url[len("mqtt://"):]
    hostport, slash, tail = rest.partition("/")
    topic, _, query = tail.partition("?")
    topic = unquote(topic)
    if not slash or not topic:
        raise SourceError(f"{url}: no topic (expected mqtt://HOST:PORT/TOPIC)")
    host, colon, port_text = hostport.rpartition(":")
    if not colon:
        host, port_text = hostport, "1883"
    host = host.strip("[]")
    if not host:
        raise SourceError(f"{url}: no host (expected mqtt://HOST:PORT/TOPIC)")
    try:
        port = int(port_text)
    except ValueError:
        raise SourceError(f"{url}: port must be a number, got {port_text!r}") from None
    opts = {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}
    unknown = set(opts) - {"qos", "client_id", "clean"}
    if unknown:
        raise SourceError(f"{url}: unknown option(s) {', '.join(sorted(unknown))} "
                          "(known: qos, client_id, clean)")
    qos = 1
    if "qos" in opts:
        if opts["qos"] not in ("0", "1"):
            raise SourceError(f"{url}: qos must be 0 or 1, got {opts['qos']!r}")
        qos = int(opts["qos"])
    clean = None
    if "clean" in opts:
        clean = opts["clean"].lower() in ("1", "true", "yes")
    return MqttSpec(host, port, topic, qos, opts.get("client_id") or None, clean)


def session_client_id(state_path: str, topic: str) -> str:
    """A client id that stays the same for the same state file and topic (a persistent session).

    Examples
    --------
    >>> session_client_id("/tmp/a.sqlite", "beams") == session_client_id("/tmp/a.sqlite", "beams")
    True
    """
    digest = hashlib.sha1(f"{state_path}\0{topic}".encode()).hexdigest()[:16]
    return f"beamfilter-{digest}"


_SIMPLE_LABEL = re.compile(r"[^\s',]+")
_T_LIMIT = 2**1000  # integer seconds beyond this may not fit a float: the general parser says so


def _fast_event(text: str, index: int) -> Event | None:
    """The event of a well-formed message without the full checks, or ``None`` to fall back.

    Only messages whose fields already have their canonical types take this path (at 10,000
    messages a second the general parser is a third of the cost); anything else goes through
    :func:`~beamfilter.io.logs.parse_event`, which also words the errors.
    """
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        return None  # parse_event words the error
    if type(data) is not dict:
        return None
    label = data.get("label")
    d = data.get("dir")
    t = data.get("t")
    seq = data.get("seq")
    source = data.get("source")
    if (type(label) is not str or not _SIMPLE_LABEL.fullmatch(label)
            or not (d is None or (type(d) is int and d in (1, -1)))
            or not (t is None or (type(t) is float and math.isfinite(t))
                    or (type(t) is int and -_T_LIMIT < t < _T_LIMIT))
            or not (seq is None or (type(seq) is int and 0 <= seq < SEQ_LIMIT))
            or not (source is None or (type(source) is str and source))):
        return None
    return Event(label, d, None if t is None else float(t), seq, source, index)


class MqttSource(Source):
    """Subscribe to a topic and yield its messages as events.

    Parameters
    ----------
    spec
        Broker, topic and options; see :func:`parse_mqtt_url`.
    client_id
        Overrides ``spec.client_id``. With a client id and ``clean_session=False`` the broker
        keeps a persistent session for it.
    clean_session
        Default: ``False`` when there is a client id, else ``True``.
    name
        Source name for events without one (default: the URL without options).
    keepalive, reconnect_min, reconnect_max
        Seconds.
    """

    def __init__(self, spec: MqttSpec, *, client_id: str | None = None,
                 clean_session: bool | None = None, name: str | None = None,
                 keepalive: int = 30, reconnect_min: int = 1, reconnect_max: int = 30) -> None:
        import paho.mqtt.client as mqtt

        self.spec = spec
        self.name = name or spec.name
        self.finished = False
        cid = client_id or spec.client_id or ""
        clean = clean_session if clean_session is not None else spec.clean_session
        if clean is None:
            clean = not cid
        if not cid and not clean:
            raise SourceError(f"{spec.name}: a persistent session (clean=0) needs a client id")
        self.client_id = cid
        self.clean_session = clean
        self._queue: queue.SimpleQueue[tuple[int, bytes, int, int, str, float]] = (
            queue.SimpleQueue())
        self._generation = 0
        self._lock = threading.Lock()
        self._messages = 0
        self.connects = 0
        self.disconnects = 0
        self.connected = threading.Event()
        self.last_error: str | None = None
        self.client = mqtt.Client(
            mqtt.CallbackAPIVersion.VERSION2, client_id=cid, clean_session=clean,
            protocol=mqtt.MQTTv311, manual_ack=spec.qos > 0)
        self.client.reconnect_delay_set(reconnect_min, reconnect_max)
        self.client.on_connect = self._on_connect
        self.client.on_disconnect = self._on_disconnect
        self.client.on_message = self._on_message
        self.client.on_subscribe = self._on_subscribe
        self.client.connect_async(spec.host, spec.port, keepalive=keepalive)
        self.client.loop_start()

    # paho's network thread ------------------------------------------------------------------

    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason: Any,
                    properties: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            self.last_error = f"connection refused: {reason}"
            return
        with self._lock:
            self._generation += 1
            self.connects += 1
        client.subscribe(self.spec.topic, qos=self.spec.qos)

    def _on_subscribe(self, client: Any, userdata: Any, mid: Any, reason_codes: Any,
                      properties: Any = None) -> None:
        codes = reason_codes if isinstance(reason_codes, list) else [reason_codes]
        if any(getattr(c, "is_failure", False) for c in codes):
            self.last_error = f"subscription to {self.spec.topic!r} refused: {codes[0]}"
            return
        self.connected.set()  # connected *and* subscribed: nothing published now is missed

    def _on_disconnect(self, client: Any, userdata: Any, flags: Any, reason: Any,
                       properties: Any = None) -> None:
        self.connected.clear()
        with self._lock:
            self.disconnects += 1
        self.last_error = f"disconnected: {reason}"

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        self._queue.put((self._generation, message.payload, message.mid, message.qos,
                         message.topic, now()))

    # the consumer's side ----------------------------------------------------------------------

    def poll(self, timeout: float) -> list[Item]:
        try:
            first = self._queue.get(timeout=max(timeout, 0.0))
        except queue.Empty:
            return []
        out: list[Item] = [self._item(first)]
        for _ in range(_BATCH - 1):
            try:
                out.append(self._item(self._queue.get_nowait()))
            except queue.Empty:
                break
        return out

    def _item(self, raw: tuple[int, bytes, int, int, str, float]) -> Item:
        generation, payload, mid, qos, topic, at = raw
        n = self._messages
        self._messages += 1
        token = (generation, mid, qos)
        where = f"message {n} (topic {topic})"
        try:
            return self._read(payload, n, at, where, token)
        except Exception as exc:  # one bad message must never stop a watcher
            # rejected, and so acknowledged: a message that is never acked blocks the queue
            shown = payload[:40].hex(" ")
            return Rejected(self.name, where, shown,
                            f"unreadable ({type(exc).__name__}: {str(exc)[:_SHOWN]})", at,
                            token=token)

    def _read(self, payload: bytes, n: int, at: float, where: str,
              token: tuple[int, int, int]) -> Item:
        try:
            text = payload.decode("utf-8")
        except UnicodeDecodeError as exc:
            shown = payload[:40].hex(" ")
            return Rejected(self.name, where, shown, f"not UTF-8 (byte {exc.start})", at,
                            token=token)
        try:
            event = _fast_event(text, n) or parse_event(text, n, source_name=self.name)
        except ParseError as exc:
            shown = text if len(text) <= _SHOWN else text[: _SHOWN - 1] + "…"
            return Rejected(self.name, where, shown, exc.problem, at, token=token)
        return Received(stamp(event, self.name), at, where, token=token)

    def commit(self, items: Sequence[Item]) -> None:
        """Acknowledge (PUBACK) the QoS 1 messages of ``items``, now durable in the store."""
        current = self._generation
        for item in items:
            token = item.token
            if token is None:
                continue
            generation, mid, qos = token
            if qos > 0 and generation == current:
                self.client.ack(mid, qos)

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()

    def wait_connected(self, timeout: float) -> bool:
        """Block until connected and subscribed (or ``timeout`` seconds)."""
        return self.connected.wait(timeout)

    @property
    def stats(self) -> dict[str, int]:
        return {"messages": self._messages, "connects": self.connects,
                "disconnects": self.disconnects}
