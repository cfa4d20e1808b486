"""Play a simulated body as the paper's hardware would (``beamfilter emulate``).

A body path comes from :func:`beamfilter.simulate.simulate` (a closed loop, so its word can be
repeated to any length and stays a valid path). Its crossings are sent, at a chosen rate, to:

=========================  ===================================================================
``serial:URL`` or ``URL``  pyserial ``serial_for_url`` (``loop://``, ``socket://HOST:PORT``,
                           ``/dev/ttyUSB0?baud=9600``): one ASCII character per crossing, as the
                           CPLD sends them (:class:`~beamfilter.io.sources.serial.CharMap`)
``pty``                    a new pseudo-terminal pair; the slave's path is announced and the
                           watcher opens it as ``serial:/dev/pts/N``
``mqtt://HOST:PORT/TOPIC`` one JSON message per crossing (docs/filters.md), QoS 1, with ``seq`` and
                           ``t`` (the send time, so a watcher can measure latency);
                           ``mqtts://`` and ``USER:PASSWORD@`` as for the MQTT source
``file:PATH``              JSON Lines appended to a file, flushed per event
``-``                      JSON Lines on standard output
=========================  ===================================================================

The emulator can also add line noise (random bytes outside the character map) to serial streams,
to show that garbage is counted and survived.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import struct
import sys
import termios
import threading
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from beamfilter.errors import EmulatorError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.io.sources.mqtt import parse_mqtt_url
from beamfilter.io.sources.serial import CharMap, split_serial_url
from beamfilter.observation import Observation, Word
from beamfilter.simulate import simulate
from beamfilter.words import Alphabet

__all__ = ["EmulationResult", "PtyPair", "emulate", "emulation_path"]


@dataclass(frozen=True)
class EmulationResult:
    """What was sent: the word, the true region after each crossing, and counts."""

    word: Word
    regions: tuple[str, ...]
    sent: int
    garbage_bytes: int
    seconds: float

    @property
    def final_region(self) -> str:
        return self.regions[-1]


def emulation_path(d: Decomposition, *, steps: int = 40, seed: int | None = None,
                   events: int | None = None, start: tuple[float, float] | None = None
                   ) -> tuple[Word, tuple[str, ...]]:
    """A body's word and true regions (``regions[k]`` is where it is after ``k`` crossings).

    With ``events``, the word of a closed random loop is repeated (or cut) to exactly that many
    crossings; a loop repeated is still a path, so the truth stays exact.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.plan import Plan
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),))
    >>> word, regions = emulation_path(Plan(env).decomposition, seed=1, events=7)
    >>> len(word), len(regions)
    (7, 8)
    """
    if not d.intervals:
        raise EmulatorError("the environment has no beams: there is nothing to emulate")
    for attempt in range(20):
        s = None if seed is None else seed + attempt
        sim = simulate(d, steps, seed=s, start=start, closed=events is not None)
        if sim.word or events == 0:
            break
    else:
        raise EmulatorError("could not simulate a path that crosses any beam")
    word, regions = tuple(sim.word), tuple(sim.regions)
    if events is None:
        return word, regions
    if not word:
        return (), regions[:1]
    loop = len(word)
    out_word = tuple(word[k % loop] for k in range(events))
    out_regions = (regions[0], *(regions[1 + k % loop] for k in range(events)))
    return out_word, out_regions


class PtyPair:
    """A pseudo-terminal pair: write to :attr:`master`; a watcher opens :attr:`path`.

    The slave side is put in raw mode, so bytes pass unchanged and are not echoed.
    """

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self._attrs = termios.tcgetattr(self.slave)  # before anyone else can open it

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        done = 0
        while done < len(view):
            done += os.write(self.master, view[done:])
        return done

    def wait_for_reader(self, timeout: float, grace: float = 0.2) -> bool:
        """Wait until a reader opens the slave side, seen as it configures the terminal (pyserial
        sets speed and flags on open, then empties the input buffer — so bytes written before
        would be lost); ``False`` if none came within ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if termios.tcgetattr(self.slave) != self._attrs:
                time.sleep(grace)  # let the reader finish opening (its buffer reset comes last)
                return True
            time.sleep(0.02)
        return False

    def drain(self, timeout: float, settle: float = 0.1) -> bool:
        """Wait until the reader has taken every byte written (closing the master side drops
        what is still queued); ``False`` if it did not within ``timeout`` seconds.

        The kernel moves bytes from the master to the slave's input queue asynchronously, so an
        empty queue counts only once it has stayed empty for ``settle`` seconds.
        """
        with contextlib.suppress(termios.error):
            termios.tcdrain(self.master)
        deadline = time.monotonic() + timeout
        empty_since: float | None = None
        while time.monotonic() < deadline:
            pending = struct.unpack("i", fcntl.ioctl(self.slave, termios.FIONREAD,
                                                     b"\0\0\0\0"))[0]
            now = time.monotonic()
            if pending:
                empty_since = None
            elif empty_since is None:
                empty_since = now
            elif now - empty_since >= settle:
                return True
            time.sleep(0.01)
        return False

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:  # already closed
                continue


