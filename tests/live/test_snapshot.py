"""The watcher's snapshot keeps its JSON: the dashboard, the MQTT publisher, the report and the
terminal view read it, so its keys, their order and their value types are a wire format.

``data/snapshot_json.json`` was recorded from the watcher of commit 26a942e, whose snapshot was
still a plain dictionary (a ``TypedDict``), on the scenarios below; volatile values (clock times
and rates) are replaced by their type. The test runs the same scenarios on today's code and
compares the JSON text, so the shape is pinned by the old code's output, not by the new code.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from live_helpers import Batches, example

from beamfilter.io.logs import Event
from beamfilter.io.sources import Received, Rejected
from beamfilter.live.answers import LiveAnswers
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher

RECORDED = Path(__file__).parent / "data" / "snapshot_json.json"

#: Keys whose values are wall-clock times or rates; replaced by their type (``"<float>"``).
VOLATILE = {"started", "rate", "received", "detected"}


class _Devices(Batches):
    """A batch source that also reports smart-home devices and a connection status."""

    name = "devices"
    status = "connected"

    def device_snapshot(self) -> list[dict[str, Any]]:
        return [{"name": "door", "availability": "online", "state": "closed",
                 "crossings": 2, "unchanged": 0, "flaps": 0}]


def _rx(label: str, seq: int, dir: int | None = None, t: float | None = None) -> Received:
    return Received(Event(label, dir=dir, seq=seq, source="s", t=t), 100.0 + seq, f"#{seq}")


def _batches() -> list[list[Any]]:
    return [
        [_rx("a", 0, dir=1, t=5.0), _rx("b", 1), Rejected("s", "#x", "\x00\x01", "garbage", 1.0),
         _rx("zz", 2)],
        # seq 3 and 4 never come: a gap once the wait is over (the source finishes)
        [_rx("c", 5), _rx("c", 6), _rx("e", 10**6)],
        [_rx("a", 7, dir=-1), _rx("d", 8, dir=1), _rx("e", 9)],
    ]


def scenario_fresh(folder: Path) -> Watcher:
    """Every part of the snapshot: rejected input, an unknown label, a gap, a quarantined jump,
    impossible events, extras (two bodies) and devices."""
    g = example("fig3b").graph
    w = Watcher(g, _Devices(_batches()), Store(folder / "s.sqlite"), reorder=60.0,
                answers=LiveAnswers(g, bodies=2))
    w.run(poll=0.01)
    return w


def scenario_restarted(folder: Path) -> Watcher:
    """The same state file watched again: the latest events are read back from the store."""
    scenario_fresh(folder).store.close()
    return Watcher(example("fig3b").graph, _Devices([]), Store(folder / "s.sqlite"))


def scenario_plain(folder: Path) -> Watcher:
    """No extras, no devices, nothing stored, no count: the smallest snapshot."""
    w = Watcher(example("fig11").graph, Batches([[_rx("a", 0)]]), Store(None), count=False)
    w.run(poll=0.01)
    return w


SCENARIOS: dict[str, Callable[[Path], Watcher]] = {
    "fresh": scenario_fresh, "restarted": scenario_restarted, "plain": scenario_plain}


def masked(value: Any) -> Any:
    """``value`` with the volatile entries of every object replaced by their type's name."""
    if isinstance(value, dict):
        return {k: f"<{type(v).__name__}>" if k in VOLATILE else masked(v)
                for k, v in value.items()}
    if isinstance(value, list):
        return [masked(v) for v in value]
    return value


def snapshot_text(snap: Any) -> str:
    """The JSON a view receives, masked (``to_json`` when the snapshot is an object)."""
    data = snap.to_json() if hasattr(snap, "to_json") else snap
    return json.dumps(masked(data))


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_snapshot_json_is_the_recorded_one(name: str, tmp_path: Path) -> None:
    recorded = json.loads(RECORDED.read_text())[name]
    watcher = SCENARIOS[name](tmp_path)
    try:
        got = snapshot_text(watcher.snapshot())
    finally:
        watcher.store.close()
    assert list(json.loads(got)) == list(json.loads(recorded))  # the keys, in order
    assert got == recorded


def test_a_snapshot_is_a_frozen_keyword_only_value(tmp_path: Path) -> None:
    import dataclasses

    watcher = scenario_plain(tmp_path)
    snap = watcher.snapshot()
    with pytest.raises(dataclasses.FrozenInstanceError):
        snap.events = 5  # type: ignore[misc]
    with pytest.raises(TypeError):
        snap.source_stats["x"] = 1  # type: ignore[index]
    with pytest.raises(TypeError):
        type(snap)(*dataclasses.astuple(snap))  # keyword-only
    assert snap == watcher.snapshot()  # nothing changed in between: equal values
    assert snap.latest[0].possible == ("r2", "r3") and snap.latest[0].to_json()["possible"] == [
        "r2", "r3"]


def test_a_checkpoint_with_unreadable_impossible_events_is_refused() -> None:
    from beamfilter.live.tracker import Tracker, TrackerError

    tracker = Tracker(example("fig11").graph)
    data = tracker.checkpoint()
    tracker.restore(data)
    with pytest.raises(TrackerError, match="unreadable checkpoint"):
        tracker.restore({**data, "impossible_events": [{"index": 0, "observation": "a"}]})
