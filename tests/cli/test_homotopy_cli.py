"""CLI: beamfilter homotopy / winding and plot --class — outputs, JSON shapes, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from beamfilter import examples
from beamfilter.cli import app
from beamfilter.simulate import simulate
from beamfilter.topology.basis import HomotopyBasis, crossing_word

runner = CliRunner()
AMB = str(examples.path("ambiguous"))
PERFECT = str(examples.path("perfect"))
INSUFFICIENT = str(examples.path("insufficient"))


def run(*args: str, input: str | None = None):
    return runner.invoke(app, list(args), input=input)


def test_count_list_and_json_shape() -> None:
    res = run("homotopy", AMB, "a a a a", "--basepoint", "13,7", "--count")
    assert res.exit_code == 0 and res.stdout.strip() == "341"
    res = run("homotopy", AMB, "a a a a", "--basepoint", "13,7", "--list", "4")
    assert res.exit_code == 0
    assert res.stdout.split("\n")[:4] == ["1", "o1", "o1^-1", "o2"]
    assert "4 of 341" in res.stderr
    res = run("homotopy", AMB, "a a", "--basepoint", "13,7", "--list", "3", "--json")
    doc = json.loads(res.stdout)
    assert doc["sufficient"] is True and doc["count"] == 21
    assert doc["basis"] == {"o1": [4.0, 5.0], "o2": [9.0, 5.0], "o3": [14.0, 5.0],
                            "o4": [19.0, 5.0]}
    assert doc["classes"] == [[], ["o2"], ["o2^-1"]]


def test_check_exit_codes() -> None:
    ok = run("homotopy", AMB, "a a", "--basepoint", "13,7", "--check", "o2 o1")
    assert ok.exit_code == 0 and ok.stdout.strip() == "possible"
    no = run("homotopy", AMB, "a a", "--basepoint", "13,7", "--check", "o2 o2")
    assert no.exit_code == 3 and no.stdout.strip() == "impossible"
    doc = json.loads(run("homotopy", AMB, "a a", "--basepoint", "13,7", "--check", "1",
                         "--json").stdout)
    assert doc["check"] == {"class": [], "answer": "possible"}


def test_check_path_of_a_simulated_loop(tmp_path: Path) -> None:
    d = examples.plan("ambiguous").decomposition
    sim = simulate(d, 12, seed=4, closed=True, start=(13, 7))
    path = tmp_path / "loop.json"
    path.write_text(json.dumps(sim.to_json()))  # the output of `simulate --json` is accepted
    word = " ".join(str(o) for o in sim.word)
    res = run("homotopy", AMB, word, "--basepoint", "13,7", "--check-path", str(path))
    assert res.exit_code == 0 and res.stdout.strip() == "possible"
    truth = crossing_word(HomotopyBasis.of(d.environment), sim.path)
    res = run("homotopy", AMB, word, "--basepoint", "13,7", "--check", str(truth))
    assert res.exit_code == 0


def test_open_path_and_method() -> None:
    res = run("homotopy", PERFECT, "a", "--basepoint", "0.5,0.5", "--end", "1.5,0.5",
              "--list", "5", "--json")
    doc = json.loads(res.stdout)
    assert doc["classes"] == [["o1"]] and doc["method"] == "perfect"
    res = run("homotopy", PERFECT, "a", "--basepoint", "0.5,0.5", "--end", "1.5,0.5",
              "--method", "general", "--list", "5", "--json")
    assert json.loads(res.stdout)["classes"] == [["o1"]]
    bad = run("homotopy", str(examples.path("fig1")), "a", "--basepoint", "1,1",
              "--method", "perfect", "--count")
    assert bad.exit_code == 1 and "does not apply" in bad.stderr


def test_insufficient_environment_is_explained() -> None:
    res = run("homotopy", INSUFFICIENT, "b' b", "--basepoint", "1,4", "--json")
    doc = json.loads(res.stdout)
    assert doc["sufficient"] is False and doc["determined"] is False
    assert doc["enclosing"] == {"r2": ["o2"]} and doc["undetermined"] == ["o2"]
    res = run("homotopy", INSUFFICIENT, "b' b", "--basepoint", "1,4", "--count")
    assert res.stdout.strip() == "1" and "o2" in res.stderr and "sufficient" in res.stderr
    und = run("homotopy", INSUFFICIENT, "b' b", "--basepoint", "1,4", "--check", "o2")
    assert und.exit_code == 0 and und.stdout.strip() == "undetermined"
    no = run("homotopy", INSUFFICIENT, "b' b", "--basepoint", "1,4", "--check", "o1")
    assert no.exit_code == 3


def test_impossible_word_exits_3() -> None:
    res = run("homotopy", INSUFFICIENT, "b", "--basepoint", "1,4", "--count")
    assert res.exit_code == 3 and "impossible" in res.stderr
    res = run("winding", INSUFFICIENT, "b'", "--basepoint", "1,4", "--json")
    assert res.exit_code == 3 and json.loads(res.stdout)["vectors"] == []


def test_bad_usage() -> None:
    res = run("homotopy", AMB, "a a", "--basepoint", "13,7", "--count", "--list", "2")
    assert res.exit_code == 2
    res = run("homotopy", AMB, "a a", "--basepoint", "13", "--count")
    assert res.exit_code == 2
    res = run("homotopy", AMB, "a z", "--basepoint", "13,7", "--count")
    assert res.exit_code == 1 and "z" in res.stderr
    res = run("homotopy", AMB, "a a", "--basepoint", "4.5,4", "--count")  # inside o1
    assert res.exit_code == 1 and "o1" in res.stderr
    res = run("homotopy", AMB, "a a", "--check", "o1")
    assert res.exit_code == 2


def test_grouped_without_basepoint() -> None:
    res = run("homotopy", str(examples.path("fig11")), "b c", "--json")
    doc = json.loads(res.stdout)
    assert [(g["start"], g["end"], g["classes"]) for g in doc["groups"]] == [
        ("r2", "r3", [["o1"]])]
    text = run("homotopy", str(examples.path("fig11")), "b c")
    assert text.exit_code == 0 and "r2" in text.stdout


def test_winding_and_invariants_json() -> None:
    res = run("winding", PERFECT, "a b a' b'", "--basepoint", "0.5,0.5", "--order", "2",
              "--json")
    doc = json.loads(res.stdout)
    assert doc["vectors"] == [{"o1": 0, "o2": 0, "o3": 0}]
    assert doc["invariants"] == [{"winding": {"o1": 0, "o2": 0, "o3": 0},
                                  "order2": {"o1 o2": 1, "o1 o3": 0, "o2 o3": 0}}]
    res = run("winding", AMB, "a a", "--basepoint", "13,7", "--json")
    vectors = json.loads(res.stdout)["vectors"]
    assert {"o1": 0, "o2": 0, "o3": 0, "o4": 0} in vectors and len(vectors) == 21
    text = run("winding", AMB, "a a", "--basepoint", "13,7", "--order", "3")
    assert text.exit_code == 0 and "c(o1 o2)=" in text.stdout and "μ(o1 o1 o1)=" in text.stdout


def test_word_from_stdin() -> None:
    res = run("homotopy", AMB, "-", "--basepoint", "13,7", "--count", input="a a\n")
    assert res.exit_code == 0 and res.stdout.strip() == "21"


def test_plot_class_and_representatives(tmp_path: Path) -> None:
    out = tmp_path / "class.png"
    res = run("plot", str(examples.path("fig1")), "--class", "o1 o2^-1", "--basepoint",
              "1,1", "-o", str(out))
    assert res.exit_code == 0 and out.stat().st_size > 0
    rep = tmp_path / "rep.png"
    res = run("homotopy", AMB, "a a", "--basepoint", "13,7", "--list", "3", "--plot", str(rep))
    assert res.exit_code == 0 and rep.stat().st_size > 0


def test_winding_refuses_an_order_too_large_for_memory() -> None:
    res = run("winding", AMB, "a a", "--basepoint", "13,7", "--order", "8")
    assert res.exit_code == 1 and not isinstance(res.exception, MemoryError)
    assert "order 8 over 4 generators" in res.stderr
    # only the generators that occur count: o3 does not, so order 9 fits
    res = run("winding", PERFECT, "a b a' b'", "--basepoint", "0.5,0.5", "--order", "9",
              "--method", "general", "--json")
    assert res.exit_code == 0
    inv = json.loads(res.stdout)["invariants"]
    assert [i["order2"] for i in inv] == [{"o1 o2": 1, "o1 o3": 0, "o2 o3": 0}]


def test_check_path_refuses_a_path_through_an_obstacle(tmp_path: Path) -> None:
    path = tmp_path / "through.json"
    # a loop under the beams but straight through o2 ([5, 7] x [1.5, 3.2])
    path.write_text(json.dumps([[4, 0.5], [4, 2.5], [8, 2.5], [8, 0.5], [4, 0.5]]))
    res = run("homotopy", PERFECT, "", "--basepoint", "4,0.5", "--check-path", str(path))
    assert res.exit_code == 1 and "segment 2" in res.stderr and "(4, 2.5)" in res.stderr
    # the same loop around o2 is fine
    path.write_text(json.dumps([[4, 0.5], [4, 1], [8, 1], [8, 0.5], [4, 0.5]]))
    res = run("homotopy", PERFECT, "", "--basepoint", "4,0.5", "--check-path", str(path))
    assert res.exit_code == 0 and res.stdout.strip() == "possible"


def test_check_path_refuses_points_without_two_coordinates(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    for bad in ([[4, 0.5, 1], [4, 0.5]], [[4, 0.5], [4]], [[4, 0.5], "ab"]):
        path.write_text(json.dumps(bad))
        res = run("homotopy", PERFECT, "", "--basepoint", "4,0.5", "--check-path", str(path))
        assert res.exit_code == 1 and "point" in res.stderr and "[x, y]" in res.stderr, bad


def test_check_refuses_a_generator_not_in_the_basis() -> None:
    res = run("homotopy", PERFECT, "a b", "--basepoint", "0.5,0.5", "--check", "o9")
    assert res.exit_code == 1 and "'o9'" in res.stderr and "impossible" not in res.stdout
    res = run("homotopy", PERFECT, "a b", "--basepoint", "0.5,0.5", "--check", "o1 o2")
    assert res.exit_code in (0, 3) and res.stdout.strip() in ("possible", "impossible")
