"""CLI: beamfilter bodies and beamfilter reduce — outputs, JSON shapes, formats, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app
from beamfilter.cli.bodies import demo
from beamfilter.filters.automaton import QuestionFilter

FIG11 = str(examples.path("fig11"))
runner = CliRunner()


def run(*args: str, input: str | None = None):
    return runner.invoke(app, list(args), input=input)


def test_bodies_text_output() -> None:
    res = run("bodies", FIG11, "b a c", "--bodies", "2", "--initial", "r1,r1", "-q", "together")
    assert res.exit_code == 0, res.stderr
    assert "2 unlabelled bodies in 3 regions (6 occupancies in all)" in res.stdout
    assert "{r1*2, r3*2}" in res.stdout
    assert "together: {True}" in res.stdout


def test_bodies_json_shape() -> None:
    res = run("bodies", FIG11, "b a", "--bodies", "2", "--labelled", "--initial", "r1,r1",
              "--question", "together", "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) == {"bodies", "labelled", "word", "initial", "steps", "final", "consistent",
                        "failed_at", "last_state", "question", "answer", "answers"}
    assert doc["bodies"] == 2 and doc["labelled"] is True and doc["word"] == ["b", "a"]
    assert doc["initial"]["assignments"] == [["r1", "r1"]]
    assert doc["steps"] == [{"observation": "b", "size": 2}, {"observation": "a", "size": 2}]
    assert doc["final"]["assignments"] == [["r1", "r3"], ["r3", "r1"]]
    assert doc["consistent"] is True and doc["failed_at"] is None
    assert doc["answer"] == [False] and doc["answers"] == [[True], [False], [False]]


def test_bodies_json_answers_of_each_question() -> None:
    cases = {"count:r2": [1], "parity": [[1, 1, 0]], "occupied": [["r1", "r2"]]}
    for q, expected in cases.items():
        res = run("bodies", FIG11, "b", "-n", "2", "--initial", "r1,r1", "-q", q, "--json")
        assert res.exit_code == 0, res.stderr
        assert json.loads(res.stdout)["answer"] == expected, q


def test_bodies_word_from_stdin_and_any() -> None:
    res = run("bodies", FIG11, "-", "--bodies", "3", "--json", input="a b\n")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["initial"]["size"] == 10 and doc["word"] == ["a", "b"]


def test_bodies_impossible_word_exit_3() -> None:
    res = run("bodies", FIG11, "b a a a c", "--bodies", "2", "--initial", "r1,r1")
    assert res.exit_code == 0, res.stderr
    res = run("bodies", FIG11, "a b", "--bodies", "2", "--initial", "r1,r1")
    assert res.exit_code == 3
    assert "observation 1 (a)" in res.stderr and "{r1*2}" in res.stderr  # counted from 1
    assert "last possible state" in res.stdout
    res = run("bodies", FIG11, "a b", "--bodies", "2", "--initial", "r1,r1", "--json")
    assert res.exit_code == 3
    doc = json.loads(res.stdout)
    assert doc["consistent"] is False and doc["failed_at"] == 0
    assert doc["last_state"]["occupancies"] == [{"r1": 2}]


@pytest.mark.parametrize("args,message", [
    (["--initial", "r1"], "gives 1 regions for 2 bodies"),
    (["--initial", "r1,r7"], "unknown region 'r7'"),
    (["-q", "closest"], "unknown question 'closest'"),
    (["-q", "count:r5"], "unknown region 'r5'"),
])
def test_bodies_bad_input_exit_1(args: list[str], message: str) -> None:
    res = run("bodies", FIG11, "a", "--bodies", "2", *args)
    assert res.exit_code == 1 and message in res.stderr
    assert "Traceback" not in res.stderr + res.stdout


def test_bodies_bad_word_and_usage() -> None:
    res = run("bodies", FIG11, "a z", "--bodies", "2")
    assert res.exit_code == 1 and "position 2" in res.stderr  # 'z', the second token
    assert run("bodies", FIG11, "a", "--bodies", "0").exit_code == 2
    assert run("bodies", FIG11, "a").exit_code == 2  # --bodies is required


def test_reduce_text_output() -> None:
    res = run("reduce", FIG11, "--bodies", "2", "--initial", "r1,r1", "--question", "together")
    assert res.exit_code == 0, res.stderr
    assert "states before: 7, after: 4 (proven minimal, exact)" in res.stdout
    assert "dead state: 6" in res.stdout


def test_reduce_json_is_exactly_the_documented_document() -> None:
    res = run("reduce", FIG11, "--bodies", "2", "--initial", "r1,r1", "--question", "together",
              "--format", "json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert set(doc) == {"states_before", "states_after", "minimal", "filter"}
    assert (doc["states_before"], doc["states_after"], doc["minimal"]) == (7, 4, True)
    f = QuestionFilter.from_json(doc["filter"])
    assert f.n_states == 4
    assert sorted(f.run("b b c"), key=str) == sorted(
        [frozenset({True}), frozenset({False}), frozenset({True}), frozenset({False})], key=str)


def test_reduce_methods() -> None:
    base = ["reduce", FIG11, "-n", "2", "--initial", "together", "-q", "together",
            "--format", "json"]
    for flag in ("--exact", "--heuristic"):
        res = run(*base, flag)
        assert res.exit_code == 0, res.stderr
        assert json.loads(res.stdout)["states_after"] == 4
    res = run(*base, "--exact", "--heuristic")
    assert res.exit_code == 2


def test_reduce_formats_to_files(tmp_path: Path) -> None:
    base = ["reduce", FIG11, "-n", "2", "--initial", "r1,r1", "-q", "together"]
    out = tmp_path / "f.json"
    res = run(*base, "--format", "json", "-o", str(out))
    assert res.exit_code == 0 and "wrote" in res.stderr and "wrote" not in res.stdout
    assert json.loads(out.read_text())["states_after"] == 4
    dot = run(*base, "--format", "dot")
    assert dot.exit_code == 0 and dot.stdout.startswith("digraph")
    assert dot.stdout.count("->") == 1 + 12  # the start arrow, then 4 states × 3 beams
    v = tmp_path / "f.v"
    res = run(*base, "-o", str(v), "--module", "fig11_together")  # format from the suffix
    assert res.exit_code == 0, res.stderr
    assert "module fig11_together (" in v.read_text()
    png = tmp_path / "f.png"
    res = run(*base, "--format", "png", "-o", str(png))
    assert res.exit_code == 0, res.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_reduce_usage_errors(tmp_path: Path) -> None:
    base = ["reduce", FIG11, "-n", "2", "--initial", "r1,r1", "-q", "together"]
    assert run(*base, "--format", "png").exit_code == 2
    assert run(*base, "--format", "pdf").exit_code == 2
    assert run(*base, "-o", str(tmp_path / "f.xyz")).exit_code == 2


def test_reduce_explosion_is_a_clear_error() -> None:
    res = run("reduce", str(examples.path("fig1")), "-n", "3", "--initial", "r1,r1,r1",
              "-q", "occupied", "--max-states", "10")
    assert res.exit_code == 1
    assert "more than 10 reachable information states" in res.stderr
    assert "Traceback" not in res.stderr


def test_demo_section(tmp_path: Path) -> None:
    console = Console(record=True, width=400)
    demo(console, tmp_path)
    text = console.export_text()
    assert "9 assignments, 6 occupancies" in text
    assert "after: 4 (proven minimal" in text
    assert "matching the truth at every step" in text
    assert (tmp_path / "fig11_together_filter.png").exists()
    assert (tmp_path / "fig11_together.v").exists()


def test_reduce_to_verilog_with_a_byte_map(tmp_path: Path) -> None:
    out = tmp_path / "f.v"
    res = runner.invoke(app, ["reduce", str(examples.path("fig11")), "--bodies", "2",
                              "--initial", "r1,r1", "--question", "together",
                              "--format", "verilog", "--labels", "a=1,b=2,c=3", "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    text = out.read_text()
    assert "8'h31" in text or "8'd49" in text  # '1' is the byte of a
    bad = runner.invoke(app, ["reduce", str(examples.path("fig11")), "--bodies", "2",
                              "--initial", "r1,r1", "--question", "together",
                              "--format", "verilog", "--labels", "a=12"])
    assert bad.exit_code == 2 and "OBS=CHAR" in bad.stderr