class _Pacer:
    """Sleep so that event ``k`` goes out at ``start + k / rate`` (0: as fast as possible)."""

    def __init__(self, rate: float, stop: threading.Event | None) -> None:
        self.rate = rate
        self.start = time.monotonic()
        self.stop = stop

    def wait(self, k: int) -> bool:
        if self.stop is not None and self.stop.is_set():
            return False
        if self.rate <= 0:
            return True
        delay = self.start + k / self.rate - time.monotonic()
        if delay > 0:
            if self.stop is not None:
                return not self.stop.wait(delay)
            time.sleep(delay)
        return True


def _json_event(o: Observation, alphabet: Alphabet, seq: int, source: str) -> dict[str, Any]:
    directed = alphabet.directed.get(o.label, False)
    return {"label": o.label, "dir": (-1 if o.negative else 1) if directed else None,
            "seq": seq, "t": time.time(), "source": source}


def emulate(d: Decomposition, to: str | Any, *, steps: int = 40, seed: int | None = None,
            events: int | None = None, rate: float = 20.0, charmap: str | None = None,
            garbage: float = 0.0, source_name: str = "emulator", start_seq: int = 0,
            qos: int = 1, word: Word | None = None, stop: threading.Event | None = None,
            announce: Callable[[str], None] | None = None, timeout: float = 30.0,
            wait: float = 0.0) -> EmulationResult:
    """Send a simulated body's crossings to ``to`` (see the module docstring).

    Parameters
    ----------
    d
        The environment's decomposition.
    to
        A target string, or an open pyserial-like port / :class:`PtyPair` (anything with
        ``write(bytes)``) to write characters to.
    steps, seed, events
        The simulated path (:func:`emulation_path`).
    rate
        Crossings per second (0: as fast as possible).
    charmap
        Serial character map (default ``case``).
    garbage
        Serial only: after each crossing, with this probability, one random byte outside the map.
    source_name, start_seq, qos
        JSON targets: the ``source`` and first ``seq`` put in each message; MQTT QoS.
    word
        Send this word instead of simulating one (``regions`` are then unknown: empty).
    stop
        Set it to stop early.
    announce
        Called with a line worth telling the user (the pty's path).
    wait
        pty: wait up to this many seconds for a reader to open the port before sending.
    timeout
        MQTT: seconds to wait for the broker to take every message.

    Examples
    --------
    >>> import serial
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.plan import Plan
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> port = serial.serial_for_url("loop://", timeout=0.1)
    >>> res = emulate(Plan(env).decomposition, port, seed=2, events=5, rate=0)
    >>> port.read(10).decode() == "".join("A" if o.negative else "a" for o in res.word)
    True
    """
    alphabet = Alphabet.of(d.environment)
    if word is None:
        word, regions = emulation_path(d, steps=steps, seed=seed, events=events)
    else:
        regions = ()
    rng = np.random.default_rng(seed)
    started = time.monotonic()
    if not isinstance(to, str):
        sent, noise = _send_chars(to, word, CharMap.parse(charmap, alphabet), rate, garbage,
                                  rng, stop)
    elif to == "pty":
        pair = PtyPair()
        try:
            if announce is not None:
                announce(pair.path)
            if wait > 0:
                pair.wait_for_reader(wait)
            sent, noise = _send_chars(pair, word, CharMap.parse(charmap, alphabet), rate,
                                      garbage, rng, stop)
            pair.drain(timeout)
        finally:
            pair.close()
    elif to.startswith(("mqtt://", "mqtts://")):
        sent, noise = _send_mqtt(to, word, alphabet, rate, source_name, start_seq, qos, stop,
                                 timeout), 0
    elif to.startswith("file:") or to == "-":
        sent, noise = _send_jsonl(to, word, alphabet, rate, source_name, start_seq, stop), 0
    else:
        import serial

        url = to[len("serial:"):] if to.startswith("serial:") else to
        base, options = split_serial_url(url)
        try:
            port = serial.serial_for_url(base, **options)
        except (serial.SerialException, ValueError) as exc:
            raise EmulatorError(f"cannot open serial port {base!r}: {exc}") from exc
        try:
            sent, noise = _send_chars(port, word, CharMap.parse(charmap, alphabet), rate,
                                      garbage, rng, stop)
            port.flush()
        finally:
            port.close()
    return EmulationResult(word, regions, sent, noise, time.monotonic() - started)


