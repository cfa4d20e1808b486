"""The decomposition against the exact arrangement of tests/truth (issue 9's evidence).

Each family draws an exact plan (rational coordinates, incidences exact by construction), hands
the library its float rendering — as drawn, in millimetres, in kilometres and a thousand
kilometres away — and requires, every time, the regions and intervals of the truth (a bijection
regions <-> true faces under which every interval's sides and ends, and every region's enclosed
obstacles, match), with the same region ids in every rendering; or, where the plan breaks the
model or puts features closer than the documented resolution, a clear refusal.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given, settings

import beamfilter as bf
from beamfilter.environment import Environment
from beamfilter.errors import InvalidEnvironmentError
from beamfilter.geometry.decomposition import SAMPLE_CLEARANCE, Decomposition, decompose
from beamfilter.io.geojson import load_environment
from strategies import TRANSFORMS, environments, near_pairs, shallow_plans, vertex_plans
from truth.arrangement import Arrangement, InvalidPlan, arrange
from truth.compare import disagreements, face_of_regions
from truth.plan import ExactPlan, plan_from_environment


def truth_or_none(plan: ExactPlan) -> Arrangement | None:
    try:
        return arrange(plan)
    except InvalidPlan:
        return None


def nearest_beam(truth: Arrangement, pt: tuple[float, float]) -> float:
    """Distance from a point to the nearest beam of the truth (in floats)."""
    x, y = pt
    nearest = math.inf
    for b in truth.plan.beams:
        (px, py), (qx, qy) = (float(c) for c in b.p), (float(c) for c in b.q)
        dx, dy = qx - px, qy - py
        t = min(1.0, max(0.0, ((x - px) * dx + (y - py) * dy) / (dx * dx + dy * dy)))
        nearest = min(nearest, math.hypot(px + t * dx - x, py + t * dy - y))
    return nearest


def check_every_rendering(plan: ExactPlan, truth: Arrangement | None) -> list[Decomposition]:
    """Decompose the plan in every rendering; each must agree with the truth, with the same ids
    (or, when the truth calls the plan invalid, be refused)."""
    ids: list[int] | None = None
    out = []
    for transform in TRANSFORMS:
        env = plan.environment(transform)
        if truth is None:
            with pytest.raises(InvalidEnvironmentError):
                decompose(env)
            continue
        d = decompose(env)
        problems = disagreements(d, truth, transform)
        assert not problems, f"{transform}: " + "; ".join(problems)
        faces, _ = face_of_regions(d, truth, transform)
        if ids is None:
            ids = faces
        assert faces == ids, f"{transform}: region ids moved: {ids} -> {faces}"
        out.append(d)
    return out


@pytest.mark.parametrize("name", sorted(bf.examples.names()))
def test_shipped_examples_agree_with_the_truth(name: str) -> None:
    env = load_environment(bf.examples.path(name))
    truth = arrange(plan_from_environment(env))
    assert disagreements(decompose(env), truth) == []


@given(environments())
def test_random_environments_agree_with_the_truth(env: Environment) -> None:
    truth = arrange(plan_from_environment(env))
    d = decompose(env)
    assert disagreements(d, truth) == []
    # every sample point keeps the documented clearance from every beam of the truth: the
    # resolution-relative SAMPLE_CLEARANCE, or what the region reports when it is thinner
    want = SAMPLE_CLEARANCE * env.diameter
    for r in d.regions:
        assert nearest_beam(truth, r.sample) >= min(want, r.clearance) * (1 - 1e-9), r.id


@settings(max_examples=20)
@given(vertex_plans())
def test_beams_from_vertices_agree_with_the_truth(plan: ExactPlan) -> None:
    check_every_rendering(plan, truth_or_none(plan))


@settings(max_examples=20)
@given(shallow_plans())
def test_beams_at_shallow_angles_agree_with_the_truth(plan: ExactPlan) -> None:
    assume(plan.beams)
    truth = truth_or_none(plan)
    if len(plan.beams) == 1:
        assert truth is not None, "a shallow beam from an edge to its first hit is valid"
    check_every_rendering(plan, truth)  # two beams may overlap: then both must refuse


@settings(max_examples=25)
@given(near_pairs())
def test_near_coincident_beams_are_right_or_refused_naming_both(pair: tuple[ExactPlan, int]
                                                                ) -> None:
    plan, _ = pair
    truth = arrange(plan)
    ids: list[int] | None = None
    for transform in TRANSFORMS:
        try:
            d = decompose(plan.environment(transform))
        except InvalidEnvironmentError as e:
            # a refusal must name both features, never merge or swap them
            assert "n1" in str(e) and "n2" in str(e), str(e)
            continue
        problems = disagreements(d, truth, transform)
        assert not problems, f"{transform}: " + "; ".join(problems)
        faces, _ = face_of_regions(d, truth, transform)
        ids = faces if ids is None else ids
        assert faces == ids, f"{transform}: region ids moved: {ids} -> {faces}"


@settings(max_examples=20)
@given(vertex_plans())
def test_sample_points_are_as_far_from_every_beam_as_each_region_says(plan: ExactPlan) -> None:
    truth = truth_or_none(plan)
    assume(truth is not None)
    d = decompose(plan.environment())
    for r in d.regions:
        # the clearance a region reports is real: no beam of the truth is nearer
        nearest = nearest_beam(truth, r.sample)
        assert r.clearance > 0
        assert nearest >= r.clearance * (1 - 1e-9), (r.id, nearest, r.clearance)
