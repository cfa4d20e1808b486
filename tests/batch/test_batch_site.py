"""One site computed by the batch equals what `beamfilter filter`, `sequences` and `bodies` say
for the same inputs (the serial CLI, run in-process)."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from typer.testing import CliRunner

from beamfilter.batch.fleet import random_walk, write_log
from beamfilter.batch.manifest import Site, read_manifest
from beamfilter.batch.reading import file_digest
from beamfilter.batch.site import Options, SiteResult, compute_site, decompositions
from beamfilter.cli import app
from beamfilter.examples import path as example
from beamfilter.plan import Plan
from beamfilter.words import format_word

runner = CliRunner()


def cli(*args: str) -> tuple[int, dict]:  # type: ignore[type-arg]
    res = runner.invoke(app, list(args))
    assert res.exit_code in (0, 3), res.output
    return res.exit_code, json.loads(res.stdout)


def site_of(env: Path, logs: list[Path], **kw: object) -> SiteResult:
    site = Site(2, "s", env, tuple(logs), **kw)  # type: ignore[arg-type]
    return compute_site(site, "key", file_digest(env) if env.exists() else "none", Options())


def expected(env: Path, log: Path, *extra: str) -> dict:  # type: ignore[type-arg]
    """consistent, first_impossible, final and sequences as the CLI gives them."""
    code, doc = cli("filter", str(env), "--log", str(log), *extra, "--json")
    code2, seq = cli("sequences", str(env), "--log", str(log), *extra, "--count", "--json")
    assert (code == 3) == (code2 == 3) == (not doc["consistent"])
    return {"consistent": doc["consistent"], "first_impossible": doc["failed_at"],
            "final": tuple(doc["final"]), "sequences": str(seq["count"])}


def answers(r: SiteResult) -> dict:  # type: ignore[type-arg]
    assert r.error is None, r.error
    return {"consistent": r.consistent, "first_impossible": r.first_impossible,
            "final": r.final, "sequences": r.sequences}


def walk_log(tmp: Path, env: Path, name: str, steps: int, seed: int, *,
             corrupt: bool = False) -> Path:
    loaded = Plan.load(env)
    g = loaded.graph
    _, word = random_walk(g, steps, seed)
    if corrupt:
        rng = random.Random(seed)
        word.insert(rng.randrange(len(word)), rng.choice(g.alphabet))
    path = tmp / name
    write_log(path, word, loaded.alphabet, seq=name.endswith(".csv"))
    return path


@pytest.mark.parametrize(("env", "suffix", "corrupt", "extra"), [
    ("fig3b", ".jsonl", False, {}),
    ("fig3b", ".jsonl", True, {}),
    ("fig1", ".csv", False, {"start": "r2"}),
    ("fig1", ".csv", True, {"initial": "r1,r3"}),
    ("fig7", ".jsonl", False, {"start": "1,5"}),
])
def test_site_equals_filter_and_sequences(tmp_path: Path, env: str, suffix: str, corrupt: bool,
                                          extra: dict) -> None:  # type: ignore[type-arg]
    plan = example(env)
    for seed in range(3):
        log = walk_log(tmp_path, plan, f"{env}-{seed}{suffix}", 300, seed, corrupt=corrupt)
        flags = []
        if "start" in extra:
            flags = ["--start", extra["start"]] if "," in extra["start"] else \
                ["--initial", extra["start"]]
        if "initial" in extra:
            flags = ["--initial", extra["initial"]]
        r = site_of(plan, [log], **extra)
        assert answers(r) == expected(plan, log, *flags)
        assert r.events == 300 + corrupt and r.rejected == 0


def test_bad_lines_are_rejected_and_the_rest_is_what_the_cli_says_of_it(tmp_path: Path) -> None:
    plan = example("fig3b")
    log = walk_log(tmp_path, plan, "clean.jsonl", 200, 7)
    lines = log.read_text().splitlines()
    dirty = [*lines[:10], "{not json", *lines[10:50], '{"label": "zz", "dir": 1}',
             *lines[50:], "\x00garbage"]
    bad = tmp_path / "dirty.jsonl"
    bad.write_text("\n".join(dirty) + "\n")
    r = site_of(plan, [bad])
    assert r.rejected == 3 and r.events == 200
    assert r.rejected_samples[0].startswith("dirty.jsonl:11: not valid JSON")
    assert any("unknown beam label" in s and "dirty.jsonl:52" in s for s in r.rejected_samples)
    assert answers(r) == expected(plan, log)
    code = runner.invoke(app, ["filter", str(plan), "--log", str(bad)]).exit_code
    assert code == 1  # the CLI refuses the dirty log; the batch filters what it can read


def test_logs_of_a_glob_are_read_in_order_as_one_word(tmp_path: Path) -> None:
    plan = example("fig3b")
    parts = [walk_log(tmp_path, plan, f"day{d}.jsonl", 100, d) for d in (1, 2, 3)]
    joined = tmp_path / "all.jsonl"
    joined.write_text("".join(p.read_text() for p in parts))
    (tmp_path / "m.csv").write_text(f"site,environment,log\nx,{plan},day*.jsonl\n")
    site = read_manifest(tmp_path / "m.csv").sites[0]
    assert [p.name for p in site.logs] == ["day1.jsonl", "day2.jsonl", "day3.jsonl"]
    r = compute_site(site, "k", file_digest(plan), Options())
    assert answers(r) == expected(plan, joined)
    if not r.consistent:  # the place of the failure names the file and its line
        assert r.first_impossible_at is not None
        assert r.first_impossible_at.split(":")[0] in {p.name for p in parts}


def test_bodies_site_equals_beamfilter_bodies(tmp_path: Path) -> None:
    plan = example("fig11")
    loaded = Plan.load(plan)
    g = loaded.graph
    for seed in range(4):
        _, word = random_walk(g, 25, seed, start=0)
        if seed == 3:
            word.insert(5, word[4])  # often impossible for two bodies from r1,r1
        log = tmp_path / f"b{seed}.jsonl"
        write_log(log, word, loaded.alphabet)
        res = runner.invoke(app, ["bodies", str(plan), format_word(word), "--bodies", "2",
                                  "--initial", "r1,r1", "--question", "together", "--json"])
        doc = json.loads(res.stdout)
        r = site_of(plan, [log], bodies=2, initial="r1,r1", question="together")
        assert r.error is None
        assert r.consistent == doc["consistent"] and r.first_impossible == doc["failed_at"]
        if doc["consistent"]:
            assert r.answer == "{" + ", ".join(str(a) for a in sorted(doc["answer"])) + "}"


def test_unreadable_inputs_are_the_sites_error(tmp_path: Path) -> None:
    plan = example("fig3b")
    r = site_of(plan, [tmp_path / "missing.jsonl"])
    assert r.error is not None and "missing.jsonl" in r.error and r.consistent is None
    r = site_of(tmp_path / "nope.geojson", [tmp_path / "missing.jsonl"])
    assert r.error is not None and "nope.geojson" in r.error
    r = site_of(plan, [walk_log(tmp_path, plan, "l.jsonl", 5, 1)], start="r99")
    assert r.error is not None and "start" in r.error


def test_each_plan_is_decomposed_once_per_process(tmp_path: Path) -> None:
    plan = tmp_path / "plan.geojson"
    # the same plan as an example, but other bytes: a digest no earlier test has seen
    plan.write_text(example("fig7").read_text() + " " * (id(tmp_path) % 97 + 3))
    log = walk_log(tmp_path, plan, "l.jsonl", 20, 1)
    before = decompositions()
    for _ in range(5):
        assert site_of(plan, [log]).error is None
    assert decompositions() == before + 1


def test_homotopy_and_winding_equal_the_cli() -> None:
    plan = example("perfect")
    log = example("batch/logs/garage-loop.jsonl")
    word = format_word(Plan.load(plan).raw_word_from_log(log))
    site = Site(2, "g", plan, (log,), start="4,1")
    r = compute_site(site, "k", file_digest(plan), Options(homotopy=True, winding=True))
    _, classes = cli("homotopy", str(plan), word, "--basepoint", "4,1", "--count", "--json")
    _, winding = cli("winding", str(plan), word, "--basepoint", "4,1", "--json")
    assert r.homotopy_classes == str(classes["count"])
    assert json.loads(r.winding or "null") == winding["vectors"]
