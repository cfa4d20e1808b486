"""The live commands: watch, state, emulate, report, and the demo."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from live_helpers import EXAMPLES, example
from rich.console import Console
from typer.testing import CliRunner

from beamfilter.cli import app
from beamfilter.cli.live import demo
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.logs import read_events

runner = CliRunner()
FIG1 = str(EXAMPLES / "fig1.geojson")
FIG3B = str(EXAMPLES / "fig3b.geojson")


def _run(*args: str, input: str | None = None) -> tuple[int, str, str]:
    res = runner.invoke(app, list(args), input=input)
    return res.exit_code, res.stdout, res.stderr


def test_emulate_watch_state_round_trip(tmp_path: Path) -> None:
    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    code, out, _ = _run("emulate", FIG3B, "--to", f"file:{log}", "--events", "120",
                        "--seed", "4", "--rate", "0", "--json")
    assert code == 0
    sent = json.loads(out)
    assert sent["sent"] == 120 and len(sent["regions"]) == 121
    assert [e.seq for e in read_events(log)] == list(range(120))
    code, out, _ = _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state),
                        "--json")
    assert code == 0
    watched = json.loads(out)
    offline = RegionFilter(example("fig3b").graph).run(sent["word"])
    assert watched["possible"] == list(offline.final.ids)
    assert sent["regions"][-1] in watched["possible"]
    code, out, _ = _run("state", str(state), "--json")
    assert code == 0
    persisted = json.loads(out)
    assert {k: persisted[k] for k in ("events", "rejected", "possible", "consistent")} == {
        "events": 120, "rejected": 0, "possible": watched["possible"], "consistent": True}
    # watching the same log again is a no-op
    code, out, _ = _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state),
                        "--json")
    assert json.loads(out)["events"] == 120 and json.loads(out)["duplicates"] == 120
    code, out, _ = _run("state", str(state))
    assert code == 0 and "possible regions" in out


def test_watch_standard_input_and_errors(tmp_path: Path) -> None:
    code, out, _ = _run("watch", FIG1, "--source", "-", "--format", "word", "--json",
                        input="a b\nq\n")
    assert code == 0
    s = json.loads(out)
    assert (s["events"], s["rejected"]) == (2, 1)
    state = tmp_path / "s.sqlite"
    assert _run("watch", FIG1, "--source", "-", "--state", str(state), input="a\n")[0] == 0
    code, _, err = _run("watch", FIG3B, "--source", "-", "--state", str(state), input="a\n")
    assert code == 1 and "another environment" in err
    code, _, err = _run("watch", FIG1, "--source", "nope:x")
    assert code == 1 and "unknown source" in err
    code, _, err = _run("watch", FIG1, "--source", "-", "--policy", "panic")
    assert code == 2
    code, _, err = _run("watch", FIG1, "--source", "-", "--serve", "0.0.0.0:0")
    assert code == 1 and "needs --token" in err
    code, _, err = _run("state", str(tmp_path / "missing.sqlite"))
    assert code == 1 and "does not exist" in err
    code, _, err = _run("watch", FIG1, "--source", "serial:loop://", "--map", "a=b")
    assert code == 1 and "used by both" in err


def test_report_command(tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    code, _, err = _run("report", FIG3B, "a' b e", "-o", str(out), "--basepoint", "1,1")
    assert code == 0 and out.read_text().startswith("<!doctype html>") and "wrote" in err
    log = tmp_path / "log.jsonl"
    log.write_text('{"label": "b"}\n')
    assert _run("report", FIG3B, "--log", str(log), "-o", str(out))[0] == 0
    assert _run("report", FIG3B, "-o", str(out))[0] == 2
    assert _run("report", FIG3B, "zz", "-o", str(out))[0] == 1


def test_demo_needs_no_hardware(tmp_path: Path) -> None:
    console = Console(record=True, width=120)
    demo(console, tmp_path)
    text = console.export_text()
    assert "garbage bytes rejected" in text
    assert (tmp_path / "live-report.html").exists() and (tmp_path / "live-demo.sqlite").exists()
    code, out, _ = _run("state", str(tmp_path / "live-demo.sqlite"), "--json")
    assert code == 0
    s = json.loads(out)
    assert s["events"] == 300 and s["rejected"] > 0 and s["consistent"]


def test_one_absurd_line_is_counted_not_fatal(tmp_path: Path) -> None:
    log, state = tmp_path / "hugeT.jsonl", tmp_path / "s.sqlite"
    log.write_text('{"label":"a","dir":1,"t":1' + "0" * 400 + "}\n")
    code, out, _ = _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state),
                        "--json", "--until-idle", "1")
    assert code == 0 and json.loads(out)["rejected"] == 1
    code, _, err = _run("report", FIG3B, "--log", str(log), "-o", str(tmp_path / "r.html"))
    assert code == 1 and "line 0: 't' must be finite" in err


@pytest.mark.parametrize(("sql", "problem"), [
    ("UPDATE meta SET value = 'not json' WHERE key = 'settings'", "stored settings"),
    ("UPDATE meta SET value = '[1, 2]' WHERE key = 'settings'", "stored settings"),
    ("UPDATE checkpoint SET state = '{oops'", "checkpoint"),
    ("UPDATE checkpoint SET applied = 'x'", "checkpoint"),
    ("UPDATE checkpoint SET state = '{\"possible\": 5}'", "checkpoint"),
    ("UPDATE meta SET value = 'examples/fig1.geojson' WHERE key = 'environment'",
     "stored environment"),
])
def test_a_damaged_state_file_is_an_error_not_a_traceback(tmp_path: Path, sql: str,
                                                          problem: str) -> None:
    import sqlite3

    log, state = tmp_path / "log.jsonl", tmp_path / "s.sqlite"
    log.write_text('{"label": "a", "dir": 1}\n')
    assert _run("watch", FIG3B, "--source", f"file:{log}", "--state", str(state), "--json")[0] == 0
    db = sqlite3.connect(state)
    db.execute(sql)
    db.commit()
    db.close()
    res = runner.invoke(app, ["state", str(state), "--json"])
    assert res.exit_code == 1 and isinstance(res.exception, SystemExit), res.exception
    assert problem in res.stderr
    if "environment" not in problem:  # watch checks the environment by its fingerprint
        res = runner.invoke(app, ["watch", FIG3B, "--source", f"file:{log}", "--state",
                                  str(state), "--json"])
        assert res.exit_code == 1 and isinstance(res.exception, SystemExit), res.exception
        assert problem in res.stderr


def test_debounce_on_a_timeless_file_warns_once(tmp_path: Path) -> None:
    log = tmp_path / "log.jsonl"
    log.write_text('{"label": "a", "dir": 1}\n{"label": "a", "dir": -1}\n')
    code, out, err = _run("watch", FIG3B, "--source", f"file:{log}", "--debounce", "50",
                          "--json")
    assert code == 0 and json.loads(out)["events"] == 2
    assert " ".join(err.split()).count("not debounced") == 1  # rich wraps long lines


def test_serving_off_loopback_without_a_token_is_refused_before_anything_opens(
        tmp_path: Path) -> None:
    state = tmp_path / "s.sqlite"
    code, _, err = _run("watch", FIG3B, "--source", f"file:{tmp_path / 'missing.jsonl'}",
                        "--state", str(state), "--serve", "0.0.0.0:0", "--json")
    assert code == 1 and "needs --token" in " ".join(err.split())
    assert not state.exists() and not (tmp_path / "s.sqlite.lock").exists()
