"""MQTT through a real Mosquitto broker: the emulator publishes, the watcher subscribes."""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest
from live_helpers import Broker, example

from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.sources import open_source
from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url
from beamfilter.live.emulator import emulate, emulation_path
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher

pytestmark = pytest.mark.services


def _watcher(broker: Broker, state: Path, client_id: str = "watch-1",
             topic: str = "beams") -> Watcher:
    loaded = example("fig3b")
    src = open_source(broker.url(topic), client_id=client_id, clean_session=False)
    assert isinstance(src, MqttSource) and src.wait_connected(10)
    return Watcher(loaded.graph, src, Store(state))


def _run_until(w: Watcher, n: int, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while w.events < n and time.monotonic() < deadline:
        w.process(w.source.poll(0.1))


def test_emulator_to_watcher_through_mosquitto(mosquitto: Broker, tmp_path: Path) -> None:
    loaded = example("fig3b")
    w = _watcher(mosquitto, tmp_path / "s.sqlite")
    res = emulate(loaded.decomposition, mosquitto.url("beams"), seed=3, events=800, rate=0)
    _run_until(w, 800)
    w.source.close()
    snap = w.snapshot()
    assert snap.events == 800 and snap.rejected == 0
    assert snap.possible == RegionFilter(loaded.graph).run(res.word).final.ids
    assert res.final_region in snap.possible
    seqs = [r[0] for r in w.store.db.execute("SELECT seq FROM events ORDER BY id")]
    assert seqs == list(range(800))


def test_malformed_messages_are_counted_with_their_position(mosquitto: Broker,
                                                            tmp_path: Path) -> None:
    w = _watcher(mosquitto, tmp_path / "s.sqlite")
    pub = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
    pub.connect("127.0.0.1", mosquitto.port)
    pub.loop_start()
    payloads = [b'{"label": "b"}', b"\xff\xfe", b"not json", b'{"label": 3}',
                b'{"label": "zz"}', b"[1, 2]", b'{"label": "a", "dir": -1, "seq": 9}']
    for p in payloads:
        pub.publish("beams", p, qos=1).wait_for_publish(5)
    pub.disconnect()
    pub.loop_stop()
    deadline = time.monotonic() + 10
    while w.events + w.rejected < len(payloads) and time.monotonic() < deadline:
        w.process(w.source.poll(0.1))
    w.source.close()
    assert (w.events, w.rejected) == (2, 5)
    where = [r.position for r in w.snapshot().latest_rejected]
    assert where == [f"message {k} (topic beams)" for k in (1, 2, 3, 4, 5)]


def test_a_persistent_session_keeps_what_was_sent_while_away(mosquitto: Broker,
                                                             tmp_path: Path) -> None:
    loaded = example("fig3b")
    state = tmp_path / "s.sqlite"
    first = _watcher(mosquitto, state, client_id="away")
    word, regions = emulation_path(loaded.decomposition, seed=5, events=400)
    emulate(loaded.decomposition, mosquitto.url("beams"), word=word[:200], rate=0)
    _run_until(first, 200)
    first.checkpoint()
    first.source.close()
    first.store.close()
    # published while no watcher is connected: the broker queues it for the session
    res2 = emulate(loaded.decomposition, mosquitto.url("beams"), word=word[200:], rate=0,
                   start_seq=200)
    second = _watcher(mosquitto, state, client_id="away")
    _run_until(second, 400)
    second.source.close()
    assert second.events == 400 and res2.sent == 200
    assert second.snapshot().possible == RegionFilter(loaded.graph).run(word).final.ids
    assert regions[-1] in second.snapshot().possible


def test_watcher_started_before_the_broker_connects_later(tmp_path: Path) -> None:
    from live_helpers import MOSQUITTO

    if MOSQUITTO is None:
        pytest.skip("mosquitto is not installed")
    broker = Broker(tmp_path)
    src = open_source(broker.url("beams"), client_id="early", clean_session=False,
                      reconnect_min=1, reconnect_max=1)
    assert isinstance(src, MqttSource)
    try:
        assert not src.wait_connected(0.5)
        started = threading.Event()

        def later() -> None:
            broker.start()
            started.set()

        threading.Timer(0.3, later).start()
        assert started.wait(10) and src.wait_connected(15)
    finally:
        src.close()
        broker.stop()


def test_an_idle_source_that_is_polled_keeps_its_connection(mosquitto: Broker) -> None:
    # the source has no network thread: its polls must send the keepalive pings, or a broker
    # drops it after 1.5 keepalive periods without a packet (paho logs each ping it sends)
    src = MqttSource(parse_mqtt_url(mosquitto.url("beams")), client_id="idle",
                     clean_session=False, keepalive=1)
    log: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: log.append(record.getMessage())  # type: ignore[method-assign]
    logger = logging.getLogger("test-mqtt-idle")
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    src.client.enable_logger(logger)
    try:
        assert src.wait_connected(10)
        end = time.monotonic() + 3.5
        while time.monotonic() < end:
            assert src.poll(0.1) == []
        assert src.connected.is_set()
        assert (src.connects, src.disconnects) == (1, 0), src.last_error
        assert sum("Sending PINGREQ" in m for m in log) >= 2
        assert sum("Received PINGRESP" in m for m in log) >= 2
    finally:
        src.close()
        logger.removeHandler(handler)


def test_a_poll_while_the_broker_is_down_waits_and_does_not_fail(tmp_path: Path) -> None:
    from live_helpers import MOSQUITTO

    if MOSQUITTO is None:
        pytest.skip("mosquitto is not installed")
    broker = Broker(tmp_path)  # not started: nothing listens on its port
    src = MqttSource(parse_mqtt_url(broker.url("beams")), reconnect_min=1, reconnect_max=1)
    try:
        start = time.monotonic()
        assert src.poll(0.3) == []
        assert 0.25 <= time.monotonic() - start < 2.0
        assert src.last_error is not None and "cannot connect" in src.last_error
        assert not src.connected.is_set()
    finally:
        src.close()
