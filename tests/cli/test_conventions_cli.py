"""CLI conventions shared by every command: --version, help texts as written, flags shown as
flags, "wrote FILE" on stderr, legends under the several-bodies tables."""

from __future__ import annotations

import re
from importlib.metadata import version
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app

runner = CliRunner()
COMMANDS = sorted(typer.main.get_command(app).commands)  # type: ignore[attr-defined]


def run(*args: str):
    return runner.invoke(app, list(args))


def test_version_prints_the_installed_version() -> None:
    res = run("--version")
    assert res.exit_code == 0 and res.stdout.strip() == f"beamfilter {version('beamfilter')}"


@pytest.mark.parametrize("name", COMMANDS)
def test_help_keeps_brackets_and_shows_flags_as_flags(name: str) -> None:
    command = typer.main.get_command(app).commands[name]  # type: ignore[attr-defined]
    res = run(name, "--help")
    assert res.exit_code == 0, res.stderr
    text = " ".join(res.stdout.split())
    for param in command.params:
        if param.param_type_name != "option":
            continue
        # every bracket of a help text prints as written (no markup eats "[x, y]" or "[--json]")
        if param.help and "[" in param.help:
            assert " ".join(param.help.split()) in text, (name, param.help)
        if param.is_flag:
            for opt in param.opts:
                # a plain flag takes no value: nothing like "--json <bool>" or "--json BOOLEAN"
                assert not re.search(re.escape(opt) + r"\s+(<bool>|BOOLEAN)", res.stdout), (
                    name, opt, res.stdout)


def test_plot_path_help_shows_the_polyline_format() -> None:
    # the regression of the issue: rich markup printed "polyline [, ...]"
    assert "[[x, y], ...]" in run("plot", "--help").stdout


def test_wrote_file_goes_to_stderr_for_every_command(tmp_path: Path) -> None:
    fig11, fig1 = str(examples.path("fig11")), str(examples.path("fig1"))
    perfect = str(examples.path("perfect"))
    calls = {
        "plot": ["plot", fig1, "-o", str(tmp_path / "plan.png")],
        "plot --class": ["plot", fig1, "--class", "o1", "--basepoint", "1,1",
                         "-o", str(tmp_path / "loop.png")],
        "reduce -o": ["reduce", fig11, "--bodies", "2", "--initial", "r1,r1", "--question",
                      "together", "-o", str(tmp_path / "f.json")],
        "landmarks -o": ["landmarks", str(examples.path("landmarks4")), "--mode",
                         "left-right", "-o", str(tmp_path / "v.geojson")],
        "homotopy --plot": ["homotopy", perfect, "a b a' b'", "--basepoint", "4,1", "--list",
                            "1", "--plot", str(tmp_path / "h.png")],
    }
    for what, args in calls.items():
        res = run(*args)
        assert res.exit_code == 0, (what, res.stderr)
        assert "wrote" in res.stderr and "wrote" not in res.stdout, (what, res.stdout)


def test_bodies_and_reduce_tables_have_a_legend() -> None:
    fig11 = str(examples.path("fig11"))
    res = run("bodies", fig11, "b a c", "--bodies", "2", "--question", "together")
    assert res.exit_code == 0
    assert "r1*2" in res.stdout and "r1*2 = two bodies in r1" in res.stdout
    labelled = run("bodies", fig11, "b", "--bodies", "2", "--labelled")
    assert "(r1, r2) = body 1 in r1 and body 2 in r2" in labelled.stdout
    red = run("reduce", fig11, "--bodies", "2", "--initial", "r1,r1", "--question", "together")
    assert red.exit_code == 0 and "(+3) [4]" in red.stdout
    assert "(+K) = K more merged" in red.stdout and "[N] = N information states" in red.stdout
    assert "· = the observation is impossible" in red.stdout


def test_human_output_counts_from_1_and_json_from_0() -> None:
    """fig3b: `e` is a beam inside r1 (a self-loop), `a` leads from r1 up into r2 and cannot be
    crossed the same way again, so the third observation of "e a a" from r1 is impossible."""
    import json

    fig3b = str(examples.path("fig3b"))
    word = "e a a"
    filt = run("filter", fig3b, word, "--initial", "r1")
    assert filt.exit_code == 3
    assert "observation 3 (a) is impossible" in filt.stderr
    rows = [line.replace("│", " ").split() for line in filt.stdout.splitlines()]
    assert ["start", "—", "1", "r1"] in rows and ["3", "a", "0", "impossible"] in rows
    doc = json.loads(run("filter", fig3b, word, "--initial", "r1", "--json").stdout)
    assert doc["failed_at"] == 2  # the 0-based index of that observation
    for cmd in (["homotopy", fig3b, word, "--basepoint", "0.5,0.3", "--count"],
                ["winding", fig3b, word, "--basepoint", "0.5,0.3"],
                ["bodies", fig3b, word, "--bodies", "1", "--initial", "r1"],
                ["sequences", fig3b, word, "--initial", "r1", "--count"]):
        res = run(*cmd)
        assert res.exit_code == 3, cmd
        assert "observation 3 (a)" in " ".join(res.stderr.split()), (cmd, res.stderr)
    bodies = json.loads(run("bodies", fig3b, word, "--bodies", "1", "--initial", "r1",
                            "--json").stdout)
    assert bodies["failed_at"] == 2
    check = run("sequences", fig3b, word, "--check", "r1,r1,r2,r2")
    assert check.exit_code == 3
    assert check.stdout.startswith("impossible: step 3: observation 3 (a) cannot take r2 to r2")
    first = json.loads(run("sequences", fig3b, word, "--check", "r1,r1,r2,r2", "--json").stdout)
    assert first["first_break"] == 3  # the 0-based index into the sequence
    smooth = run("sequences", fig3b, "e a", "--initial", "r1", "--smooth")
    assert [r[0] for r in (line.replace("│", " ").split() for line in smooth.stdout.splitlines())
            if r and r[0] in ("start", "1", "2")] == ["start", "1", "2"]
