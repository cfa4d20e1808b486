"""Faults with real parts: kill -9 of the watcher mid-stream, a broker restart, garbage on a
serial line. In every case the final state is the offline filter over the whole log, and no
event is lost or counted twice."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from live_helpers import EXAMPLES, Broker, example

from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.sources import open_source
from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url, session_client_id
from beamfilter.io.sources.serial import CharMap
from beamfilter.live.emulator import PtyPair, emulate, emulation_path
from beamfilter.live.store import Store
from beamfilter.live.tracker import Tracker
from beamfilter.live.watcher import Watcher, offline_state
from beamfilter.observation import Observation

FIG3B = str(EXAMPLES / "fig3b.geojson")


def _watch_process(source: str, state: Path, idle: float) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-c", "from beamfilter.cli import main; main()", "watch", FIG3B,
         "--source", source, "--state", str(state), "--until-idle", str(idle), "--no-view",
         "--checkpoint-every", "100"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _logged(state: Path) -> int:
    if not state.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{state}?mode=ro", uri=True, timeout=1) as db:
            return int(db.execute("SELECT COUNT(*) FROM events").fetchone()[0])
    except sqlite3.OperationalError:  # the watcher is creating the file right now
        return 0


def _kill_when(proc: subprocess.Popen[bytes], state: Path, at_least: int,
               timeout: float = 30.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        n = _logged(state)
        if n >= at_least:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
            return n
        if proc.poll() is not None:
            pytest.fail(f"the watcher exited early: {proc.stderr.read().decode()}")
        time.sleep(0.02)
    pytest.fail(f"the watcher logged fewer than {at_least} events in {timeout} s")


def _open_watch_session(url: str, state: Path) -> None:
    """Create the broker session a watcher of ``state`` will use, before the first message is
    published, so that none is missed while the watcher starts."""
    pre = MqttSource(parse_mqtt_url(url), clean_session=False,
                     client_id=session_client_id(str(state.resolve()), "beams"))
    assert pre.wait_connected(10)
    pre.close()


def _check_final(state: Path, word: tuple[Observation, ...], truth: str) -> dict:
    loaded = example("fig3b")
    store = Store(state, readonly=True)
    s = offline_state(loaded.graph, store)
    seqs = [r[0] for r in store.db.execute("SELECT seq FROM events ORDER BY id")]
    logged = tuple(Observation(e.label, e.dir == -1) for e in store.events_after(0))
    store.close()
    assert s["events"] == len(word) and seqs == list(range(len(word)))
    assert logged == word  # nothing lost, nothing twice, in order
    assert s["possible"] == list(RegionFilter(loaded.graph).run(word).final.ids)
    assert truth in s["possible"] and s["consistent"]
    return s


@pytest.mark.services
def test_kill_9_mid_stream_over_mqtt(mosquitto: Broker, tmp_path: Path) -> None:
    loaded = example("fig3b")
    state = tmp_path / "s.sqlite"
    url = mosquitto.url("beams")
    _open_watch_session(url, state)
    word, regions = emulation_path(loaded.decomposition, seed=9, events=3000)
    part = 1000
    first = _watch_process(url, state, idle=30)
    # the first part waits in the session until the watcher is up, however long that takes
    emulate(loaded.decomposition, url, word=word[:part], rate=0)
    killed_at = _kill_when(first, state, 400)
    assert killed_at <= part < len(word)
    # the rest arrives while no watcher runs: the broker queues it with the unacknowledged
    # messages of the first part
    emulate(loaded.decomposition, url, word=word[part:], start_seq=part, rate=0)
    second = _watch_process(url, state, idle=2)
    assert second.wait(timeout=60) == 0, second.stderr.read().decode()
    _check_final(state, word, regions[-1])


def test_kill_9_mid_stream_following_a_file(tmp_path: Path) -> None:
    loaded = example("fig3b")
    state, log = tmp_path / "s.sqlite", tmp_path / "log.jsonl"
    log.touch()
    word, regions = emulation_path(loaded.decomposition, seed=10, events=2500)
    part = 1000
    emulate(loaded.decomposition, f"file:{log}", word=word[:part], rate=0)
    first = _watch_process(f"file:{log}?follow=1", state, idle=30)
    killed_at = _kill_when(first, state, 400)
    assert killed_at <= part < len(word)
    emulate(loaded.decomposition, f"file:{log}", word=word[part:], start_seq=part, rate=0)
    second = _watch_process(f"file:{log}?follow=1", state, idle=1.5)
    assert second.wait(timeout=60) == 0, second.stderr.read().decode()
    s = _check_final(state, word, regions[-1])
    # the second watcher went on from the offset stored with the last logged batch: it read
    # no line twice (the offset is committed with the events it covers, kill -9 or not)
    assert s["duplicates"] == 0


@pytest.mark.services
def test_broker_restart_the_watcher_reconnects_and_catches_up(mosquitto: Broker,
                                                               tmp_path: Path) -> None:
    loaded = example("fig3b")
    url = mosquitto.url("beams")
    src = MqttSource(parse_mqtt_url(url), client_id="restart", clean_session=False,
                     reconnect_min=1, reconnect_max=2)
    assert src.wait_connected(10)
    # after a reconnect the publisher may send new messages before the ones it queued: the
    # watcher puts them back in seq order (docs/filters.md)
    watcher = Watcher(loaded.graph, src, Store(tmp_path / "s.sqlite"), reorder=5.0)
    word, regions = emulation_path(loaded.decomposition, seed=12, events=1500)
    sender = threading.Thread(target=emulate, args=(loaded.decomposition, url),
                              kwargs={"word": word, "rate": 500, "timeout": 60})
    sender.start()
    deadline = time.monotonic() + 30
    while watcher.events < 300 and time.monotonic() < deadline:
        watcher.process(src.poll(0.05))
    assert 300 <= watcher.events < len(word)
    mosquitto.stop()  # SIGTERM: mosquitto saves the session and its queued messages
    assert _disconnected(src, watcher)
    assert str(watcher.snapshot().source_status).startswith("not connected (disconnected")
    time.sleep(0.5)
    mosquitto.start()
    deadline = time.monotonic() + 45
    while watcher.events < len(word) and time.monotonic() < deadline:
        watcher.process(src.poll(0.1))
    sender.join(timeout=60)
    assert watcher.reorderer.gaps == 0 and watcher.reorderer.held == 0
    assert watcher.snapshot().source_status == "connected"
    src.close()
    assert src.connects >= 2 and src.disconnects >= 1
    watcher.checkpoint()
    watcher.store.close()
    _check_final(tmp_path / "s.sqlite", word, regions[-1])


def _disconnected(src: MqttSource, watcher: Watcher, timeout: float = 10.0) -> bool:
    # the source notices a lost connection while it is polled (what a watcher keeps doing)
    deadline = time.monotonic() + timeout
    while src.connected.is_set() and time.monotonic() < deadline:
        watcher.process(src.poll(0.02))
    return not src.connected.is_set()


def test_random_garbage_on_a_serial_line_is_counted_not_fatal(tmp_path: Path) -> None:
    loaded = example("fig3b")
    charmap = CharMap.parse(None, loaded.alphabet)
    known = {ord(c) for c in charmap.characters}
    ignored = set(b"\r\n \t")
    noise = os.urandom(3000)
    word, _ = emulation_path(loaded.decomposition, seed=13, events=200)
    clean = "".join(charmap.encode(o) for o in word).encode()
    pair = PtyPair()
    try:
        src = open_source(f"serial:{pair.path}", alphabet=loaded.alphabet)
        watcher = Watcher(loaded.graph, src, Store(tmp_path / "s.sqlite"))
        pair.write(noise + b"\n" + clean)
        deadline = time.monotonic() + 20
        while src.stats["bytes"] < len(noise) + 1 + len(clean) and time.monotonic() < deadline:
            watcher.process(src.poll(0.1))
        watcher.process(src.decoder.flush(time.time()))
        src.close()
    finally:
        pair.close()
    from_noise = [b for b in noise if b in known]
    snap = watcher.snapshot()
    assert snap.rejected == sum(1 for b in noise if b not in known and b not in ignored)
    assert snap.events == len(from_noise) + len(word)
    logged = [Observation(e.label, e.dir == -1) for e in watcher.store.events_after(0)]
    assert tuple(logged[len(from_noise):]) == word
    # the noise made impossible events; the policy restarted, and the state is still exact
    t = Tracker(loaded.graph)
    for o in logged:
        t.apply(o)
    assert snap.possible == t.state.ids
