"""Regression tests of issue 16's holes (and the live traps of issue 15), each reproduced first:
a high seq that poisoned a source, the lock keyed by a path, gaps that left no trace, unbounded
rejected input, tracebacks on unusable state files, and the smaller ones."""

from __future__ import annotations

import json
import os
import sqlite3
import time
from pathlib import Path

import pytest
from live_helpers import EXAMPLES, Batches, Broker, example
from typer.testing import CliRunner

from beamfilter.cli import app
from beamfilter.errors import StateFileError
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.logs import Event, event_from_observation
from beamfilter.io.sources import Received, open_source
from beamfilter.io.sources.mqtt import MqttSource, parse_mqtt_url
from beamfilter.live.emulator import emulate, emulation_path
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher, offline_state
from beamfilter.observation import Observation

runner = CliRunner()
FIG3B = str(EXAMPLES / "fig3b.geojson")


def _run(*args: str, input: str | None = None) -> tuple[int, str, str]:
    res = runner.invoke(app, list(args), input=input)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stdout, res.stderr


_Batches = Batches


def _rx(o: Observation, seq: int, source: str = "emulator") -> Received:
    alphabet = example("fig3b").alphabet
    return Received(event_from_observation(o, alphabet, seq=seq, source=source), time.time(),
                    f"message {seq}")


# hole 1: one high seq poisons a source ---------------------------------------------------------


@pytest.mark.services
def test_one_high_seq_does_not_poison_an_mqtt_source(mosquitto: Broker, tmp_path: Path) -> None:
    loaded = example("fig3b")
    url = mosquitto.url("beams")
    state = tmp_path / "s.sqlite"
    src = MqttSource(parse_mqtt_url(url))
    assert src.wait_connected(10)
    watcher = Watcher(loaded.graph, src, Store(state), reorder=0.3)
    word, regions = emulation_path(loaded.decomposition, seed=21, events=600)
    emulate(loaded.decomposition, url, word=word[:200], rate=0)
    import paho.mqtt.publish as publish

    publish.single("beams", json.dumps({"label": "b", "seq": 1_000_000, "source": "emulator"}),
                   qos=1, hostname="127.0.0.1", port=mosquitto.port)
    emulate(loaded.decomposition, url, word=word[200:], start_seq=200, rate=0)
    deadline = time.monotonic() + 30
    while watcher.events < len(word) and time.monotonic() < deadline:
        watcher.process(src.poll(0.05))
    for _ in range(10):  # the jump's own wait is over: it must stay where it is
        watcher.process(src.poll(0.05), flush=True)
    src.close()
    snap = watcher.snapshot()
    assert snap.events == len(word), snap.latest_rejected[-3:]
    assert snap.possible == RegionFilter(loaded.graph).run(word).final.ids
    assert regions[-1] in snap.possible and snap.consistent
    assert snap.quarantined == 1 and snap.rejected == 0
    watcher.checkpoint()
    watcher.store.close()
    # it survives a restart without harm, and an operator sees it and clears it
    code, out, _ = _run("state", str(state), "--quarantine", "--json")
    assert code == 0
    held = json.loads(out)["quarantine"]
    assert [(q["source"], q["seq"]) for q in held] == [("emulator", 1_000_000)]
    assert "jump" in held[0]["reason"]
    code, out, _ = _run("state", str(state))
    assert code == 0 and "quarantined" in out
    again = Watcher(loaded.graph, _Batches([[_rx(word[0], 600)]]), Store(state), reorder=0.3,
                    append=True)
    again.run()
    assert again.snapshot().events == len(word) + 1
    again.store.close()
    code, _, err = _run("state", str(state), "--clear-quarantine")
    assert code == 0 and "1 quarantined" in err
    code, out, _ = _run("state", str(state), "--quarantine", "--json")
    assert json.loads(out)["quarantine"] == []


def test_a_confirmed_jump_is_a_gap_not_a_quarantine() -> None:
    """A source that really jumps (a broker lost its queue) goes on from where it jumped to,
    once later events confirm it; the missing seqs are a gap."""
    loaded = example("fig3b")
    word, _ = emulation_path(loaded.decomposition, seed=22, events=40)
    first = [_rx(o, k) for k, o in enumerate(word[:20])]
    after = [_rx(o, 50_000 + k) for k, o in enumerate(word[20:])]
    w = Watcher(loaded.graph, _Batches([first, after[:1], after[1:2], after[2:]]), Store(None),
                reorder=0.01)
    w.run()
    snap = w.snapshot()
    assert snap.events == 40 and snap.quarantined == 0
    assert [(g.source, g.first, g.last) for g in snap.gaps] == [
        ("emulator", 20, 49_999)]


