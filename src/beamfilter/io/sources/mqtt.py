"""An MQTT topic as a live source: one JSON message per crossing (docs/filters.md), via paho-mqtt
2.x.

Delivery. The source subscribes with QoS 1 and, when it is given a ``client_id`` with
``clean_session=False`` (what ``beamfilter watch --state`` does), uses a *persistent session*:
while the watcher is away the broker queues the messages for it, and a message is acknowledged
(PUBACK) only when the consumer calls :meth:`MqttSource.commit` after writing it to its store
(paho's ``manual_ack``). A watcher killed between receiving and storing a message therefore
gets it again after a restart; the store's ``(source, seq)`` key makes the second copy a no-op.
Publishers should put a ``seq`` in every message for that reason (the emulator does); without one
a redelivered message cannot be recognised and is counted again.

The network. The source has no thread of its own: paho's client runs in the thread that polls
(paho's ``loop_read``/``loop_write``/``loop_misc``). With paho's network thread, every message
crossed the GIL between two threads several times (its socket reads and the store's statements
each let the GIL go), and that cost more than the rest of the watcher together: the thread made
the watcher half as fast and gave it seconds of latency on a busy machine. A consequence is that
a source only reads, acknowledges and keeps its connection alive while it is polled, which a
watcher does every tenth of a second.

Reconnection. A lost connection is taken up again by :meth:`MqttSource.poll` with exponential
backoff (from ``reconnect_min`` up to ``reconnect_max`` seconds, 1 and 5 by default: a broker
restart costs at most a few seconds of lag), also when the broker is not up yet when the watcher
starts; every successful connection starts the backoff from its minimum again. After a
reconnect, acknowledgements of messages received on the old connection are dropped (their packet
ids belong to the old connection); the broker sends those messages again.

Bad messages (longer than :data:`MAX_PAYLOAD` bytes, not UTF-8, not JSON, not an event) are
rejected items naming the message number and topic; they are acknowledged too, so the broker
does not send them again.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import select
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, unquote

from beamfilter.errors import ParseError, SourceError
from beamfilter.io.logs import SEQ_LIMIT, Event, parse_event
from beamfilter.io.sources.base import Item, Received, Rejected, Source, now, stamp

__all__ = ["MqttSource", "MqttSpec", "parse_mqtt_url", "session_client_id"]

_SHOWN = 80
_BATCH = 5000  # messages per poll at most: a backlog is taken in bounded bites
#: A message longer than this is rejected unread: an event is a few dozen bytes, and a flood of
#: megabyte messages must cost neither parsing time nor memory.
MAX_PAYLOAD = 64 * 1024


#: Where a password comes from when the URL names a user but no password (a password in a URL
#: shows in ``ps`` and in shell histories).
PASSWORD_ENV = "BEAMFILTER_MQTT_PASSWORD"

_OPTIONS = ("qos", "client_id", "clean", "ca", "insecure")


@dataclass(frozen=True)
class MqttSpec:
    """The parts of ``mqtt[s]://[USER[:PASSWORD]@]HOST[:PORT]/TOPIC?qos=1&client_id=ID&clean=0``.

    ``tls`` is true for ``mqtts://``; ``ca`` is a CA certificate file to trust instead of the
    system's; ``insecure`` skips the check that the broker's certificate names ``host``.
    """

    host: str
    port: int
    topic: str
    qos: int = 1
    client_id: str | None = None
    clean_session: bool | None = None
    username: str | None = None
    password: str | None = field(default=None, repr=False)  # never printed
    tls: bool = False
    ca: str | None = None
    insecure: bool = False

    @property
    def name(self) -> str:
        """The URL without credentials and options: the source name of its events."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{'mqtts' if self.tls else 'mqtt'}://{host}:{self.port}/{self.topic}"

    def configure(self, client: Any) -> None:
        """Give a paho client the credentials and TLS settings of this URL."""
        if self.username is not None:
            client.username_pw_set(self.username, self.password)
        if self.tls:
            import ssl

            try:
                client.tls_set(ca_certs=self.ca, cert_reqs=ssl.CERT_REQUIRED)
            except (OSError, ssl.SSLError) as exc:
                raise SourceError(f"{self.name}: cannot use CA file {self.ca!r} ({exc})") from None
            client.tls_insecure_set(self.insecure)


