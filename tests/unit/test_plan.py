"""The Plan (beamfilter.plan) and the shipped examples (beamfilter.examples)."""

from __future__ import annotations

import dataclasses
import io
import json
import sys
from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import beamfilter as bf
import beamfilter.plan as plan_module
from beamfilter.errors import (
    BeamfilterError,
    ExampleError,
    InvalidEnvironmentError,
    ParseError,
    PlanError,
)
from beamfilter.plan import Plan
from beamfilter.simulate import simulate

ROOT_EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


# --------------------------------------------------------------------------------------------
# loading


def test_load_takes_a_path_text_mapping_stream_or_stdin(monkeypatch: pytest.MonkeyPatch) -> None:
    file = bf.examples.path("fig3b")
    text = file.read_text(encoding="utf-8")
    monkeypatch.setattr(sys, "stdin", io.StringIO(text))
    plans = [Plan.load(str(file)), Plan.load(file), Plan.load(text), Plan.load(json.loads(text)),
             Plan.load(io.StringIO(text)), Plan.load("-")]
    assert {len(p.decomposition.regions) for p in plans} == {8}
    assert [p.title for p in plans] == ["fig3b.geojson", "fig3b.geojson", "environment",
                                        "environment", "environment", "standard input"]
    assert plans[0].name == str(file) and plans[5].name == "-"


def test_a_missing_file_or_a_bad_environment_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(InvalidEnvironmentError, match=r"'nowhere\.geojson' does not exist"):
        Plan.load("nowhere.geojson")
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", "id": "z", '
                   '"properties": {"kind": "beam"}, "geometry": {"type": "LineString", '
                   '"coordinates": [[0, 0], [0, 0]]}}]}')
    with pytest.raises(InvalidEnvironmentError, match="'z'"):
        Plan.load(bad)


def test_the_environment_is_validated_on_construction() -> None:
    from beamfilter.environment import Beam, Environment

    raw = Environment(beams=(Beam("a", (0, 0), (0, 0), label="a"),))
    with pytest.raises(InvalidEnvironmentError):
        Plan(raw)


def test_a_plan_is_frozen_and_compared_by_identity() -> None:
    a, b = bf.examples.plan("fig7"), bf.examples.plan("fig7")
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.name = "other"  # type: ignore[misc]
    assert a != b and len({a, b}) == 2  # usable as keys of a per-plan cache


# --------------------------------------------------------------------------------------------
# caching


def test_everything_is_computed_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[object] = []
    real = plan_module.decompose

    def counting(env: object) -> object:
        calls.append(env)
        return real(env)  # type: ignore[arg-type]

    monkeypatch.setattr(plan_module, "decompose", counting)
    plan = bf.examples.plan("fig4")
    for _ in range(3):
        _ = plan.graph, plan.decomposition, plan.alphabet, plan.pairs, plan.paired_environment
    assert len(calls) == 1  # a paired plan is decomposed once: its paired environment
    assert calls[0] is plan.paired_environment
    assert plan.graph.decomposition is plan.decomposition
    assert plan.graph is plan.graph and plan.alphabet is plan.alphabet
    _ = plan.beams_decomposition, plan.beams_decomposition
    assert len(calls) == 2  # the beams as a body meets them, only when asked for
    plain = bf.examples.plan("fig7")
    assert plain.beams_decomposition is plain.decomposition
    assert plain.paired_environment is plain.environment and not plain.paired


# --------------------------------------------------------------------------------------------
# words


def test_words_follow_the_pair_convention() -> None:
    plan = bf.examples.plan("fig4")  # pair a|b, a first in the file; c, d unpaired
    assert [str(o) for o in plan.word("a b")] == ["a"]
    assert [str(o) for o in plan.word("b a")] == ["a'"]
    assert [str(o) for o in plan.word("d a b c b a d")] == ["d", "a", "c", "a'", "d"]
    assert plan.raw_word("a b") == plan.raw_word(["a", "b"])
    assert [str(o) for o in plan.word(plan.raw_word("b a"))] == ["a'"]
    # the plan's graph speaks the paired alphabet, its words the beams' own labels
    assert sorted(str(o) for o in plan.graph.alphabet) == ["a", "a'", "c", "d"]
    assert sorted(plan.alphabet.directed) == ["a", "b", "c", "d"]
    with pytest.raises(ParseError, match="half crossing"):
        plan.word("a a")
    assert plan.word("a a", bounce=True) == ()
    with pytest.raises(ParseError, match="unknown beam label"):
        plan.word("a b e")


def test_words_from_logs_are_paired_too(tmp_path: Path) -> None:
    plan = bf.examples.plan("fig4")
    log = tmp_path / "doorway.jsonl"
    log.write_text("".join(json.dumps({"label": x, "seq": i}) + "\n"
                           for i, x in enumerate(["d", "a", "b", "b", "a"])))
    assert [str(o) for o in plan.word_from_log(log)] == ["d", "a", "a'"]
    assert [str(o) for o in plan.raw_word_from_log(log)] == ["d", "a", "b", "b", "a"]
    with pytest.raises(PlanError, match="unknown log format"):
        plan.word_from_log(log, "xml")