def _send_chars(port: Any, word: Word, charmap: CharMap, rate: float, garbage: float,
                rng: np.random.Generator, stop: threading.Event | None) -> tuple[int, int]:
    known = charmap.characters | {" ", "\t", "\r", "\n"}
    noise_bytes = [b for b in range(256) if chr(b) not in known]
    pacer = _Pacer(rate, stop)
    sent = noise = 0
    burst = bytearray()
    for k, o in enumerate(word):
        if not pacer.wait(k):
            break
        burst += charmap.encode(o).encode("ascii")
        if garbage > 0 and rng.random() < garbage:
            burst.append(int(rng.choice(noise_bytes)))
            noise += 1
        sent += 1
        if rate > 0 or len(burst) >= 4096:
            port.write(bytes(burst))
            burst.clear()
    if burst:
        port.write(bytes(burst))
    return sent, noise


def _send_jsonl(to: str, word: Word, alphabet: Alphabet, rate: float, source: str,
                start_seq: int, stop: threading.Event | None) -> int:
    pacer = _Pacer(rate, stop)
    sent = 0
    out: TextIO
    if to == "-":
        out = sys.stdout
    else:
        path = Path(to[len("file:"):].partition("?")[0])
        out = path.open("a", encoding="utf-8")
    try:
        for k, o in enumerate(word):
            if not pacer.wait(k):
                break
            out.write(json.dumps(_json_event(o, alphabet, start_seq + k, source)) + "\n")
            out.flush()
            sent += 1
    finally:
        if out is not sys.stdout:
            out.close()
    return sent


_IN_FLIGHT = 1000  # messages sent and not yet taken by the broker, at most


def _below(done: list[int], limit: int) -> Callable[[], bool]:
    """Whether more than ``limit`` messages are taken (a predicate for ``wait_for``)."""
    return lambda: done[0] > limit


def _send_mqtt(to: str, word: Word, alphabet: Alphabet, rate: float, source: str,
               start_seq: int, qos: int, stop: threading.Event | None, timeout: float) -> int:
    import paho.mqtt.client as mqtt

    spec = parse_mqtt_url(to)
    if any(c in spec.topic for c in "+#"):
        raise EmulatorError(f"{spec.name}: cannot publish to a wildcard topic")
    client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv311)
    spec.configure(client)
    client.max_inflight_messages_set(1000)
    client.max_queued_messages_set(0)
    connected = threading.Event()
    acked = threading.Condition()
    done = [0]

    def on_publish(*args: Any) -> None:
        # one call per message once the broker has it (also for messages that were queued
        # while the connection was down and sent after paho reconnected)
        with acked:
            done[0] += 1
            acked.notify_all()

    refused: list[str] = []

    def on_connect(client: Any, userdata: Any, flags: Any, reason: Any,
                   properties: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            refused.append(str(reason))  # bad user name or password, not authorised
        connected.set()

    client.on_connect = on_connect
    client.on_publish = on_publish
    client.reconnect_delay_set(1, 2)  # a broker restart costs a second or two, not minutes
    client.connect_async(spec.host, spec.port, keepalive=30)
    client.loop_start()
    try:
        if not connected.wait(timeout):
            raise EmulatorError(f"{spec.name}: no connection to the broker within {timeout:g} s")
        if refused:
            raise EmulatorError(f"{spec.name}: the broker refused the connection ({refused[0]})")
        pacer = _Pacer(rate, stop)
        sent = 0
        for k, o in enumerate(word):
            if not pacer.wait(k):
                break
            if sent - done[0] >= _IN_FLIGHT:
                # paho numbers messages 1..65535: past that many unacknowledged ones the ids
                # clash and messages are lost; a window keeps them well below
                with acked:
                    if not acked.wait_for(_below(done, sent - _IN_FLIGHT), timeout):
                        raise EmulatorError(f"{spec.name}: the broker took {done[0]} of {sent} "
                                            f"messages within {timeout:g} s")
            payload = json.dumps(_json_event(o, alphabet, start_seq + k, source))
            client.publish(spec.topic, payload, qos=qos)
            sent += 1
        if qos > 0:
            with acked:
                if not acked.wait_for(lambda: done[0] >= sent, timeout):
                    raise EmulatorError(f"{spec.name}: the broker took {done[0]} of {sent} "
                                        f"messages within {timeout:g} s")
        return sent
    finally:
        client.disconnect()
        client.loop_stop()
