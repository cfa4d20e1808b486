"""CLI: beamfilter reduce --machine FILE.kiss2 and --format kiss2 — outputs, files, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app
from beamfilter.filters.reduction import verify_mealy
from beamfilter.io.kiss2 import load_kiss2, parse_kiss2

OVERLAP = str(examples.path("overlap.kiss2"))
FIG11_KISS = str(examples.path("fig11_together.kiss2"))
FIG11 = str(examples.path("fig11"))
runner = CliRunner()


def run(*args: str, input: str | None = None):
    return runner.invoke(app, list(args), input=input)


def test_text_output_says_sizes_and_what_each_state_stands_for() -> None:
    res = run("reduce", "--machine", OVERLAP)
    assert res.exit_code == 0, res.stderr
    assert "states before: 5 (10 transitions), after: 3" in res.stdout
    assert "proven minimal, exact" in res.stdout
    assert "s0, s4, s2" in res.stdout  # s4 stands in two reduced states
    assert res.stdout.count("s4") >= 3


def test_kiss2_to_stdout_is_a_valid_reduction() -> None:
    res = run("reduce", "--machine", FIG11_KISS, "--format", "kiss2")
    assert res.exit_code == 0, res.stderr
    reduced = parse_kiss2(res.stdout)
    assert reduced.n_states == 4
    verify_mealy(load_kiss2(FIG11_KISS), reduced)
    assert "after: 4" in res.stderr  # the summary is a diagnostic here


def test_output_file_from_the_suffix(tmp_path: Path) -> None:
    out = tmp_path / "small.kiss2"
    res = run("reduce", "--machine", OVERLAP, "-o", str(out))
    assert res.exit_code == 0, res.stderr
    assert res.stdout == ""
    assert f"wrote {out}" in res.stderr
    verify_mealy(load_kiss2(OVERLAP), load_kiss2(out))


def test_json_is_one_document() -> None:
    res = run("reduce", "--machine", OVERLAP, "--format", "json", "--heuristic")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) == {"states_before", "states_after", "minimal", "method", "lower_bound",
                        "stands_for", "kiss2"}
    assert doc["states_before"] == 5 and doc["method"] == "heuristic"
    assert parse_kiss2(doc["kiss2"]).n_states == doc["states_after"]
    assert sorted(s for ms in doc["stands_for"].values() for s in ms)[:1] == ["s0"]


def test_standard_input() -> None:
    res = run("reduce", "--machine", "-", "--format", "kiss2",
              input=".i 1\n.o 1\n0 a b 1\n1 a a 0\n0 b a -\n1 b b 0\n")
    assert res.exit_code == 0, res.stderr
    assert parse_kiss2(res.stdout).n_states == 1


def test_bad_file_names_the_line_without_a_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.kiss2"
    bad.write_text(".i 1\n.o 1\n0 a b 1\n1 a\n")
    res = run("reduce", "--machine", str(bad))
    assert res.exit_code == 1
    assert f"{bad}: line 4: '1 a':" in res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    res = run("reduce", "--machine", str(tmp_path / "missing.kiss2"))
    assert res.exit_code == 1 and "missing.kiss2" in res.stderr


def test_usage_errors() -> None:
    res = run("reduce", FIG11, "--machine", OVERLAP)
    assert res.exit_code == 2 and "not both" in res.stderr
    res = run("reduce", "--machine", OVERLAP, "--format", "dot")
    assert res.exit_code == 2 and "kiss2 or json" in res.stderr
    res = run("reduce", FIG11, "--initial", "r1,r1", "-q", "together")
    assert res.exit_code == 2 and "--bodies" in res.stderr
    res = run("reduce")
    assert res.exit_code == 2 and "--machine" in res.stderr


def test_question_filter_as_kiss2(tmp_path: Path) -> None:
    res = run("reduce", FIG11, "-n", "2", "--initial", "r1,r1", "-q", "together",
              "--format", "kiss2")
    assert res.exit_code == 0, res.stderr
    m = parse_kiss2(res.stdout)
    assert m.n_states == 4 and m.n_inputs == 2  # a, b, c and the query
    assert "# input 11 = query" in res.stdout
    out = tmp_path / "fig11.kiss"
    res = run("reduce", FIG11, "-n", "2", "--initial", "r1,r1", "-q", "together", "-o", str(out))
    assert res.exit_code == 0, res.stderr
    again = run("reduce", "--machine", str(out), "--format", "json")
    assert json.loads(again.stdout)["states_after"] == 4
