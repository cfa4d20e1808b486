"""The serial path through a real pseudo-terminal pair (os.openpty): the emulator plays the
CPLD on the master side, the watcher opens the slave as a serial port with pyserial."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

from live_helpers import EXAMPLES, example

from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.sources import open_source
from beamfilter.live.emulator import PtyPair, emulate
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher, offline_state
from beamfilter.observation import Observation


def test_pty_serial_with_line_noise(tmp_path: Path) -> None:
    loaded = example("fig3b")
    pair = PtyPair()
    try:
        src = open_source(f"serial:{pair.path}?baud=9600", alphabet=loaded.alphabet)
        watcher = Watcher(loaded.graph, src, Store(tmp_path / "s.sqlite"))
        done: dict = {}

        def cpld() -> None:
            done["res"] = emulate(loaded.decomposition, pair, seed=8, events=400, rate=4000,
                                  garbage=0.25)

        sender = threading.Thread(target=cpld)
        sender.start()
        sender.join(timeout=30)
        watcher.run(until_idle=0.5)
        src.close()
    finally:
        pair.close()
    res = done["res"]
    assert res.garbage_bytes > 0
    snap = watcher.snapshot()
    assert snap.events == 400 and snap.rejected == res.garbage_bytes
    assert snap.possible == RegionFilter(loaded.graph).run(res.word).final.ids
    assert res.final_region in snap.possible
    logged = [Observation(e.label, e.dir == -1) for e in watcher.store.events_after(0)]
    assert tuple(logged) == res.word


def test_emulate_command_on_a_pty(tmp_path: Path) -> None:
    """``beamfilter emulate --to pty`` in its own process, the watcher here."""
    loaded = example("fig1")
    proc = subprocess.Popen(
        [sys.executable, "-c", "from beamfilter.cli import main; main()", "emulate",
         str(EXAMPLES / "fig1.geojson"), "--to", "pty", "--wait", "20", "--events", "150",
         "--seed", "2", "--rate", "1000", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        assert "pty: connect with --source serial:" in line, line
        path = line.split("serial:")[1].strip()
        src = open_source(f"serial:{path}", alphabet=loaded.alphabet)
        watcher = Watcher(loaded.graph, src, Store(tmp_path / "s.sqlite"))
        watcher.run(until_idle=3.0)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    sent = json.loads(out)
    assert proc.returncode == 0 and sent["sent"] == 150
    logged = [e.observation for e in watcher.store.events_after(0)]
    assert logged == sent["word"]
    state = offline_state(loaded.graph, Store(tmp_path / "s.sqlite", readonly=True))
    assert state["events"] == 150 and state["rejected"] == 0
    assert state["possible"] == list(RegionFilter(loaded.graph).run(sent["word"]).final.ids)
    assert sent["regions"][-1] in state["possible"]
    # the master side closing ends the stream: logged, but not counted as bad input
    assert watcher.source.finished
    ends = [r for r in watcher.store.latest_rejected() if "port failed" in r["reason"]]
    assert len(ends) == 1 and ends[0]["count"] == 0
