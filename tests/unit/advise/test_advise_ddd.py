"""goal ddd: own labels for beams that share one, a parallel pair beside each undirected beam."""

from __future__ import annotations

import json
import math
from pathlib import Path

from beamfilter import examples
from beamfilter.advise import advise
from beamfilter.filters.paired import pair_word, paired_environment
from beamfilter.geometry.decomposition import decompose
from beamfilter.io.geojson import load_environment


def test_undirected_beam_gets_a_parallel_pair_reaching_the_same_walls() -> None:
    env = examples.plan("fig7").environment
    advice = advise(env, "ddd")
    [pair] = advice.added
    b = env.beam("b")
    new = pair.beam
    assert new.pair == "b" and not new.directed
    # parallel and close beside b, spanning the same wall-to-wall extent
    bx, by = b.direction
    nx, ny = new.direction
    assert abs(bx * ny - by * nx) < 1e-9
    assert 0 < math.dist(b.p, new.p) < 0.1
    assert abs(abs(new.p[1] - new.q[1]) - abs(b.p[1] - b.q[1])) < 1e-6
    virtual = paired_environment(advice.environment)
    assert all(v.directed for v in virtual.beams)
    assert advice.achieved.startswith("distinguishable and directed")
    # the crossing of a and b is reported, not "fixed"
    assert any("not disjoint" in n for n in advice.notes)


def test_crossing_the_pair_reads_as_one_directed_crossing() -> None:
    advice = advise(examples.plan("fig7"), "ddd")
    new = advice.added[0].beam.label
    plan = advice.environment
    forward = pair_word(plan, f"b {new}")
    backward = pair_word(plan, f"{new} b")
    assert [str(o) for o in forward.word] != [str(o) for o in backward.word]


def test_shared_labels_get_their_own(tmp_path: Path) -> None:
    raw = json.loads(examples.path("fig3b").read_text())
    env = load_environment(raw)
    advice = advise(env, "ddd")
    assert set(advice.relabeled) == {"b2", "c2", "a2"}
    out = advice.to_geojson(raw)
    by_id = {f["id"]: f for f in out["features"]}
    assert by_id["b2"]["properties"]["was_label"] == "b"
    assert by_id["b2"]["properties"]["label"] == advice.relabeled["b2"]
    plan = load_environment(out)
    labels = [b.label for b in paired_environment(plan).beams]
    assert len(labels) == len(set(labels))
    assert all(b.directed for b in paired_environment(plan).beams)
    assert len(decompose(plan).regions) >= 8


def test_ddd_plan_is_already_met() -> None:
    advice = advise(examples.plan("perfect"), "ddd")
    assert advice.already_met and not advice.added and not advice.relabeled


def test_rays_get_ray_partners() -> None:
    advice = advise(examples.plan("unbounded_rays"), "ddd")
    partner = next(a.beam for a in advice.added if a.beam.pair == "b")
    assert partner.ray