def parse_mqtt_url(url: str) -> MqttSpec:
    """Read an ``mqtt://`` or ``mqtts://`` (TLS) URL.

    The topic is everything after the first ``/`` (wildcards ``+`` and ``#`` allowed, ``%23``
    too); the port defaults to 1883 (8883 for ``mqtts``). A user with no password in the URL
    takes it from the environment variable ``BEAMFILTER_MQTT_PASSWORD`` when it is set. Error
    messages show the URL without its password.

    Examples
    --------
    >>> spec = parse_mqtt_url("mqtt://127.0.0.1:1884/beams/#?qos=0")
    >>> spec.host, spec.port, spec.topic, spec.qos
    ('127.0.0.1', 1884, 'beams/#', 0)
    >>> spec = parse_mqtt_url("mqtts://door:s3cret@broker.lan/beams?ca=/etc/ca.pem")
    >>> spec.name, spec.username, spec.tls, spec.ca, "s3cret" in repr(spec)
    ('mqtts://broker.lan:8883/beams', 'door', True, '/etc/ca.pem', False)
    """
    scheme, sep, rest = url.partition("://")
    if not sep or scheme not in ("mqtt", "mqtts"):
        raise SourceError(f"{_redacted(url)!r} is not an mqtt:// or mqtts:// URL")
    shown = _redacted(url)
    authority, slash, tail = rest.partition("/")
    topic, _, query = tail.partition("?")
    topic = unquote(topic)
    if not slash or not topic:
        raise SourceError(f"{shown}: no topic (expected {scheme}://HOST:PORT/TOPIC)")
    userinfo, at, hostport = authority.rpartition("@")
    username = password = None
    if at:
        user, colon, secret = userinfo.partition(":")
        username = unquote(user)
        password = unquote(secret) if colon else os.environ.get(PASSWORD_ENV)
        if not username:
            raise SourceError(f"{shown}: no user name before '@'")
    default_port = "8883" if scheme == "mqtts" else "1883"
    if hostport.startswith("["):  # an IPv6 address: [::1] or [::1]:1883
        host, _, after = hostport[1:].partition("]")
        port_text = after[1:] if after.startswith(":") else (after or default_port)
    else:
        host, colon, port_text = hostport.rpartition(":")
        if not colon:
            host, port_text = hostport, default_port
    if not host:
        raise SourceError(f"{shown}: no host (expected {scheme}://HOST:PORT/TOPIC)")
    try:
        port = int(port_text)
    except ValueError:
        raise SourceError(f"{shown}: port must be a number, got {port_text!r}") from None
    opts = {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}
    unknown = set(opts) - set(_OPTIONS)
    if unknown:
        raise SourceError(f"{shown}: unknown option(s) {', '.join(sorted(unknown))} "
                          f"(known: {', '.join(_OPTIONS)})")
    if scheme == "mqtt" and ("ca" in opts or "insecure" in opts):
        raise SourceError(f"{shown}: 'ca' and 'insecure' are TLS options: use mqtts://")
    qos = 1
    if "qos" in opts:
        if opts["qos"] not in ("0", "1"):
            raise SourceError(f"{shown}: qos must be 0 or 1, got {opts['qos']!r}")
        qos = int(opts["qos"])
    clean = None
    if "clean" in opts:
        clean = _flag(opts["clean"])
    return MqttSpec(host, port, topic, qos, opts.get("client_id") or None, clean,
                    username=username, password=password, tls=scheme == "mqtts",
                    ca=opts.get("ca") or None, insecure=_flag(opts.get("insecure", "0")))


def _flag(text: str) -> bool:
    return text.lower() in ("1", "true", "yes")