# hole 2: the lock is keyed by the file, not its name ---------------------------------------------


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_a_second_writer_through_a_link_is_refused(tmp_path: Path, link: str) -> None:
    path = tmp_path / "s.sqlite"
    first = Store(path)
    other = tmp_path / "other.sqlite"
    (os.symlink if link == "symlink" else os.link)(path, other)
    with pytest.raises(StateFileError, match="in use"):
        Store(other)
    first.close()
    Store(other).close()  # free again once the first writer is gone
    assert not list(tmp_path.glob("*.lock"))


# hole 3: every gap is kept in the state file -------------------------------------------------


def test_gaps_are_persisted_and_shown(tmp_path: Path) -> None:
    loaded = example("fig3b")
    word, _ = emulation_path(loaded.decomposition, seed=23, events=30)
    items = [_rx(o, k) for k, o in enumerate(word) if not 10 <= k < 15]
    state = tmp_path / "s.sqlite"
    w = Watcher(loaded.graph, _Batches([items[:10], items[10:]]), Store(state), reorder=0.01)
    w.run()
    w.store.close()
    _, out, _ = _run("state", str(state), "--json")
    s = json.loads(out)
    assert [(g["source"], g["first"], g["last"]) for g in s["gaps"]] == [("emulator", 10, 14)]
    assert s["gaps"][0]["detected"] > 0 and s["verdict"].endswith(", with 1 gap")
    _, out, _ = _run("state", str(state))
    assert "with 1 gap" in out and "emulator: seq 10 .. 14" in out
    html = tmp_path / "r.html"
    code, _, _ = _run("report", FIG3B, "--log", str(state), "-o", str(html))
    page = html.read_text()
    assert code == 0 and ", with 1 gap</dd>" in page
    assert "<td>emulator</td><td>10</td><td>14</td><td>5</td>" in page


# hole 4: rejected input is bounded -------------------------------------------------------------


def test_a_huge_unknown_label_is_kept_as_a_prefix_and_a_digest(tmp_path: Path) -> None:
    loaded = example("fig3b")
    huge = "x" * (1 << 20)
    items = [Received(Event(huge, seq=k, source="net"), time.time(), f"message {k}")
             for k in range(20)]
    w = Watcher(loaded.graph, _Batches([items]), Store(tmp_path / "s.sqlite"))
    w.run()
    snap = w.snapshot()
    assert snap.rejected == 20
    assert len(json.dumps(snap.to_json())) < 60_000
    rows = w.store.db.execute("SELECT raw, reason FROM rejected").fetchall()
    assert all(len(raw) < 400 and len(reason) < 400 for raw, reason in rows)
    assert "sha256" in rows[0][0] and str(1 << 20) in rows[0][0]
    w.store.close()
    assert (tmp_path / "s.sqlite").stat().st_size < 200_000


def test_a_huge_source_name_is_rejected() -> None:
    loaded = example("fig3b")
    item = _rx(Observation("b"), 0, source="s" * 10_000)
    w = Watcher(loaded.graph, _Batches([[item]]), Store(None))
    w.run()
    snap = w.snapshot()
    assert (snap.events, snap.rejected) == (0, 1)
    assert "source name" in snap.latest_rejected[0].reason
    assert len(snap.latest_rejected[0].source) < 400


# hole 5: unusable state files are one clear line -----------------------------------------------


@pytest.mark.parametrize("where", ["directory", "missing parent", "read-only"])
def test_unusable_state_paths_are_one_clear_line(tmp_path: Path, where: str) -> None:
    log = tmp_path / "log.jsonl"
    log.write_text('{"label": "b"}\n')
    state = {"directory": tmp_path, "missing parent": tmp_path / "no" / "s.sqlite",
             "read-only": Path("/sys/beamfilter-test.sqlite")}[where]
    code, _, err = _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state))
    assert code == 1
    assert len(err.strip().splitlines()) <= 2 and str(state) in " ".join(err.split())


