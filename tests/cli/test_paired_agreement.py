"""Every command on one plan with paired beams and one word: they all answer in the same regions.

The plan is ``examples/fig4.geojson`` (docs/environments.md, "Paired beams"): the pair a|b acts as
one directed beam ``a``, so the plan has the paired environment's 3 regions, not the 4 of the
beams as drawn (the thin strip between a and b is no region of its own). The word is what the
beams report for a body that starts at (1, 1), crosses d eastwards, the pair from a to b over the
obstacle, c back westwards under it and d again: a clockwise loop around o1, so its homotopy
class is ``o1^-1`` and its winding number -1, and the body ends where it started.

Before the Plan, ``filter`` answered in the paired regions while ``regions``, ``watch`` and the
report used the beams' own (``r4`` for what ``filter`` called ``r3``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

import beamfilter as bf
from beamfilter.cli import app
from beamfilter.filters.automaton import QuestionFilter

PLAN = bf.examples.plan("fig4")
ENV = str(bf.examples.path("fig4"))
RAW = "d a b c d"
START = "1,1"
#: After each raw observation, where the body is, read off the plan's geometry alone (the points
#: each crossing takes it to), independently of every filter.
WAYPOINTS = [(1, 1), (3.5, 6.5), (9.5, 6.5), (3.5, 1.5), (1, 1)]
runner = CliRunner()


def run(*args: str, input: str | None = None) -> Any:
    res = runner.invoke(app, list(args), input=input)
    assert res.exit_code == 0, (args, res.stdout, res.stderr)
    return res


def truth() -> list[str]:
    """The region of each waypoint, by point location in the plan (the paired environment)."""
    return [PLAN.decomposition.locate(x, y).id for x, y in WAYPOINTS]


def test_the_plan_is_paired_and_its_regions_are_the_paired_ones() -> None:
    assert PLAN.paired and [p.labels for p in PLAN.pairs] == [("a", "b")]
    doc = json.loads(run("regions", ENV, "--json").stdout)
    ids = [r["id"] for r in doc["regions"]]
    assert ids == ["r1", "r2", "r3"] == list(PLAN.region_ids)
    graph = json.loads(run("graph", ENV, "--format", "json").stdout)
    assert [r["id"] for r in graph["regions"]] == ids
    assert sorted({e["observation"] for e in graph["edges"]}) == ["a", "a'", "c", "d"]
    assert run("locate", ENV, "9.5", "4").stdout.strip() == "r3"
    # the word's three intermediate regions are three different regions of the plan
    assert truth() == ["r1", "r2", "r3", "r2", "r1"]


def test_filter_sequences_and_plot_agree(monkeypatch: pytest.MonkeyPatch,
                                          tmp_path: Path) -> None:
    expected = truth()
    # after each observation of the paired word d a c d (the pair completes at raw index 2,
    # and in between the body is in the strip, which is part of the pair's far side)
    paired_truth = [expected[0], expected[1], expected[2], expected[3], expected[4]]
    doc = json.loads(run("filter", ENV, RAW, "--start", START, "--json").stdout)
    assert [s["observation"] for s in doc["steps"]] == ["d", "a", "c", "d"]
    assert [s["possible"] for s in doc["steps"]] == [[r] for r in paired_truth[1:]]
    assert doc["final"] == [expected[-1]] and doc["paired"]["sources"] == [0, 2, 3, 4]

    seqs = json.loads(run("sequences", ENV, RAW, "--start", START, "--list", "5",
                          "--json").stdout)
    assert seqs["sequences"] == [paired_truth] and seqs["count"] == 1
    smooth = json.loads(run("sequences", ENV, RAW, "--start", START, "--smooth",
                            "--json").stdout)
    assert [s["smoothed"] for s in smooth["steps"]] == [[r] for r in paired_truth]
    check = run("sequences", ENV, RAW, "--start", START, "--check", ",".join(paired_truth))
    assert check.stdout.strip() == "possible"

    drawn: dict[str, Any] = {}
    import beamfilter.plotting as plotting

    real_steps, real_env = plotting.plot_steps, plotting.plot_environment

    def steps_spy(d: Any, states: Any, *args: Any, **kwargs: Any) -> Any:
        drawn["steps"] = (tuple(r.id for r in d.regions), states)
        return real_steps(d, states, *args, **kwargs)

    def env_spy(d: Any, *args: Any, **kwargs: Any) -> Any:
        drawn["plan"] = tuple(r.id for r in d.regions)
        return real_env(d, *args, **kwargs)

    monkeypatch.setattr(plotting, "plot_steps", steps_spy)
    monkeypatch.setattr(plotting, "plot_environment", env_spy)
    run("plot", ENV, "-o", str(tmp_path / "steps.png"), "--word", RAW, "--steps",
        "--start", START)
    assert drawn["steps"] == (PLAN.region_ids, [[r] for r in paired_truth])
    run("plot", ENV, "-o", str(tmp_path / "plan.png"), "--highlight", "r3")
    assert drawn["plan"] == PLAN.region_ids
    strip = runner.invoke(app, ["plot", ENV, "-o", str(tmp_path / "x.png"), "--highlight", "r4"])
    assert strip.exit_code == 1 and "r4" in strip.stderr  # no region of a paired plan


def test_homotopy_and_winding_agree() -> None:
    doc = json.loads(run("homotopy", ENV, RAW, "--basepoint", START, "--list", "5",
                         "--json").stdout)
    assert doc["count"] == 1 and doc["classes"] == [["o1^-1"]]  # clockwise around o1
    assert run("homotopy", ENV, RAW, "--basepoint", START, "--check", "o1^-1").stdout.strip() \
        == "possible"
    wind = json.loads(run("winding", ENV, RAW, "--basepoint", START, "--json").stdout)
    assert wind["vectors"] == [{"o1": -1}]
    groups = json.loads(run("homotopy", ENV, RAW, "--json").stdout)
    assert {(g["start"], g["end"]) for g in groups["groups"]} <= {
        (s, t) for s in PLAN.region_ids for t in PLAN.region_ids}
    assert ("r1", "r1") in {(g["start"], g["end"]) for g in groups["groups"]}


def test_bodies_and_reduce_agree() -> None:
    expected = truth()
    doc = json.loads(run("bodies", ENV, RAW, "-n", "1", "--initial", "r1", "--question",
                         "occupied", "--json").stdout)
    assert doc["word"] == ["d", "a", "c", "d"]
    assert doc["answers"] == [[[r]] for r in expected]
    assert doc["final"]["occupancies"] == [{expected[-1]: 1}]
    reduced = json.loads(run("reduce", ENV, "-n", "1", "--initial", "r1", "--question",
                             "occupied", "--format", "json").stdout)
    machine = QuestionFilter.from_json(reduced["filter"])
    assert sorted(machine.alphabet) == ["a", "a'", "c", "d"]
    outputs = machine.run(doc["word"])
    # one output per state, the initial one first
    assert [sorted(tuple(sorted(x)) for x in o) for o in outputs] == [[(r,)] for r in expected]


def test_watch_report_and_emulate_agree(tmp_path: Path) -> None:
    expected = truth()
    log = tmp_path / "door.jsonl"
    log.write_text("".join(json.dumps({"label": x, "seq": i}) + "\n"
                           for i, x in enumerate(RAW.split())))
    watched = json.loads(run("watch", ENV, "--source", f"file:{log}", "--until-idle", "0.5",
                             "--start", START, "--no-view", "--json").stdout)
    assert watched["possible"] == [expected[-1]] and watched["events"] == 4
    assert watched["rejected"] == 0 and watched["gaps"] == []

    out = tmp_path / "report.html"
    res = run("report", ENV, RAW, "--start", START, "-o", str(out))
    payload = _payload(out.read_text(encoding="utf-8"))
    assert payload["summary"]["final"] == [expected[-1]]
    assert payload["regions"] == list(PLAN.region_ids)
    assert [_mask(s["possible"]) for s in payload["steps"]] == [{r} for r in expected]
    assert "paired beams" in res.stderr
    from_log = tmp_path / "from-log.html"
    run("report", ENV, "--log", str(log), "--start", START, "-o", str(from_log))
    assert _payload(from_log.read_text(encoding="utf-8"))["summary"]["final"] == [expected[-1]]

    # a simulated body: its word is what the beams report, its regions the plan's
    for seed in range(5):
        sim = json.loads(run("simulate", ENV, "--steps", "15", "--seed", str(seed),
                             "--json").stdout)
        assert set(sim["regions"]) <= set(PLAN.region_ids)
        assert len(sim["regions"]) == len(sim["word"]) + 1
        res = run("filter", ENV, " ".join(sim["word"]), "--bounce", "--json")
        assert sim["regions"][-1] in json.loads(res.stdout)["final"]

    # a simulated body as the hardware reports it: both beams of the pair
    sent = tmp_path / "emulated.jsonl"
    emu = json.loads(run("emulate", ENV, "--to", f"file:{sent}", "--steps", "25", "--seed", "5",
                         "--rate", "0", "--json").stdout)
    assert set(emu["regions"]) <= set(PLAN.region_ids)
    filtered = json.loads(run("filter", ENV, "--log", str(sent), "--bounce", "--json").stdout)
    assert emu["regions"][-1] in filtered["final"]
    state_file = tmp_path / "emulated.sqlite"
    watched = json.loads(run("watch", ENV, "--source", f"file:{sent}", "--state",
                             str(state_file), "--until-idle", "0.5", "--bounce", "--no-view",
                             "--json").stdout)
    assert watched["possible"] == filtered["final"]
    again = json.loads(run("state", str(state_file), "--json").stdout)
    assert again["possible"] == filtered["final"]


def _payload(html: str) -> dict[str, Any]:
    m = re.search(r'<script type="application/json" id="report-data">(.*?)</script>', html, re.S)
    assert m is not None
    return dict(json.loads(m.group(1).replace("<\\/", "</")))


def _mask(hex_text: str) -> set[str]:
    m = int(hex_text, 16)
    return {f"r{i + 1}" for i in range(m.bit_length()) if m >> i & 1}


def test_bounce_tolerance_never_makes_a_pair_crossing_a_stay(tmp_path: Path) -> None:
    """With --bounce, d may have been a bounce (r1 or r2), but the completed crossing a b needs
    both beams: only r3, in the live commands as in `filter` (they once said r2 r3)."""
    word = "d a b"
    filtered = json.loads(run("filter", ENV, word, "--start", START, "--bounce",
                              "--json").stdout)
    assert [s["possible"] for s in filtered["steps"]] == [["r1", "r2"], ["r3"]]
    log = tmp_path / "bounce.jsonl"
    log.write_text("".join(json.dumps({"label": x}) + "\n" for x in word.split()))
    state_file = tmp_path / "bounce.sqlite"
    watched = json.loads(run("watch", ENV, "--source", f"file:{log}", "--state", str(state_file),
                             "--until-idle", "0.3", "--start", START, "--bounce", "--no-view",
                             "--json").stdout)
    assert watched["possible"] == ["r3"]
    assert json.loads(run("state", str(state_file), "--json").stdout)["possible"] == ["r3"]
    out = tmp_path / "bounce.html"
    run("report", ENV, word, "--start", START, "--bounce", "-o", str(out))
    assert _payload(out.read_text(encoding="utf-8"))["summary"]["final"] == ["r3"]
    from_state = tmp_path / "from-state.html"
    run("report", ENV, "--log", str(state_file), "--start", START, "--bounce", "-o",
        str(from_state))
    assert _payload(from_state.read_text(encoding="utf-8"))["summary"]["final"] == ["r3"]


def test_a_state_file_of_an_earlier_watcher_stays_readable(tmp_path: Path) -> None:
    """Watchers once filtered paired plans over the beams as drawn, storing that environment
    and raw events: `state` still reads such a file, as it was written."""
    from beamfilter.graph.region_graph import region_graph
    from beamfilter.io.sources import open_source
    from beamfilter.live.store import Store
    from beamfilter.live.watcher import Watcher, WatcherSettings

    log = tmp_path / "old.jsonl"
    log.write_text("".join(json.dumps({"label": x}) + "\n" for x in RAW.split()))
    state_file = tmp_path / "old.sqlite"
    store = Store(state_file)
    try:
        raw_graph = region_graph(PLAN.beams_decomposition)
        source = open_source(f"file:{log}", alphabet=PLAN.alphabet)
        watcher = Watcher(raw_graph, source, store, settings=WatcherSettings(("r1",)))
        watcher.run(until_idle=0.3)
        watcher.checkpoint()
        source.close()
    finally:
        store.close()
    doc = json.loads(run("state", str(state_file), "--json").stdout)
    assert doc["events"] == 5 and doc["possible"] == ["r1"]
    # replaying its log from the start needs the labels it was written with
    check = json.loads(run("state", str(state_file), "--check", "--json").stdout)
    assert check["ok"] and check["problems"] == []