def test_a_plan_without_pairs_keeps_its_words() -> None:
    plan = bf.examples.plan("fig3b")
    q = plan.query("a b c b")
    assert q.word == q.raw and q.pairing.sources == (0, 1, 2, 3)
    assert q.filter().states == bf.RegionFilter(plan.graph).run(q.word).states


# --------------------------------------------------------------------------------------------
# initial regions and bounce


def test_initial_regions_from_ids_or_a_point() -> None:
    plan = bf.examples.plan("fig4")
    assert plan.initial_regions() is None
    assert plan.initial_regions("r3,r1") == (2, 0) == plan.initial_regions(["r3", "r1"])
    x, y = plan.decomposition.regions[2].sample
    assert plan.initial_regions(start=(x, y)) == (2,)
    with pytest.raises(BeamfilterError, match="r4"):
        plan.initial_regions("r4")  # the strip between a and b is no region of a paired plan
    with pytest.raises(PlanError, match="not both"):
        plan.initial_regions("r1", (1, 1))
    with pytest.raises(PlanError, match="no initial region"):
        plan.initial_regions(" , ")
    with pytest.raises(bf.LocationError):
        plan.initial_regions(start=(2, 1))  # on beam d


def test_bounce_never_turns_a_pair_crossing_into_a_stay() -> None:
    plan = bf.examples.plan("fig4")
    assert plan.bounce_labels(False) is False
    assert plan.bounce_labels(True) == frozenset({"c", "d"})
    start = plan.decomposition.regions[1].sample  # r2: between d and the obstacle's west side
    crossed = plan.query("a b", start=start, bounce=True).filter()
    assert crossed.final.ids == ("r3",)  # a completed a b crossed both beams: no bounce
    stayed = plan.query("d", start=start, bounce=True).filter()
    assert stayed.final.ids == ("r1", "r2")  # d may have been a bounce


# --------------------------------------------------------------------------------------------
# ground truth: simulated bodies in the plan as the beams are (docs/environments.md)


@settings(max_examples=25)
@given(seed=st.integers(0, 10_000), steps=st.integers(1, 14))
def test_filtering_a_paired_plan_contains_the_truth(seed: int, steps: int) -> None:
    """A body moved through the two member beams (not the paired model): pairing its raw word
    and filtering over the plan's graph keeps the region where it really is after each
    completed crossing, located in the paired decomposition by its geometry alone."""
    plan = PAIRED
    raw_d = plan.beams_decomposition
    sim = simulate(raw_d, steps, seed=seed)
    strip = {r.id for r in raw_d.regions if 5.9 < r.sample[0] < 6.1}
    assume(sim.regions[0] not in strip)
    q = plan.query(sim.word, bounce=True)  # a body may cross one member and come back

    def truth(raw_region: str) -> str:
        r = raw_d.regions[raw_d.index_of(raw_region)]
        return plan.decomposition.locate(*r.sample).id

    states = q.filter().states
    assert truth(sim.regions[0]) in states[0].ids
    for i, source in enumerate(q.pairing.sources):
        assert truth(sim.regions[source + 1]) in states[i + 1].ids


PAIRED = bf.examples.plan("fig4")


# --------------------------------------------------------------------------------------------
# the shipped examples


def test_examples_are_the_repository_examples_folder() -> None:
    shipped = {p.name for p in bf.examples.path("fig3b").parent.glob("*.geojson")}
    assert {f"{n}.geojson" for n in bf.examples.names()} == shipped
    in_repo = {p.name for p in ROOT_EXAMPLES.glob("*.geojson")}
    assert in_repo == shipped  # examples/ at the root shows the very same files
    assert ROOT_EXAMPLES.resolve() == bf.examples.path("fig3b").parent.resolve()


def test_every_shipped_plan_loads() -> None:
    for name in bf.examples.names():
        plan = bf.examples.plan(name)
        assert plan.title == f"{name}.geojson" and plan.decomposition.regions


def test_other_shipped_files_and_bad_names() -> None:
    assert bf.examples.path("fig3b_log.csv").is_file()
    assert bf.examples.path("batch/manifest.csv").is_file()
    for bad in ("fig99", "../pyproject.toml", "/etc/passwd", "__init__"):
        with pytest.raises(ExampleError):
            bf.examples.path(bad)
    with pytest.raises(LookupError, match="plans: ambiguous"):
        bf.examples.plan("nope")


def test_the_wheel_ships_every_example_file() -> None:
    """pyproject's package data must cover every shipped example (a file left out would be
    missing for ``pip install beamfilter`` users only)."""
    import glob
    import tomllib

    config = tomllib.loads((ROOT_EXAMPLES.parent / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["beamfilter"]
    package = bf.examples.path("fig3b").parent.parent
    files = [p.relative_to(package).as_posix() for p in (package / "examples").rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".py"]
    assert len(files) > 20
    # expanded as setuptools expands them: "*" stops at a folder
    shipped = {f for pat in patterns for f in glob.glob(pat, root_dir=package)}
    assert [f for f in files if f not in shipped] == []