def _damaged(tmp_path: Path) -> Path:
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    word, _ = emulation_path(example("fig3b").decomposition, seed=24, events=3000)
    emulate(example("fig3b").decomposition, f"file:{log}", word=word, rate=0)
    assert _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state))[0] == 0
    data = state.read_bytes()
    at = data.find(b"line 1500")
    assert at > 0 and not (state.parent / "s.sqlite-wal").exists()
    with state.open("r+b") as fh:  # one zeroed page in the middle of the events
        fh.seek(at // 4096 * 4096)
        fh.write(b"\0" * 4096)
    return state


def test_a_zeroed_page_is_a_clear_error_and_can_be_salvaged(tmp_path: Path) -> None:
    state = _damaged(tmp_path)
    log = tmp_path / "log.jsonl"
    for args in (("state", str(state)),
                 ("watch", FIG3B, "--source", f"file:{log}", "--state", str(state)),
                 ("report", FIG3B, "--log", str(state), "-o", str(tmp_path / "r.html"))):
        code, _, err = _run(*args)
        assert code == 1 and "damaged" in err, err
    code, out, _ = _run("state", str(state), "--check", "--json")
    assert code == 1 and json.loads(out)["ok"] is False
    salvaged = tmp_path / "new.sqlite"
    code, _, err = _run("state", str(state), "--salvage", str(salvaged))
    assert code == 0 and "salvaged" in err
    code, out, _ = _run("state", str(salvaged), "--check", "--json")
    assert code == 0 and json.loads(out)["ok"] is True
    code, out, _ = _run("state", str(salvaged), "--json")
    s = json.loads(out)
    assert 0 < s["events"] < 3000
    # what was salvaged is the log, replayed from the start
    store = Store(salvaged, readonly=True)
    logged = [(e.seq, e.observation) for e in store.events_after(0)]
    store.close()
    assert logged == sorted(logged)


def test_check_of_a_good_file(tmp_path: Path) -> None:
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    log.write_text('{"label": "b"}\n')
    assert _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state))[0] == 0
    code, out, _ = _run("state", str(state), "--check")
    assert code == 0 and "ok" in out


# hole 6 and issue 15's traps -------------------------------------------------------------------


def test_dashboard_on_ipv6_loopback(tmp_path: Path) -> None:
    import http.client

    from beamfilter.live.server import Dashboard

    loaded = example("fig3b")
    w = Watcher(loaded.graph, _Batches([]), Store(None))
    dash = Dashboard(w, loaded.decomposition, host="::1", port=0).start()
    try:
        conn = http.client.HTTPConnection("::1", dash.address[1], timeout=5)
        conn.request("GET", "/api/state", headers={"Host": f"[::1]:{dash.address[1]}"})
        assert conn.getresponse().status == 200
        conn.close()
    finally:
        dash.stop()


def test_until_idle_without_ever_connecting_is_an_error(tmp_path: Path) -> None:
    from live_helpers import free_port

    code, _, err = _run("watch", FIG3B, "--source", f"mqtt://127.0.0.1:{free_port()}/b",
                        "--until-idle", "1", "--no-view")
    assert code == 1 and "never connected" in " ".join(err.split())


def test_backoff_is_reset_by_a_connection_and_capped(mosquitto: Broker) -> None:
    src = MqttSource(parse_mqtt_url(mosquitto.url("b")), reconnect_min=1)
    assert src._backoff[1] <= 10  # a short broker restart never costs half a minute
    for _ in range(8):
        src._schedule_retry()
    assert src._delay == src._backoff[1]
    assert src.wait_connected(10)
    assert src._delay == src._backoff[0]
    src.close()


def test_a_restart_on_a_followed_file_resumes_from_its_offset(tmp_path: Path) -> None:
    loaded = example("fig3b")
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    word, _ = emulation_path(loaded.decomposition, seed=25, events=400)
    emulate(loaded.decomposition, f"file:{log}", word=word[:300], rate=0)
    first = Watcher(loaded.graph, open_source(f"file:{log}?follow=1"), Store(state))
    first.run(until_idle=0.3)
    first.store.close()
    old_size = log.stat().st_size
    emulate(loaded.decomposition, f"file:{log}", word=word[300:], start_seq=300, rate=0)
    src = open_source(f"file:{log}?follow=1")
    second = Watcher(loaded.graph, src, Store(state))
    second.run(until_idle=0.3)
    snap = second.snapshot()
    assert snap.events == 400 and snap.duplicates == 0
    assert src.stats["bytes"] == log.stat().st_size - old_size
    assert snap.possible == RegionFilter(loaded.graph).run(word).final.ids
    second.store.close()


