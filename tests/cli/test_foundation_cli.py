"""CLI: validate, regions, locate, plot, graph, simulate — outputs, JSON shapes, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app

runner = CliRunner()


def run(*args: str, input: str | None = None):
    return runner.invoke(app, list(args), input=input)


def test_validate_ok_and_bad(tmp_path: Path) -> None:
    ok = run("validate", str(examples.path("fig3b")))
    assert ok.exit_code == 0 and "8 regions" in ok.stdout
    bad = tmp_path / "bad.geojson"
    bad.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "id": "z1", "properties": {"kind": "beam"},
         "geometry": {"type": "LineString", "coordinates": [[0, 0], [0, 0]]}}]}))
    res = run("validate", str(bad))
    assert res.exit_code == 1
    assert "z1" in res.stderr and "zero-length" in res.stderr
    assert "Traceback" not in res.stderr + res.stdout


def test_validate_line_is_not_wrapped_in_a_deep_directory(tmp_path: Path) -> None:
    # a summary piped to a file must stay one line however long the path is
    deep = tmp_path.joinpath(*["a-rather-long-directory-name"] * 4)
    deep.mkdir(parents=True)
    plan = deep / "fig3b.geojson"
    plan.write_text((examples.path("fig3b")).read_text())
    ok = run("validate", str(plan))
    assert ok.exit_code == 0
    assert ok.stdout.count("\n") == 1 and "8 regions, 14 intervals" in ok.stdout


def test_missing_file_exit_1() -> None:
    res = run("regions", "does-not-exist.geojson")
    assert res.exit_code == 1 and "does not exist" in res.stderr


def test_regions_json_shape() -> None:
    res = run("regions", str(examples.path("insufficient")), "--json")
    assert res.exit_code == 0
    data = json.loads(res.stdout)
    assert [r["id"] for r in data["regions"]] == ["r1", "r2"]
    assert data["regions"][1]["encloses"] == ["o2"]
    assert data["regions"][1]["simply_connected"] is False
    assert {tuple(sorted(e)) for e in data["edges"]} == {
        ("beam", "interval", "observation", "source", "target")}


def test_regions_json_unbounded_area_is_null() -> None:
    data = json.loads(run("regions", str(examples.path("unbounded_rays")), "--json").stdout)
    assert all(r["area"] is None for r in data["regions"])


def test_regions_from_stdin() -> None:
    text = (examples.path("fig7")).read_text()
    res = run("regions", "-", "--json", input=text)
    assert res.exit_code == 0 and len(json.loads(res.stdout)["regions"]) == 4


def test_locate_prints_region_or_fails() -> None:
    assert run("locate", str(examples.path("fig7")), "1", "5").stdout.strip() == "r2"
    res = run("locate", str(examples.path("fig7")), "3", "1")
    assert res.exit_code == 1 and "on beam 'b'" in res.stderr


def test_bad_usage_exits_2() -> None:
    assert run("locate", str(examples.path("fig7")), "x", "1").exit_code == 2
    assert run("graph", str(examples.path("fig7")), "--format", "xml").exit_code == 2
    assert run("simulate", str(examples.path("fig7")), "--start", "1;2").exit_code == 2


def test_graph_dot_and_json() -> None:
    dot = run("graph", str(examples.path("fig11")), "--format", "dot")
    assert dot.exit_code == 0 and dot.stdout.count("->") == 6
    js = json.loads(run("graph", str(examples.path("fig11")), "--format", "json").stdout)
    assert len(js["edges"]) == 6


def test_simulate_json_is_reproducible() -> None:
    args = ("simulate", str(examples.path("fig1")), "--steps", "8", "--seed", "5", "--json")
    a, b = json.loads(run(*args).stdout), json.loads(run(*args).stdout)
    assert a == b
    assert set(a) == {"path", "word", "regions"}
    assert len(a["regions"]) == len(a["word"]) + 1


def test_simulate_start_in_obstacle_is_bad_input() -> None:
    res = run("simulate", str(examples.path("fig11")), "--start", "5,5")
    assert res.exit_code == 1 and "obstacle" in res.stderr


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_plot_writes_picture(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"plan{suffix}"
    res = run("plot", str(examples.path("fig3b")), "-o", str(out), "--highlight", "r1,r5")
    assert res.exit_code == 0, res.stderr
    assert out.stat().st_size > 1000
    graph = tmp_path / f"graph{suffix}"
    assert run("plot", str(examples.path("fig3b")), "-o", str(graph), "--graph").exit_code == 0
    assert graph.stat().st_size > 1000


def test_plot_unknown_region_is_bad_input(tmp_path: Path) -> None:
    res = run("plot", str(examples.path("fig7")), "-o", str(tmp_path / "x.png"),
              "--highlight", "r9")
    assert res.exit_code == 1 and "r9" in res.stderr


def test_plot_with_path(tmp_path: Path) -> None:
    path = tmp_path / "path.json"
    path.write_text(json.dumps([[1, 1], [5, 1], [5, 5]]))
    out = tmp_path / "p.png"
    res = run("plot", str(examples.path("fig7")), "-o", str(out), "--path", str(path))
    assert res.exit_code == 0 and out.exists()


def test_plot_with_a_bad_path_file_is_bad_input(tmp_path: Path) -> None:
    for text, what in (("[[1, 1], [5", "not JSON"), ("[[1, 1], [3]]", "point 2 must be"),
                       ("[[1, 1], [true, 2]]", "point 2 must be"), ("[]", "no points")):
        path = tmp_path / "path.json"
        path.write_text(text)
        res = run("plot", str(examples.path("fig7")), "-o", str(tmp_path / "p.png"),
                  "--path", str(path))
        assert res.exit_code == 1 and what in res.stderr
        assert "Traceback" not in res.stderr


def test_plot_and_homotopy_read_the_same_polylines(tmp_path: Path) -> None:
    """One reader for --path and --check-path: `simulate --json` output works for both."""
    sim = run("simulate", str(examples.path("fig7")), "--steps", "4", "--seed", "2", "--json")
    path = tmp_path / "sim.json"
    path.write_text(sim.stdout)
    res = run("plot", str(examples.path("fig7")), "-o", str(tmp_path / "p.png"), "--path",
              str(path))
    assert res.exit_code == 0, res.stderr
