"""The dashboard's Devices table in a real headless Chromium, fed by devices on Mosquitto."""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path
from typing import Any

import paho.mqtt.client as mqtt
import pytest
from live_helpers import EXAMPLES, Broker

from beamfilter.cli.common import load
from beamfilter.cli.smart_home import open_device_source, prepare
from beamfilter.live.server import Dashboard
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher

pytestmark = pytest.mark.services
expect = pytest.importorskip("playwright.sync_api").expect

TIMEOUT_MS = 15_000
HOME = str(EXAMPLES / "home.geojson")


def test_devices_table_shows_availability_state_and_counts(chromium: Any, mosquitto: Broker,
                                                           tmp_path: Path) -> None:
    home = prepare(load(HOME), EXAMPLES / "home-devices.json")
    assert home is not None
    source = open_device_source(home, mosquitto.url("zigbee2mqtt/#"))
    assert source.wait_connected(10)  # type: ignore[attr-defined]
    watcher = Watcher(home.plan.graph, source, Store(None))
    thread = threading.Thread(target=watcher.run, kwargs={"poll": 0.02}, daemon=True)
    thread.start()
    pub = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv311)
    pub.connect("127.0.0.1", mosquitto.port)
    pub.loop_start()

    def send(topic: str, payload: str) -> None:
        pub.publish(topic, payload, qos=1).wait_for_publish(10)

    try:
        with Dashboard(watcher, home.plan.decomposition, title="home") as dash:
            page = chromium.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(dash.url)
            expect(page.locator("#devices tbody tr")).to_have_count(3, timeout=TIMEOUT_MS)
            send("zigbee2mqtt/door_outer/availability", '{"state": "online"}')
            send("zigbee2mqtt/door_inner/availability", '{"state": "offline"}')
            # shown at once, though no event came (availability alone changes the page)
            inner = page.locator('#devices tr[data-device="door_inner"]')
            expect(inner.locator("td").nth(2)).to_have_text("offline", timeout=TIMEOUT_MS)
            assert page.text_content("#events-count") == "0"
            send("zigbee2mqtt/door_outer", json.dumps({"contact": False, "battery": 97}))
            time.sleep(0.1)
            send("zigbee2mqtt/door_inner", json.dumps({"contact": False, "battery": 97}))
            send("zigbee2mqtt/door_outer", json.dumps({"contact": False, "battery": 96}))
            send("zigbee2mqtt/door_outer", json.dumps({"contact": True}))
            send("zigbee2mqtt/door_inner", json.dumps({"contact": True}))
            expect(page.locator("#events-count")).to_have_text("1", timeout=TIMEOUT_MS)
            outer = page.locator('#devices tr[data-device="door_outer"] td')
            expect(outer.nth(2)).to_have_text("online", timeout=TIMEOUT_MS)
            expect(outer.nth(4)).to_have_text("1", timeout=TIMEOUT_MS)  # crossings
            expect(outer.nth(5)).to_have_text("1", timeout=TIMEOUT_MS)  # the repeated report
            assert inner.get_attribute("class") == "flagged"
            assert page.locator('#devices tr[data-device="kitchen_beam"] td').nth(2) \
                .text_content() == "unknown"
            assert page.text_content("#possible") == "r2"
            shot = os.environ.get("BEAMFILTER_SCREENSHOT")
            if shot:  # to look at the page by eye
                page.set_viewport_size({"width": 1280, "height": 900})
                page.screenshot(path=shot, full_page=True)
            assert errors == []
    finally:
        watcher.stop()
        thread.join(timeout=10)
        pub.disconnect()
        pub.loop_stop()
        source.close()