def _redacted(url: str) -> str:
    """``url`` with the password, if any, replaced by ``***``.

    Examples
    --------
    >>> _redacted("mqtt://door:s3cret@h/t")
    'mqtt://door:***@h/t'
    """
    return re.sub(r"^([a-z]+://[^/@:]*):[^/@]*@", r"\1:***@", url)


def _waiting(sock: Any, writing: list[Any], timeout: float) -> bool:
    """Whether bytes from the broker wait to be read, after waiting up to ``timeout`` seconds.

    TLS decrypts whole records, so bytes may wait inside the TLS socket while the raw socket has
    none; select does not see those (paho's own loop asks ``pending()`` for the same reason).
    """
    pending = getattr(sock, "pending", None)
    if pending is not None and pending() > 0:
        return True
    try:
        return bool(select.select([sock], writing, [], max(timeout, 0.0))[0])
    except (OSError, ValueError):  # closed under us: paho notices it on the next read
        return True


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
    # ASCII text only: anything else (a lone surrogate from a "\\ud800" escape, say) needs checks
    if (type(label) is not str or not label.isascii() or not _SIMPLE_LABEL.fullmatch(label)
            or not (d is None or (type(d) is int and d in (1, -1)))
            or not (t is None or (type(t) is float and math.isfinite(t))
                    or (type(t) is int and -_T_LIMIT < t < _T_LIMIT))
            or not (seq is None or (type(seq) is int and 0 <= seq < SEQ_LIMIT))
            or not (source is None or (type(source) is str and source and source.isascii()))):
        return None
    return Event(label, d, None if t is None else float(t), seq, source, index)


