"""CLI: beamfilter advise — tables, JSON, written plans, pictures, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app

runner = CliRunner()


def run(*args: str, input: str | None = None):
    return runner.invoke(app, list(args), input=input)


def test_sufficient_writes_a_valid_plan_and_a_picture(tmp_path: Path) -> None:
    out, pic = tmp_path / "new.geojson", tmp_path / "ba.png"
    res = run("advise", str(examples.path("insufficient")), "--goal", "sufficient",
              "-o", str(out), "--plot", str(pic))
    assert res.exit_code == 0, res.output
    assert "n1" in res.stdout and "o2" in res.stdout and "achieved: sufficient" in res.stdout
    assert f"wrote {out}" in res.stderr and f"wrote {pic}" in res.stderr
    assert pic.stat().st_size > 10_000
    plan = json.loads(out.read_text())
    original = json.loads((examples.path("insufficient")).read_text())
    assert plan["features"][:len(original["features"])] == original["features"]
    assert [f["properties"].get("added") for f in plan["features"]][-1] is True
    check = run("validate", str(out))
    assert check.exit_code == 0 and "2 regions" in check.stdout
    regions = run("regions", str(out), "--json")
    assert all(r["simply_connected"] for r in json.loads(regions.stdout)["regions"])


def test_json_is_one_document_and_names_every_beam() -> None:
    res = run("advise", str(examples.path("fig1")), "--goal", "perfect", "--json")
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    assert doc["goal"] == "perfect" and doc["achieved"] == "perfect"
    assert [a["length"] for a in doc["added"]] == [2.0, 2.0]
    assert all(a["reason"] and a["joins"][1] == "wall" for a in doc["added"])
    assert doc["removed"] == ["a", "b", "c", "d", "e", "f"]


def test_perfect_plan_passes_homotopy_method_perfect(tmp_path: Path) -> None:
    out = tmp_path / "p.geojson"
    assert run("advise", str(examples.path("fig3b")), "--goal", "perfect",
               "-o", str(out)).exit_code == 0
    res = run("homotopy", str(out), "n1 n1", "--basepoint", "1,1", "--method", "perfect",
              "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["classes"] == [["o1", "o1"]]


def test_goal_already_met_says_so() -> None:
    res = run("advise", str(examples.path("perfect")), "--goal", "perfect")
    assert res.exit_code == 0 and "already met" in res.stdout and "nothing added" in res.stdout


def test_tight_prints_the_curve_and_reads_stdin() -> None:
    text = (examples.path("insufficient")).read_text()
    res = run("advise", "-", "--goal", "tight", "--budget", "1", "--walks", "3", "--steps", "6",
              "--candidates", "15", "--json", input=text)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert len(doc["curve"]) == 2 and doc["curve"][1]["share"] < doc["curve"][0]["share"]


def test_usage_errors_exit_2() -> None:
    env = str(examples.path("fig1"))
    for args in (["--goal", "nice"], ["--goal", "tight"], ["--goal", "sufficient", "--budget", "2"],
                 ["--goal", "ddd", "--keep"]):
        res = run("advise", env, *args)
        assert res.exit_code == 2, args
        assert "Traceback" not in res.output


def test_impossible_goal_exits_3_naming_the_obstacle(tmp_path: Path) -> None:
    def poly(pts):
        return {"type": "Polygon", "coordinates": [[*pts, pts[0]]]}

    feats = [
        {"type": "Feature", "id": "room", "properties": {"kind": "boundary"},
         "geometry": poly([[0, 0], [30, 0], [30, 30], [0, 30]])},
        {"type": "Feature", "id": "u", "properties": {"kind": "obstacle"},
         "geometry": poly([[5, 5], [25, 5], [25, 20], [22, 20], [22, 8], [8, 8], [8, 20],
                           [5, 20]])},
        {"type": "Feature", "id": "box", "properties": {"kind": "obstacle"},
         "geometry": poly([[14, 10], [16, 10], [16, 12], [14, 12]])},
        {"type": "Feature", "id": "bar", "properties": {"kind": "obstacle"},
         "geometry": poly([[2, 21], [28, 21], [28, 23], [2, 23]])}]
    plan = tmp_path / "pocket.geojson"
    plan.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    res = run("advise", str(plan), "--goal", "perfect")
    assert res.exit_code == 3
    assert "'box'" in res.stderr and "outer wall" in res.stderr
    assert "Traceback" not in res.output


def test_bad_file_exits_1(tmp_path: Path) -> None:
    bad = tmp_path / "bad.geojson"
    bad.write_text("{not json")
    res = run("advise", str(bad), "--goal", "sufficient")
    assert res.exit_code == 1 and "not JSON" in res.stderr
    missing = run("advise", str(tmp_path / "none.geojson"), "--goal", "sufficient")
    assert missing.exit_code == 1 and "does not exist" in missing.stderr


def test_ddd_lists_relabels_and_pairs(tmp_path: Path) -> None:
    out = tmp_path / "d.geojson"
    res = run("advise", str(examples.path("fig3b")), "--goal", "ddd", "-o", str(out))
    assert res.exit_code == 0, res.output
    assert "relabel: beam b2" in res.stdout and "pairs with b1" in res.stdout
    assert run("validate", str(out)).exit_code == 0
