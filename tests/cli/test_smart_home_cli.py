"""The ``devices`` command and the smart-home options of ``watch`` and ``emulate`` (no broker)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app

HOME = str(examples.path("home"))
MAPPING = str(examples.path("home-devices.json"))
runner = CliRunner()


def test_devices_json_shows_mapping_subscriptions_and_discovery() -> None:
    res = runner.invoke(app, ["devices", HOME, "--devices", MAPPING, "--publish",
                              "mqtt://127.0.0.1:1883/beamfilter/home", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["regions"] == ["r1", "r2", "r3"]  # the paired plan: the strip is gone
    assert data["pairs"] == {"door": ["door_outer", "door_inner"]}
    assert data["subscribe"] == sorted([
        "zigbee2mqtt/door_outer", "zigbee2mqtt/door_outer/availability",
        "zigbee2mqtt/door_inner", "zigbee2mqtt/door_inner/availability",
        "kitchen/binary_sensor/beam/state", "kitchen/status"])
    assert len(data["discovery"]) == 5
    assert data["state_topic"] == "beamfilter/home/state"


def test_devices_plot(tmp_path: Path) -> None:
    out = tmp_path / "devices.png"
    res = runner.invoke(app, ["devices", HOME, "--devices", MAPPING, "--plot", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_mapping_is_exit_1_naming_the_device(tmp_path: Path) -> None:
    bad = tmp_path / "m.json"
    bad.write_text(json.dumps({"devices": {"x": {"beam": "nope", "esphome": "n"}}}))
    res = runner.invoke(app, ["devices", HOME, "--devices", str(bad)])
    assert res.exit_code == 1
    assert "device 'x'" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["devices", HOME])
    assert res.exit_code == 1 and "no beam has a device" in res.output


def test_devices_need_an_mqtt_source(tmp_path: Path) -> None:
    log = tmp_path / "log.jsonl"
    log.write_text("")
    res = runner.invoke(app, ["watch", HOME, "--source", f"file:{log}", "--devices", MAPPING,
                              "--no-view"])
    assert res.exit_code == 2 and "mqtt" in res.output and "--devices" in res.output


def test_unknown_dialect_is_a_usage_error() -> None:
    res = runner.invoke(app, ["emulate", HOME, "--to", "mqtt://127.0.0.1:1/x", "--dialect",
                              "zwave", "--devices", MAPPING])
    assert res.exit_code == 2 and "zigbee2mqtt" in res.output


def test_terminal_view_lists_devices() -> None:
    from rich.console import Console

    from beamfilter.live.snapshot import Snapshot
    from beamfilter.live.view import render

    snap = Snapshot(
        version=1, possible=("r2",), regions=("r1", "r2"), source="mqtt://x/#", finished=False,
        source_status="connected", sequences="1", sequences_text="1", sequences_digits=1,
        segment_start=0, consistent=True, impossible=0, impossible_events=(), policy="reset",
        events=1, rejected=0, duplicates=0, replayed=0, held=0, gaps=(), gaps_total=0,
        quarantined=0, rate=0.0, started=0.0, source_stats={}, latest=(), latest_rejected=(),
        devices=[{"name": "door_inner", "availability": "offline", "state": "broken",
                  "crossings": 3, "unchanged": 2, "flaps": 1}])
    console = Console(width=120, record=True)
    console.print(render(snap))
    text = console.export_text()
    assert "device door_inner" in text and "offline · broken · 3 crossing(s)" in text


def test_dialects_need_a_rate() -> None:
    res = runner.invoke(app, ["emulate", HOME, "--to", "mqtt://127.0.0.1:1", "--dialect",
                              "esphome", "--devices", MAPPING, "--rate", "0"])
    assert res.exit_code == 2 and "rate" in res.output


def test_the_mapping_shown_in_the_docs_is_the_shipped_one() -> None:
    import re

    page = (Path(__file__).parents[2] / "docs" / "smart-home.md").read_text(encoding="utf-8")
    shown = re.search(r"## 2\. The mapping file.*?```json\n(.*?)```", page, re.S)
    assert shown is not None
    assert json.loads(shown.group(1)) == json.loads(Path(MAPPING).read_text(encoding="utf-8"))