def test_a_state_file_refuses_another_source_unless_appending(tmp_path: Path) -> None:
    a, b, state = tmp_path / "a.jsonl", tmp_path / "b.jsonl", tmp_path / "s.sqlite"
    a.write_text('{"label": "b"}\n')
    b.write_text('{"label": "b"}\n')
    assert _run("watch", FIG3B, "--source", f"file:{a}", "--state", str(state))[0] == 0
    assert _run("watch", FIG3B, "--source", f"file:{a}", "--state", str(state))[0] == 0
    code, _, err = _run("watch", FIG3B, "--source", f"file:{b}", "--state", str(state))
    flat = " ".join(err.split())
    assert code == 1 and "--append" in flat and str(a) in flat
    code, out, _ = _run("watch", FIG3B, "--source", f"file:{b}", "--state", str(state),
                        "--append", "--json")
    assert code == 0 and json.loads(out)["events"] == 2
    code, out, _ = _run("state", str(state), "--json")
    assert len(json.loads(out)["sources"]) == 2


def test_following_a_missing_file_says_it_waits(tmp_path: Path) -> None:
    code, _, err = _run("watch", FIG3B, "--source", f"file:{tmp_path / 'later.jsonl'}?follow=1",
                        "--until-idle", "0.5", "--no-view")
    assert code == 0 and "waiting for" in err and "to appear" in err


def test_until_idle_is_honoured_at_the_end_of_a_finite_file() -> None:
    loaded = example("fig3b")
    w = Watcher(loaded.graph, _Batches([[_rx(Observation("b"), 0)]]), Store(None))
    started = time.monotonic()
    w.run(until_idle=0.6)
    assert time.monotonic() - started >= 0.6  # idle means idle, also after the end
    assert w.events == 1


def test_the_demo_leaves_no_side_files(tmp_path: Path) -> None:
    from rich.console import Console

    from beamfilter.cli.live import demo

    demo(Console(record=True, width=120), tmp_path)
    left = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("live-demo"))
    assert left == ["live-demo.sqlite"]


def test_emulate_prints_its_seed_and_takes_it(tmp_path: Path) -> None:
    one, two = tmp_path / "1.jsonl", tmp_path / "2.jsonl"
    code, _, err = _run("emulate", FIG3B, "--to", f"file:{one}", "--rate", "0")
    assert code == 0
    flat = " ".join(err.split())
    seed = flat.split("seed ")[1].split()[0].strip("(),;")
    assert _run("emulate", FIG3B, "--to", f"file:{two}", "--rate", "0", "--seed", seed)[0] == 0
    strip = [[{k: v for k, v in json.loads(line).items() if k != "t"}
              for line in p.read_text().splitlines()] for p in (one, two)]
    assert strip[0] == strip[1] and strip[0]


