"""CLI: filter, sequences, landmarks and the plot hooks — outputs, JSON shapes, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app
from beamfilter.io.geojson import dump_environment, load_environment
from beamfilter.plan import Plan
from beamfilter.words import format_word

FIG3B = str(examples.path("fig3b"))
FIG7 = str(examples.path("fig7"))
runner = CliRunner()


def run(*args: str, input: str | None = None):  # type: ignore[no-untyped-def]
    return runner.invoke(app, list(args), input=input)


def test_filter_table_and_json() -> None:
    from beamfilter.filters import RegionFilter

    expected = RegionFilter(examples.plan("fig3b").graph).run("a b c")
    res = run("filter", FIG3B, "a b c")
    assert res.exit_code == 0, res.stderr
    assert all(" ".join(s.ids) in res.stdout for s in expected.states)
    doc = json.loads(run("filter", FIG3B, "a b c", "--json").stdout)
    assert set(doc) >= {"steps", "final", "consistent", "failed_at"}
    assert [s["observation"] for s in doc["steps"]] == ["a", "b", "c"]
    assert [s["possible"] for s in doc["steps"]] == [list(s.ids) for s in expected.states[1:]]
    assert doc["final"] == list(expected.final.ids) and doc["consistent"]
    assert doc["failed_at"] is None


def test_filter_inconsistent_word_exits_3_with_index() -> None:
    res = run("filter", FIG7, "a a", "--json")
    assert res.exit_code == 3
    doc = json.loads(res.stdout)
    assert doc["consistent"] is False and doc["failed_at"] == 1 and doc["final"] == []
    assert doc["last_state"]["possible"] == ["r2", "r4"]
    # people count from 1: the second observation (JSON index 1) is "observation 2", and the
    # table shows it in the row of step 2
    assert "observation 2 (a)" in res.stderr and "impossible" in res.stderr
    table = run("filter", FIG7, "a a")
    assert table.exit_code == 3
    rows = [line.split() for line in table.stdout.splitlines() if "impossible" in line]
    assert rows and rows[0][1:4] == ["2", "│", "a"], table.stdout
    assert "observation 2 (a)" in table.stderr


def test_filter_and_sequences_name_the_same_impossible_observation() -> None:
    from beamfilter.filters import RegionFilter

    last = RegionFilter(examples.plan("fig7").graph).run("a a").last_state
    expected = f"impossible: observation 2 (a) is impossible from every possible region {last}"
    for cmd in (["filter", FIG7, "a a"], ["sequences", FIG7, "a a", "--count"]):
        res = run(*cmd)
        assert res.exit_code == 3
        assert " ".join(res.stderr.split()) == expected, cmd


def test_filter_initial_start_and_errors() -> None:
    from beamfilter.filters import RegionFilter

    g = examples.plan("fig3b").graph
    doc = json.loads(run("filter", FIG3B, "a", "--initial", "r4,r6", "--json").stdout)
    expected = RegionFilter(g, ["r4", "r6"]).run("a").final.ids
    assert doc["initial"] == ["r4", "r6"] and doc["final"] == list(expected)
    d = g.decomposition
    x, y = d.region("r4").sample
    doc = json.loads(run("filter", FIG3B, "a", "--start", f"{x},{y}", "--json").stdout)
    assert doc["initial"] == ["r4"]
    assert doc["final"] == list(RegionFilter(g, ["r4"]).run("a").final.ids)
    both = run("filter", FIG3B, "a", "--initial", "r1", "--start", f"{x},{y}")
    assert both.exit_code == 2
    # a region the plan lacks is bad input, as in `plot --highlight` and `bodies --initial`
    bad_region = run("filter", FIG3B, "a", "--initial", "r99")
    assert bad_region.exit_code == 1 and "r99" in bad_region.stderr
    bad_label = run("filter", FIG3B, "a q")
    assert bad_label.exit_code == 1 and "position 2" in bad_label.stderr and "'q'" in (
        bad_label.stderr)
    nothing = run("filter", FIG3B)
    assert nothing.exit_code == 2


def test_filter_reads_logs_and_stdin(tmp_path: Path) -> None:
    by_csv = json.loads(run("filter", FIG3B, "--log", str(examples.path("fig3b_log.csv")),
                            "--json").stdout)
    rows = (examples.path("fig3b_log.csv")).read_text().splitlines()[1:]
    truth = [r.split(",")[-1] for r in rows]
    assert len(by_csv["steps"]) == len(truth)
    assert all(t in s["possible"] for t, s in zip(truth, by_csv["steps"], strict=True))
    text = " ".join(s["observation"] for s in by_csv["steps"])
    piped = json.loads(run("filter", FIG3B, "-", "--json", input=text).stdout)
    assert piped["steps"] == by_csv["steps"]
    log = tmp_path / "events.jsonl"
    log.write_text('{"label": "a", "dir": 1}\n{"label": "b", "dir": 5}\n')
    res = run("filter", FIG3B, "--log", str(log))
    assert res.exit_code == 1 and "position 2" in res.stderr  # the second line, counted from 1
    from_stdin = run("filter", FIG3B, "--log", "-", "--format", "jsonl", "--json",
                     input='{"label": "a", "dir": 1}\n')
    assert json.loads(from_stdin.stdout)["steps"][0]["observation"] == "a"


def _paired_environment(tmp_path: Path) -> Path:
    """A box cut by the two close beams x and y, declared as a pair (paper's Fig. 4)."""
    env = tmp_path / "paired.geojson"
    feats = [
        {"type": "Feature", "id": "box", "properties": {"kind": "boundary"},
         "geometry": {"type": "Polygon",
                      "coordinates": [[[0, 0], [10, 0], [10, 6], [0, 6], [0, 0]]]}},
        {"type": "Feature", "id": "x", "properties": {"kind": "beam", "pair": "y"},
         "geometry": {"type": "LineString", "coordinates": [[4.9, 0], [4.9, 6]]}},
        {"type": "Feature", "id": "y", "properties": {"kind": "beam"},
         "geometry": {"type": "LineString", "coordinates": [[5.1, 0], [5.1, 6]]}},
    ]
    env.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return env


def test_filter_on_paired_beams_reports_the_pairing(tmp_path: Path) -> None:
    env = _paired_environment(tmp_path)
    res = run("filter", str(env), "x y y x", "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert [s["observation"] for s in doc["steps"]] == ["x", "x'"]
    assert doc["paired"]["sources"] == [1, 3] and "paired beams" in res.stderr
    half = run("filter", str(env), "x x")
    assert half.exit_code == 1 and "half crossing" in half.stderr
    tolerated = run("filter", str(env), "x x", "--bounce", "--json")
    assert tolerated.exit_code == 0 and json.loads(tolerated.stdout)["steps"] == []


def test_impossible_paired_words_name_the_raw_index(tmp_path: Path) -> None:
    env = _paired_environment(tmp_path)

    # x y then x y again: two positive crossings of the one virtual beam in a row
    raw = Plan.load(env).query("x y x y").raw_index(1)  # where the 2nd pair completes
    for cmd in (["filter", str(env), "x y x y"], ["sequences", str(env), "x y x y", "--count"]):
        res = run(*cmd)
        assert res.exit_code == 3, cmd
        said = " ".join(res.stderr.split())
        assert f"observation 2 (observation {raw + 1} of the raw word) (x) is impossible" in (
            said), cmd


def test_sequences_count_check_list_sample_smooth() -> None:
    from beamfilter.filters import PossibleSequences

    h = PossibleSequences(examples.plan("fig3b").graph, "a b c b")
    everything = [" ".join(x) for x in h.enumerate()]
    assert everything == ["r4 r5 r2 r3 r5", "r4 r5 r3 r2 r5"]  # read off the paper's Fig. 3b
    assert run("sequences", FIG3B, "a b c b", "--count").stdout.strip() == "2"
    doc = json.loads(run("sequences", FIG3B, "a b c b", "--count", "--json").stdout)
    assert doc == {"consistent": True, "count": 2, "digits": 1}
    ok = run("sequences", FIG3B, "a b c b", "--check", "r4,r5,r2,r3,r5")
    assert ok.exit_code == 0 and ok.stdout.strip() == "possible"
    bad = run("sequences", FIG3B, "a b c b", "--check", "r4,r5,r3,r3,r5")
    # step and observation counted alike, from 1 (the third observation, c, breaks it)
    assert bad.exit_code == 3
    assert bad.stdout.startswith("impossible: step 3: observation 3 (c) cannot take r3 to r3")
    jbad = json.loads(run("sequences", FIG3B, "a b c b", "--check", "r4,r5,r3,r3,r5",
                          "--json").stdout)
    assert jbad["possible"] is False and jbad["first_break"] == 3
    start = run("sequences", FIG3B, "a b c b", "--initial", "r4", "--check", "r1,r5,r2,r3,r5")
    assert start.exit_code == 3 and start.stdout.startswith("impossible: start: r1 is not")
    wrong_len = run("sequences", FIG3B, "a b", "--check", "r1,r2")
    assert wrong_len.exit_code == 2
    listed = run("sequences", FIG3B, "a b c b", "--list", "5").stdout.splitlines()
    assert listed == everything
    jl = json.loads(run("sequences", FIG3B, "a b c b", "--list", "1", "--json").stdout)
    assert jl["count"] == 2 and jl["truncated"] and len(jl["sequences"]) == 1
    s1 = run("sequences", FIG3B, "a b c b", "--sample", "3", "--seed", "4").stdout
    assert s1 == run("sequences", FIG3B, "a b c b", "--sample", "3", "--seed", "4").stdout
    assert set(s1.splitlines()) <= set(listed)
    sm = json.loads(run("sequences", FIG3B, "a b c b", "--smooth", "--json").stdout)
    assert [s["smoothed"] for s in sm["steps"]] == [list(x.ids) for x in h.smooth()]
    assert [s["filtered"] for s in sm["steps"]] == [list(x.ids) for x in h.forward]


def test_sequences_usage_and_inconsistency() -> None:
    assert run("sequences", FIG3B, "a").exit_code == 2
    assert run("sequences", FIG3B, "a", "--count", "--smooth").exit_code == 2
    res = run("sequences", FIG7, "a a", "--count")
    assert res.exit_code == 3 and res.stdout.strip() == "0"
    doc = json.loads(run("sequences", FIG7, "a a", "--list", "3", "--json").stdout)
    assert doc["consistent"] is False and doc["failed_at"] == 1


def test_sequences_count_beyond_the_int_string_limit(tmp_path: Path) -> None:
    import random
    import sys

    from beamfilter.environment import Beam, Environment
    from beamfilter.filters import PossibleSequences

    # a 4 × 4 grid of cells cut by indistinguishable beams h (rows) and v (columns)
    beams = [Beam(f"{k}{i}", (i, 0) if k == "v" else (0, i), (i, 4) if k == "v" else (4, i),
                  label=k) for i in (1, 2, 3) for k in "hv"]
    env = Environment(boundary=((0, 0), (4, 0), (4, 4), (0, 4)), beams=tuple(beams))
    path = tmp_path / "grid.geojson"
    dump_environment(env, path)
    g = Plan.load(path).graph
    rng = random.Random(1)
    here, word = 0, []
    for _ in range(25_000):
        edge = rng.choice(g.out_edges(here))
        word.append(edge.observation)
        here = edge.target
    text = format_word(word)
    expected = PossibleSequences(g, word).count()
    old = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    try:
        assert len(str(expected)) > 4300  # Python's default int→str limit
        res = run("sequences", str(path), "-", "--count", "--json", input=text)
        assert res.exit_code == 0, res.stderr
        doc = json.loads(res.stdout)
        plain = run("sequences", str(path), "-", "--count", input=text).stdout.strip()
    finally:
        sys.set_int_max_str_digits(old)
    assert doc["count"] == expected and doc["digits"] == len(plain) and plain.isdigit()


def test_landmarks_command(tmp_path: Path) -> None:
    points = str(examples.path("landmarks4"))
    out = tmp_path / "lr.geojson"
    res = run("landmarks", points, "--mode", "left-right", "-o", str(out))
    assert res.exit_code == 0 and "12 beams" in res.stderr and "11 regions" in res.stderr
    env = load_environment(out)
    assert len(env.beams) == 12 and all(b.directed for b in env.beams)
    assert env.beams == load_environment(examples.path("fig9")).beams
    south = run("landmarks", points, "--mode", "south", "--undirected")
    assert south.exit_code == 0
    senv = load_environment(south.stdout)
    assert {b.label for b in senv.beams} == {"a", "b", "c", "d"}
    assert not any(b.directed for b in senv.beams)
    assert run("landmarks", points, "--mode", "sideways").exit_code == 2
    assert run("landmarks", points, "--mode", "pairs", "--undirected").exit_code == 2
    no_points = tmp_path / "empty.geojson"
    dump_environment(load_environment(FIG7), no_points)
    bad = run("landmarks", str(no_points))
    assert bad.exit_code == 1 and "no landmarks" in bad.stderr


@pytest.mark.parametrize("flag", ["--steps", "--sample-path"])
def test_plot_hooks_write_pictures(flag: str, tmp_path: Path) -> None:
    out = tmp_path / "p.png"
    res = run("plot", str(examples.path("fig9")), "--word", "cd ab' db'", flag,
              "-o", str(out))
    assert res.exit_code == 0, res.stderr
    assert out.stat().st_size > 1000
    bad = run("plot", FIG7, "--word", "a a", flag, "-o", str(tmp_path / "q.png"))
    # the panels show where the word became impossible; no path can be drawn for it
    assert bad.exit_code == (0 if flag == "--steps" else 1)


def test_demo_section(tmp_path: Path) -> None:
    from beamfilter.cli.filtering import demo

    console = Console(record=True, width=100)
    demo(console, tmp_path)
    text = console.export_text()
    assert "possible region sequences" in text and "fig9" in text and "fig10" in text
    assert (tmp_path / "fig9_steps.png").exists() and (tmp_path / "fig10_steps.png").exists()


def test_bounce_never_makes_a_paired_crossing_a_stay(tmp_path: Path) -> None:
    # x|y paired act as one directed beam; a completed "x y" crossed both, so it is no bounce
    env = tmp_path / "pair.geojson"
    feats = [
        {"type": "Feature", "id": "wall", "properties": {"kind": "boundary"},
         "geometry": {"type": "Polygon",
                      "coordinates": [[[0, 0], [10, 0], [10, 4], [0, 4], [0, 0]]]}},
        {"type": "Feature", "id": "x", "properties": {"kind": "beam", "pair": "y"},
         "geometry": {"type": "LineString", "coordinates": [[4, 0], [4, 4]]}},
        {"type": "Feature", "id": "y", "properties": {"kind": "beam"},
         "geometry": {"type": "LineString", "coordinates": [[4.2, 0], [4.2, 4]]}},
        {"type": "Feature", "id": "z", "properties": {"kind": "beam"},
         "geometry": {"type": "LineString", "coordinates": [[7, 0], [7, 4]]}},
    ]
    env.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    plain = json.loads(runner.invoke(app, ["filter", str(env), "x y", "--json"]).stdout)
    bounce = json.loads(runner.invoke(app, ["filter", str(env), "x y", "--json",
                                            "--bounce"]).stdout)
    assert bounce["final"] == plain["final"] == ["r2"]
    # bounce tolerance still applies to the unpaired beam z
    more = json.loads(runner.invoke(app, ["filter", str(env), "x y z", "--json",
                                          "--bounce"]).stdout)
    assert more["final"] == ["r2", "r3"]


def test_unknown_initial_region_is_bad_input() -> None:
    res = runner.invoke(app, ["sequences", str(examples.path("fig3b")), "a", "--count",
                              "--initial", "r9"])
    assert res.exit_code == 1 and "r9" in res.stderr
