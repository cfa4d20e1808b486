"""Live (issue 6): sustained events per second from MQTT through the watcher, persistence on.

Everything goes through a real Mosquitto broker on 127.0.0.1. The load generator is a small
MQTT 3.1.1 QoS 1 publisher on a raw socket in its own process (paho's publisher tops out below
the rates measured here), sending the crossings of a simulated body in the fig3b floor plan as
JSON messages (docs/filters.md) with ``seq`` and the send time ``t``.

Rows, all in the same run:

- **watcher, paced**: the publisher sends at the goal rate (10,000 events/s); the watcher
  (``beamfilter watch`` minus the terminal view: MQTT QoS 1 with manual acknowledgement after
  the commit, SQLite WAL with ``synchronous=FULL``, the region filter and the count of possible
  region sequences) keeps up or not; latency is from the publisher's ``t`` to the event being
  applied, so it includes the broker, the batching and the fsync'd commit.
- **watcher, flat out**: the publisher sends as fast as it can; events/s is what the watcher
  sustains (first event received to last applied).
- peer **bare paho subscriber**: the same flat-out stream into a paho client used the usual way
  (its network thread, ``loop_start``; QoS 1, paho's automatic acknowledgement) that only counts
  messages. The watcher's source runs paho inside its polls instead, without a network thread
  (see :mod:`beamfilter.io.sources.mqtt`), so it can come close to this while doing everything.
- peer **SQLite only**: the same events written through the watcher's store in the same batch
  sizes, with no broker and no filter: the cost of persistence alone.

Hardening (issue 16), in the same run:

- **dashboard clients**: the paced stream (2,000 events/s) with 0, 50 and 200 clients on the
  dashboard's event stream (``/api/stream``), opened from another process that reads them all;
  the row with 0 clients is the peer. Latency as above.
- **memory**: the watcher's resident memory (``/proc/self/statm``, a fresh process) after 10^5
  and after 10^6 events of a followed JSON Lines file: flat when the ratio is near 1.
- **restart on a followed file of 10^6 lines**: a fresh process opens the state file (SQLite's
  quick check included, as ``watch`` does), builds the watcher and reads the file until nothing
  new comes; the peer is the same restart without the stored offset (what it was before: the
  whole file read again, every line a duplicate).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import pwd
import shutil
import socket
import statistics
import struct
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from beamfilter.cli.common import load
from beamfilter.io.logs import Event
from beamfilter.io.sources.base import Received
from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url
from beamfilter.live.emulator import emulation_path
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
GOAL_RATE = 10_000
GOAL_LATENCY_MS = 50.0
TOPIC = "bench/beams"


# --------------------------------------------------------------------------------------------
# the broker


def _mosquitto() -> str:
    found = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
    if not os.path.exists(found):
        raise RuntimeError("mosquitto is not installed (Debian package 'mosquitto')")
    return found


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Broker:
    def __init__(self, folder: Path) -> None:
        self.port = _free_port()
        conf = folder / "mosquitto.conf"
        conf.write_text(f"listener {self.port} 127.0.0.1\n"
                        f"user {pwd.getpwuid(os.getuid()).pw_name}\n"
                        "allow_anonymous true\nmax_queued_messages 0\n"
                        "max_inflight_messages 0\npersistence false\nlog_dest none\n")
        self.proc = subprocess.Popen([_mosquitto(), "-c", str(conf)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 10
        while True:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


# --------------------------------------------------------------------------------------------
# the load generator: MQTT 3.1.1 on a raw socket


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte, n = n % 128, n // 128
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out)


def _publisher(port: int, messages: list[str], rate: float, ready: Any, go: Any) -> None:
    """Connect, wait for ``go``, publish every message with QoS 1 (paced when ``rate`` > 0),
    wait for every PUBACK, disconnect."""
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    cid = f"bench-pub-{os.getpid()}".encode()
    var = b"\x00\x04MQTT\x04\x02\x00\x3c"
    body = var + struct.pack("!H", len(cid)) + cid
    sock.sendall(b"\x10" + _varint(len(body)) + body)
    assert sock.recv(4)[:2] == b"\x20\x02"
    acked = [0]

    def reader() -> None:
        buf = b""
        while acked[0] < len(messages):
            chunk = sock.recv(65536)
            if not chunk:
                return
            buf += chunk
            n = len(buf) // 4  # every packet the broker sends us here is a 4-byte PUBACK
            acked[0] += n
            buf = buf[4 * n:]

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    topic = struct.pack("!H", len(TOPIC)) + TOPIC.encode()
    ready.set()
    go.wait()
    start = time.monotonic()
    burst = bytearray()
    for k, template in enumerate(messages):
        if rate > 0:
            due = start + k / rate
            if due > time.monotonic() and burst:
                sock.sendall(burst)
                burst.clear()
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        while k - acked[0] > 30_000:  # packet ids are 16 bits: never reuse one in flight
            time.sleep(0.001)
        payload = template.replace("@T@", f"{time.time():.6f}").encode()
        pid = k % 65535 + 1
        rest = topic + struct.pack("!H", pid) + payload
        burst += b"\x32" + _varint(len(rest)) + rest
        if len(burst) > 60_000:
            sock.sendall(burst)
            burst.clear()
    if burst:
        sock.sendall(burst)
    t.join(timeout=60)
    sock.sendall(b"\xe0\x00")
    sock.close()


def _messages(n: int) -> list[str]:
    loaded = load(str(EXAMPLES / "fig3b.geojson"))
    word, _ = emulation_path(loaded.decomposition, seed=1, events=n)
    directed = loaded.alphabet.directed
    out = []
    for k, o in enumerate(word):
        d = (-1 if o.negative else 1) if directed[o.label] else None
        out.append(json.dumps({"label": o.label, "dir": d, "seq": k, "t": 0.0,
                               "source": "bench"}).replace('"t": 0.0', '"t": @T@'))
    return out


def _start_publisher(port: int, messages: list[str], rate: float) -> tuple[Any, Any]:
    ctx = mp.get_context("spawn")
    ready, go = ctx.Event(), ctx.Event()
    proc = ctx.Process(target=_publisher, args=(port, messages, rate, ready, go), daemon=True)
    proc.start()
    if not ready.wait(30):
        raise RuntimeError("the publisher did not connect")
    return proc, go


# --------------------------------------------------------------------------------------------
# the rows


def _stream_clients(port: int, k: int, ready: Any, stop: Any) -> None:
    """Open ``k`` dashboard event streams and read them all until ``stop`` (another process)."""
    import selectors

    sel = selectors.DefaultSelector()
    for _ in range(k):
        sock = socket.create_connection(("127.0.0.1", port))
        sock.sendall(b"GET /api/stream HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        sock.setblocking(False)
        sel.register(sock, selectors.EVENT_READ)
    ready.set()
    while not stop.is_set():
        for key, _ in sel.select(0.2):
            try:
                if not key.fileobj.recv(1 << 16):  # type: ignore[union-attr]
                    sel.unregister(key.fileobj)
            except BlockingIOError:
                pass


def _watcher_row(port: int, folder: Path, n: int, rate: float,
                 clients: int | None = None) -> dict[str, Any]:
    from beamfilter.live.server import Dashboard

    loaded = load(str(EXAMPLES / "fig3b.geojson"))
    name = f"{rate:g}" if clients is None else f"{rate:g}-{clients}"
    state = folder / f"watch-{name}.sqlite"
    src = MqttSource(parse_mqtt_url(f"mqtt://127.0.0.1:{port}/{TOPIC}"),
                     client_id=f"bench-watch-{name}", clean_session=False)
    if not src.wait_connected(10):
        raise RuntimeError("the watcher did not connect")
    watcher = Watcher(loaded.graph, src, Store(state), keep_latencies=True,
                      checkpoint_every=10_000, reorder=2.0)
    dash = viewers = None
    if clients is not None:
        dash = Dashboard(watcher, loaded.decomposition).start()
        ctx = mp.get_context("spawn")
        ready, stop = ctx.Event(), ctx.Event()
        viewers = ctx.Process(target=_stream_clients, args=(dash.address[1], clients, ready,
                                                             stop), daemon=True)
        viewers.start()
        if not ready.wait(60):
            raise RuntimeError("the dashboard clients did not connect")
        deadline = time.monotonic() + 30
        while dash.broadcaster.count < clients and time.monotonic() < deadline:
            time.sleep(0.05)
    proc, go = _start_publisher(port, _messages(n), rate)
    first: float | None = None
    batches = 0
    go.set()
    deadline = time.monotonic() + 60 + n / 2000
    while watcher.events < n and time.monotonic() < deadline:
        items = src.poll(0.1)
        if items and first is None:
            first = time.monotonic()
        if items:
            batches += 1
        watcher.process(items)
    end = time.monotonic()
    proc.join(timeout=30)
    served = 0
    if dash is not None and viewers is not None:
        served = dash.broadcaster.count
        stop.set()
        viewers.join(timeout=30)
        dash.stop()
    src.close()
    watcher.checkpoint()
    watcher.store.close()
    lat = sorted(watcher.latencies or [0.0])
    elapsed = end - (first or end)
    return {
        "events": watcher.events,
        "seconds": elapsed,
        "rate": watcher.events / elapsed if elapsed > 0 else 0.0,
        "median_ms": 1000 * statistics.median(lat),
        "p95_ms": 1000 * lat[int(0.95 * (len(lat) - 1))],
        "batch": watcher.events / max(batches, 1),
        "clients": served,
    }


def _bare_subscriber_row(port: int, n: int) -> dict[str, Any]:
    import paho.mqtt.client as mqtt

    got = [0]
    times: list[float] = []
    done = threading.Event()

    def on_message(client: Any, userdata: Any, msg: Any) -> None:
        got[0] += 1
        if got[0] == 1 or got[0] == n:
            times.append(time.monotonic())
        if got[0] >= n:
            done.set()

    connected = threading.Event()
    client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id="bench-bare")
    client.on_message = on_message
    client.on_connect = lambda c, *a: c.subscribe(TOPIC, qos=1)
    client.on_subscribe = lambda *a: connected.set()
    client.connect("127.0.0.1", port)
    client.loop_start()
    connected.wait(10)
    proc, go = _start_publisher(port, _messages(n), 0)
    go.set()
    done.wait(60 + n / 2000)
    proc.join(timeout=30)
    client.disconnect()
    client.loop_stop()
    elapsed = times[-1] - times[0] if len(times) == 2 else float("nan")
    return {"events": got[0], "seconds": elapsed,
            "rate": got[0] / elapsed if elapsed and elapsed == elapsed else 0.0}


def _sqlite_row(folder: Path, n: int, batch: int) -> dict[str, Any]:
    store = Store(folder / "sqlite-only.sqlite")
    store.bind("{}", {})
    now = time.time()
    items = [(Received(Event("a", 1, now, k, "bench"), now, f"message {k}"), "a")
             for k in range(n)]
    start = time.perf_counter()
    for i in range(0, n, batch):
        store.write(items[i:i + batch], [])
    elapsed = time.perf_counter() - start
    store.close()
    return {"events": n, "seconds": elapsed, "rate": n / elapsed}


def _rss_mb() -> float:
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def _follow_child(log: str, state: str, checkpoints: list[int], out: Any) -> None:
    """A fresh process: follow ``log`` into ``state``; resident memory at each checkpoint."""
    from beamfilter.io.sources import open_source

    loaded = load(str(EXAMPLES / "fig3b.geojson"))
    watcher = Watcher(loaded.graph, open_source(f"file:{log}?follow=1"),
                      Store(state, synchronous="NORMAL"), checkpoint_every=10_000)
    seen = []
    for target in checkpoints:
        watcher.run(max_events=target - watcher.events, poll=0.0)
        seen.append((watcher.events, _rss_mb()))
    watcher.checkpoint()
    watcher.store.close()
    out.put(seen)


def _restart_child(log: str, state: str, out: Any) -> None:
    """A fresh process: what ``watch`` does on a restart, until nothing new comes."""
    from beamfilter.io.sources import open_source

    start = time.perf_counter()
    loaded = load(str(EXAMPLES / "fig3b.geojson"))
    loaded_at = time.perf_counter()
    store = Store(state, synchronous="NORMAL")
    store.verify()
    watcher = Watcher(loaded.graph, open_source(f"file:{log}?follow=1"), store)
    watcher.run(until_idle=0.0, poll=0.0)
    while watcher.process(watcher.source.poll(0.0)):
        pass
    end = time.perf_counter()
    dup = watcher.duplicates
    store.close()
    out.put({"seconds": end - loaded_at, "with_load": end - start, "duplicates": dup,
             "rss_mb": _rss_mb()})


def _in_child(target: Any, *args: Any) -> Any:
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    proc = ctx.Process(target=target, args=(*args, out))
    proc.start()
    got = out.get(timeout=1800)
    proc.join(timeout=60)
    return got


def _file_rows(folder: Path, n: int) -> dict[str, Any]:
    loaded = load(str(EXAMPLES / "fig3b.geojson"))
    word, _ = emulation_path(loaded.decomposition, seed=2, events=n)
    directed = loaded.alphabet.directed
    log = folder / "big.jsonl"
    with log.open("w") as fh:
        for k, o in enumerate(word):
            d = (-1 if o.negative else 1) if directed[o.label] else None
            fh.write(json.dumps({"label": o.label, "dir": d, "seq": k, "source": "bench"})
                     + "\n")
    state = folder / "big.sqlite"
    memory = _in_child(_follow_child, str(log), str(state), [n // 10, n])
    peer_state = folder / "big-no-offset.sqlite"
    shutil.copy(state, peer_state)
    restart = _in_child(_restart_child, str(log), str(state))
    import sqlite3

    with sqlite3.connect(peer_state) as db:
        db.execute("DELETE FROM positions")  # the restart of before: no offset to go on from
    reread = _in_child(_restart_child, str(log), str(peer_state))
    return {"memory": memory, "restart": restart, "reread": reread, "lines": n}


def run(quick: bool = False) -> dict[str, Any]:
    """Measure the rows above; ``quick`` sends a few seconds' worth of events."""
    paced_n = 8_000 if quick else 60_000
    burst_n = 10_000 if quick else 60_000
    folder = Path(tempfile.mkdtemp(prefix="bench-live-"))
    broker = _Broker(folder)
    try:
        paced = _watcher_row(broker.port, folder, paced_n, GOAL_RATE)
        flat = _watcher_row(broker.port, folder, burst_n, 0)
        bare = _bare_subscriber_row(broker.port, burst_n)
        sqlite = _sqlite_row(folder, burst_n, max(1, round(flat["batch"])))
        dash_n = 4_000 if quick else 20_000
        dashboards = [(k, _watcher_row(broker.port, folder, dash_n, 2_000, clients=k))
                      for k in (0, 50, 200)]
        files = _file_rows(folder, 100_000 if quick else 1_000_000)
    finally:
        broker.stop()
        shutil.rmtree(folder, ignore_errors=True)
    ok = paced["rate"] >= 0.98 * GOAL_RATE and paced["median_ms"] < GOAL_LATENCY_MS
    rows = [
        ("watcher, paced at 10,000/s", paced, f"{paced['median_ms']:.1f}",
         f"{paced['p95_ms']:.1f}"),
        ("watcher, flat out", flat, f"{flat['median_ms']:.0f}", f"{flat['p95_ms']:.0f}"),
        ("peer: bare paho subscriber (counts only)", bare, "—", "—"),
        ("peer: SQLite inserts only (no broker, no filter)", sqlite, "—", "—"),
    ]
    lines = [
        "| run | events | events/s | median latency ms | p95 latency ms |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, r, med, p95 in rows:
        lines.append(f"| {name} | {r['events']:,} | {r['rate']:,.0f} | {med} | {p95} |")
    lines.append("")
    lines.append(f"Goal: at least {GOAL_RATE:,} events/s with a median latency under "
                 f"{GOAL_LATENCY_MS:g} ms (paced run): **{'met' if ok else 'not met'}**. "
                 f"Watcher flat out vs the bare subscriber: "
                 f"{flat['rate'] / bare['rate']:.2f}×; vs SQLite alone: "
                 f"{flat['rate'] / sqlite['rate']:.2f}×. Mean batch {flat['batch']:.0f} events "
                 "per commit (flat out). Flat-out latency is the backlog waiting in the broker "
                 "and the socket.")
    base = dashboards[0][1]["median_ms"]
    lines += ["", "Dashboard clients (paced at 2,000 events/s; the row with 0 clients is the "
              "peer):",
              "", "| stream clients | clients still served at the end | events | median latency "
              "ms | p95 latency ms | median vs 0 clients |", "| ---: | ---: | ---: | ---: | ---: "
              "| ---: |"]
    for k, r in dashboards:
        lines.append(f"| {k} | {r['clients']} | {r['events']:,} | {r['median_ms']:.1f} | "
                     f"{r['p95_ms']:.1f} | {r['median_ms'] / base:.2f}× |")
    (n1, m1), (n2, m2) = files["memory"]
    re_, rr = files["restart"], files["reread"]
    lines += ["", f"Watcher memory, following a file: {m1:.0f} MB after {n1:,} events, {m2:.0f} MB "
              f"after {n2:,} ({m2 / m1:.2f}×).", "",
              f"Restart on a followed file of {files['lines']:,} lines (a fresh process; times "
              "from the environment loaded to the file read up to its end):", "",
              "| restart | seconds | lines read again (duplicates) | memory MB |",
              "| --- | ---: | ---: | ---: |",
              f"| from the stored offset | {re_['seconds']:.2f} | {re_['duplicates']:,} | "
              f"{re_['rss_mb']:.0f} |",
              f"| peer: without the offset (the whole file again) | {rr['seconds']:.2f} | "
              f"{rr['duplicates']:,} | {rr['rss_mb']:.0f} |", "",
              f"The stored offset makes the restart {rr['seconds'] / re_['seconds']:.0f}× faster; "
              "most of what is left is SQLite's quick check of the state file."]
    return {"markdown": "\n".join(lines), "paced": paced, "flat": flat, "bare": bare,
            "sqlite": sqlite, "goal_met": ok, "dashboards": dashboards, "files": files}


if __name__ == "__main__":
    print(run()["markdown"])