class MqttSource(Source):
    """Subscribe to a topic and yield its messages as events.

    The source is driven by the thread that polls it (see the module docstring): call
    :meth:`poll`, :meth:`commit`, :meth:`wait_connected` and :meth:`close` from one thread.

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
        Source name for events without one (default: the URL without credentials and
        options).
    keepalive, reconnect_min, reconnect_max
        Seconds.
    """

    def __init__(self, spec: MqttSpec, *, client_id: str | None = None,
                 clean_session: bool | None = None, name: str | None = None,
                 keepalive: int = 30, reconnect_min: int = 1, reconnect_max: int = 5) -> None:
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
        self._inbox: list[tuple[int, bytes, int, int, str, float]] = []
        self._generation = 0
        self._messages = 0
        self.connects = 0
        self.disconnects = 0
        #: Set while connected and subscribed (other threads, such as a view, may look).
        self.connected = threading.Event()
        self.last_error: str | None = None
        # at least a tenth of a second between tries: a zero minimum would spin on a dead broker
        low = max(float(reconnect_min), 0.1)
        self._backoff = (low, max(low, float(reconnect_max)))
        self._delay = self._backoff[0]
        self._next_attempt = 0.0  # time.monotonic() of the next connection attempt
        self._refused = False  # the broker said no to the last CONNECT
        self.client = mqtt.Client(
            mqtt.CallbackAPIVersion.VERSION2, client_id=cid, clean_session=clean,
            protocol=mqtt.MQTTv311, manual_ack=spec.qos > 0)
        spec.configure(self.client)
        self.client.on_connect = self._on_connect
        self.client.on_disconnect = self._on_disconnect
        self.client.on_message = self._on_message
        self.client.on_subscribe = self._on_subscribe
        # connect_async only records where to connect; the first try is made here, and polls
        # (or wait_connected) read the broker's answer and make the later tries
        self.client.connect_async(spec.host, spec.port, keepalive=keepalive)
        self._attempt()

    # paho's callbacks (run inside poll) -----------------------------------------------------

    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason: Any,
                    properties: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            self.last_error = f"connection refused: {reason}"  # bad password, not authorised
            self._refused = True
            return
        self._generation += 1
        self.connects += 1
        self._delay = self._backoff[0]
        client.subscribe(self._subscriptions())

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
        self.disconnects += 1
        if not self._refused:  # the refusal says more than the disconnection that follows it
            self.last_error = f"disconnected: {reason}"
        self._schedule_retry()

    def _on_message(self, client: Any, userdata: Any, message: Any) -> None:
        self._inbox.append((self._generation, message.payload, message.mid, message.qos,
                            message.topic, now()))

    # the connection ---------------------------------------------------------------------------

    def _schedule_retry(self) -> None:
        self._next_attempt = time.monotonic() + self._delay
        self._delay = min(2 * self._delay, self._backoff[1])

    def _attempt(self) -> None:
        """Open the connection if it is down and the backoff allows a try now."""
        if self.client.socket() is not None or time.monotonic() < self._next_attempt:
            return
        self._refused = False
        try:
            self.client.reconnect()  # TCP connect and CONNECT; CONNACK comes in a later read
        except (OSError, ValueError) as exc:
            self.last_error = f"cannot connect to {self.spec.host}:{self.spec.port}: {exc}"
            self._schedule_retry()

    def _pump(self, timeout: float) -> None:
        """Wait at most ``timeout`` seconds for the broker, then read every packet already here
        (up to a batch), send what is queued and keep the connection alive."""
        self._attempt()
        sock = self.client.socket()
        if sock is None:  # down, and the next try is later: wait for it (or the timeout)
            wait = min(timeout, self._next_attempt - time.monotonic())
            if wait > 0:
                time.sleep(wait)
            return
        writing = [sock] if self.client.want_write() else []
        readable = _waiting(sock, writing, timeout)
        # loop_read takes one packet per call; select says whether more are waiting
        while readable and len(self._inbox) < _BATCH:
            if self.client.loop_read() != 0 or self.client.socket() is not sock:
                return  # the connection is lost: _on_disconnect scheduled the next try
            readable = _waiting(sock, [], 0.0)
        if self.client.want_write():
            self.client.loop_write()
        self.client.loop_misc()

    # the consumer's side ----------------------------------------------------------------------

    def poll(self, timeout: float) -> list[Item]:
        deadline = time.monotonic() + max(timeout, 0.0)
        self._pump(0.0)
        while not self._inbox:
            left = deadline - time.monotonic()
            if left <= 0:
                return []
            self._pump(left)
        raw, self._inbox = self._inbox[:_BATCH], self._inbox[_BATCH:]
        return self._items(raw)

    # hooks for subclasses (the device source of beamfilter.io.sources.device_mqtt) ------------

    def _subscriptions(self) -> list[tuple[str, int]]:
        """The topic filters to subscribe to, with their QoS."""
        return [(self.spec.topic, self.spec.qos)]

    def _items(self, raw: list[tuple[int, bytes, int, int, str, float]]) -> list[Item]:
        """The items of the messages of one poll (one item per message here)."""
        return [self._item(r) for r in raw]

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
        if len(payload) > MAX_PAYLOAD:
            return Rejected(self.name, where, payload[:40].hex(" "),
                            f"message of {len(payload)} bytes (at most {MAX_PAYLOAD})", at,
                            token=token)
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
        if self.client.want_write():  # what the socket did not take at once
            self.client.loop_write()

    def close(self) -> None:
        if self.client.socket() is not None:
            self.client.disconnect()  # sends DISCONNECT and closes the socket

    def wait_connected(self, timeout: float) -> bool:
        """Connect and subscribe, waiting at most ``timeout`` seconds; return whether it is.

        Messages that arrive meanwhile are kept for the next :meth:`poll`.
        """
        deadline = time.monotonic() + timeout
        while not self.connected.is_set():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self._pump(min(left, 0.05))
        return True

    @property
    def stats(self) -> dict[str, int]:
        return {"messages": self._messages, "connects": self.connects,
                "disconnects": self.disconnects}

    @property
    def status(self) -> str:
        if self.connected.is_set():
            return "connected"
        return f"not connected ({self.last_error or 'connecting'}); retrying"