@pytest.mark.services
def test_emulate_flat_out_keeps_a_window_of_messages_in_flight(
        mosquitto: Broker, monkeypatch: pytest.MonkeyPatch) -> None:
    """``--rate 0`` used to stop after 65,535 messages: paho numbers the messages in flight
    1..65535, and flat out nothing waited for the broker's acknowledgements. With the window
    (shrunk here from 1000 to 50, so that a short stream shows it) no more than that many are
    ever outstanding, and every message arrives once."""
    import paho.mqtt.client as mqtt

    from beamfilter.live import emulator

    monkeypatch.setattr(emulator, "_IN_FLIGHT", 50)
    most = [0]
    publish = mqtt.Client.publish

    def counting(self: mqtt.Client, *args: object, **kwargs: object) -> object:
        most[0] = max(most[0], len(self._out_messages))  # paho's messages not yet acknowledged
        return publish(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(mqtt.Client, "publish", counting)
    loaded = example("fig3b")
    url = mosquitto.url("flood")
    sub = MqttSource(parse_mqtt_url(url))
    assert sub.wait_connected(10)
    n = 3000
    word, _ = emulation_path(loaded.decomposition, seed=26, events=n)
    res = emulate(loaded.decomposition, url, word=word, rate=0, timeout=60)
    seqs: list[int] = []
    deadline = time.monotonic() + 30
    while len(seqs) < n and time.monotonic() < deadline:
        seqs += [i.event.seq for i in sub.poll(0.1) if isinstance(i, Received)]
        sub.commit([])
    sub.close()
    assert res.sent == n and sorted(seqs) == list(range(n))
    assert 0 < most[0] <= 50


def test_offline_state_of_an_unknown_check(tmp_path: Path) -> None:
    """``offline_state`` reports quarantine, gaps and sources even on an old file without them."""
    state = tmp_path / "s.sqlite"
    w = Watcher(example("fig3b").graph, _Batches([[_rx(Observation("b"), 0)]]), Store(state))
    w.run()
    w.store.close()
    db = sqlite3.connect(state)
    for table in ("gaps", "quarantine", "positions"):
        db.execute(f"DROP TABLE IF EXISTS {table}")
    db.commit()
    db.close()
    store = Store(state, readonly=True)
    s = offline_state(example("fig3b").graph, store)
    store.close()
    assert s["gaps"] == [] and s["quarantined"] == 0 and s["events"] == 1


@pytest.mark.services
def test_huge_mqtt_messages_are_bounded_everywhere(mosquitto: Broker, tmp_path: Path) -> None:
    import paho.mqtt.publish as publish

    loaded = example("fig3b")
    src = MqttSource(parse_mqtt_url(mosquitto.url("beams")))
    assert src.wait_connected(10)
    w = Watcher(loaded.graph, src, Store(tmp_path / "s.sqlite"))
    huge = [json.dumps({"label": "x" * (1 << 20), "seq": k}) for k in range(5)]
    publish.multiple([("beams", h, 1, False) for h in huge] + [("beams", '{"label": "b"}', 1,
                                                                 False)],
                     hostname="127.0.0.1", port=mosquitto.port)
    deadline = time.monotonic() + 20
    while w.events + w.rejected < 6 and time.monotonic() < deadline:
        w.process(src.poll(0.1))
    src.close()
    snap = w.snapshot()
    assert (snap.events, snap.rejected) == (1, 5)
    assert "bytes" in snap.latest_rejected[0].reason
    assert len(json.dumps(snap.to_json())) < 60_000
    w.store.close()


@pytest.mark.services
def test_until_idle_fires_while_the_broker_is_down(mosquitto: Broker) -> None:
    import threading

    loaded = example("fig3b")
    src = MqttSource(parse_mqtt_url(mosquitto.url("beams")))
    assert src.wait_connected(10)
    w = Watcher(loaded.graph, src, Store(None), reorder=2.0)
    mosquitto.stop()
    runner_thread = threading.Thread(target=w.run, kwargs={"until_idle": 1.0}, daemon=True)
    runner_thread.start()
    runner_thread.join(timeout=15)
    alive = runner_thread.is_alive()
    w.stop()
    src.close()
    assert not alive, "--until-idle never fired while the broker was down"


def test_the_dashboard_stays_up_until_idle_after_a_finite_file(tmp_path: Path) -> None:
    import http.client
    import subprocess
    import sys

    from live_helpers import free_port

    log = tmp_path / "log.jsonl"
    word, _ = emulation_path(example("fig3b").decomposition, seed=27, events=50)
    emulate(example("fig3b").decomposition, f"file:{log}", word=word, rate=0)
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-c", "from beamfilter.cli import main; main()", "watch", FIG3B,
         "--source", f"file:{log}", "--serve", f"127.0.0.1:{port}", "--until-idle", "3",
         "--no-view"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        seen = None
        deadline = time.monotonic() + 30
        while seen is None and time.monotonic() < deadline and proc.poll() is None:
            try:
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
                conn.request("GET", "/api/state")
                state = json.loads(conn.getresponse().read())
                conn.close()
                if state["events"] == 50 and state["finished"]:
                    seen = state
            except (OSError, ValueError):
                time.sleep(0.05)
        # the whole file is in, and the dashboard still answers; then idle ends the run
        assert seen is not None, proc.stderr.read().decode() if proc.poll() is not None else ""
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_check_finds_a_checkpoint_that_disagrees_with_the_log(tmp_path: Path) -> None:
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    log.write_text('{"label": "b"}\n{"label": "b"}\n')
    assert _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state))[0] == 0
    db = sqlite3.connect(state)
    data = json.loads(db.execute("SELECT state FROM checkpoint").fetchone()[0])
    data["impossible"] = 249  # what two writers on one file left behind
    db.execute("UPDATE checkpoint SET state = ?", (json.dumps(data),))
    db.commit()
    db.close()
    code, out, _ = _run("state", str(state), "--check", "--json")
    got = json.loads(out)
    assert code == 1 and not got["ok"]
    assert any("249 impossible" in p for p in got["problems"])
