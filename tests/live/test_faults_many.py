"""Fault injection at scale (issue 16): twenty ``kill -9`` of the watcher at random points of an
MQTT stream and twenty of a followed file, and five broker restarts (SIGTERM) plus one broker
SIGKILL with persistence on. Nothing the broker delivered is lost, nothing is applied twice, and
every loss is a recorded gap."""

from __future__ import annotations

import random
import threading
import time
from pathlib import Path

import pytest
from live_helpers import Broker, example
from test_faults import _check_final, _kill_when, _logged, _open_watch_session, _watch_process

from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url
from beamfilter.live.emulator import emulate, emulation_path
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher, offline_state

KILLS = 20
RATE = 300  # events per second from the publisher: the kills land all along the stream
EVENTS = 6000


def _kill_points(n: int, seed: int) -> list[int]:
    """Random event counts (KILLS of them) at which a watcher is killed, spread over the stream."""
    return sorted(random.Random(seed).sample(range(50, n - 200), KILLS))


def _kill_repeatedly(source: str, state: Path, points: list[int], n: int) -> None:
    done = 0
    for point in points:
        proc = _watch_process(source, state, idle=60)
        # a few new events per run at least, so that each kill lands in a live stream (unless
        # the stream is nearly over: then it lands while the watcher starts)
        done = _kill_when(proc, state, min(max(point, done + 5), n - 1), timeout=60)


@pytest.mark.slow
@pytest.mark.services
def test_twenty_kills_during_an_mqtt_stream(mosquitto: Broker, tmp_path: Path) -> None:
    loaded = example("fig3b")
    state = tmp_path / "s.sqlite"
    url = mosquitto.url("beams")
    _open_watch_session(url, state)
    word, regions = emulation_path(loaded.decomposition, seed=31, events=EVENTS)
    sender = threading.Thread(target=emulate, args=(loaded.decomposition, url),
                              kwargs={"word": word, "rate": RATE, "timeout": 120})
    sender.start()
    _kill_repeatedly(url, state, _kill_points(len(word), 31), len(word))
    sender.join(timeout=120)
    last = _watch_process(url, state, idle=2)
    assert last.wait(timeout=90) == 0, last.stderr.read().decode()
    _check_final(state, word, regions[-1])


@pytest.mark.slow
def test_twenty_kills_while_following_a_file(tmp_path: Path) -> None:
    loaded = example("fig3b")
    state, log = tmp_path / "s.sqlite", tmp_path / "log.jsonl"
    log.touch()
    word, regions = emulation_path(loaded.decomposition, seed=32, events=EVENTS)
    writer = threading.Thread(target=emulate, args=(loaded.decomposition, f"file:{log}"),
                              kwargs={"word": word, "rate": RATE})
    writer.start()
    _kill_repeatedly(f"file:{log}?follow=1", state, _kill_points(len(word), 32), len(word))
    writer.join(timeout=60)
    last = _watch_process(f"file:{log}?follow=1", state, idle=1.5)
    assert last.wait(timeout=60) == 0, last.stderr.read().decode()
    s = _check_final(state, word, regions[-1])
    assert s["duplicates"] == 0  # every restart went on from its stored offset


@pytest.mark.slow
@pytest.mark.services
def test_five_broker_restarts_and_one_broker_kill(tmp_path: Path) -> None:
    from live_helpers import MOSQUITTO

    if MOSQUITTO is None:
        pytest.skip("mosquitto is not installed")
    loaded = example("fig3b")
    # persistence on, saved at every clean shutdown (and each minute): the SIGKILL then loses
    # for certain what was queued for the watcher since the last restart
    broker = Broker(tmp_path, extra="autosave_interval 60\n").start()
    try:
        url = broker.url("beams")
        src = MqttSource(parse_mqtt_url(url), client_id="faults", clean_session=False)
        assert src.wait_connected(10)
        state = tmp_path / "s.sqlite"
        watcher = Watcher(loaded.graph, src, Store(state), reorder=2.0)
        n, before, lost = 3200, 2800, 100
        word, _ = emulation_path(loaded.decomposition, seed=33, events=n)
        sender = threading.Thread(target=emulate, args=(loaded.decomposition, url),
                                  kwargs={"word": word[:before], "rate": 500, "timeout": 120})
        sender.start()
        deadline = time.monotonic() + 90
        for at in (300, 750, 1200, 1650, 2100):  # five restarts by SIGTERM mid-stream
            while watcher.events < at and time.monotonic() < deadline:
                watcher.process(src.poll(0.05))
            assert watcher.events >= at, f"stuck at {watcher.events} before the restart at {at}"
            broker.stop()
            for _ in range(5):  # the watcher keeps polling while the broker is down
                watcher.process(src.poll(0.05))
            broker.start()
        sender.join(timeout=120)
        assert not sender.is_alive()
        while watcher.events < before and time.monotonic() < deadline:
            watcher.process(src.poll(0.05))
        # the watcher is away for a moment; the broker takes (and acknowledges) 100 more events
        # into its session's queue and dies by SIGKILL before it saves them
        src.close()
        emulate(loaded.decomposition, url, word=word[before:before + lost],
                start_seq=before, rate=0)
        broker.kill()
        broker.start()
        emulate(loaded.decomposition, url, word=word[before + lost:], start_seq=before + lost,
                rate=0)
        quiet = time.monotonic()
        while time.monotonic() - quiet < 4 and time.monotonic() < deadline + 30:
            if watcher.process(src.poll(0.1)):
                quiet = time.monotonic()
        watcher.process([], flush=True)
        src.close()
        watcher.checkpoint()
        watcher.store.close()
    finally:
        broker.stop()
    store = Store(state, readonly=True)
    seqs = [r[0] for r in store.db.execute("SELECT seq FROM events ORDER BY id")]
    gaps = store.gaps()
    ours = offline_state(loaded.graph, store)
    replayed = offline_state(loaded.graph, store, from_start=True)
    store.close()
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)  # in order, none twice
    # the SIGKILL lost the queue (and the broker forgot the acknowledgements since its last
    # save: those events came again, as duplicates); that loss is a recorded gap
    assert [(g.first, g.last) for g in gaps] == [(before, before + lost - 1)]
    missing = [k for g in gaps for k in range(g.first, g.last + 1)]
    # every seq is either logged or inside a recorded gap, never both
    assert sorted(seqs + missing) == list(range(n)), (len(seqs), gaps)
    assert "late" not in ours["rejected_by_reason"]  # nothing delivered was thrown away
    assert ours["possible"] == replayed["possible"]
    assert _logged(state) == len(seqs)
