"""The noding's fast match of pieces to features (issue 11) against its geometric match.

GEOS hands back the noded pieces in input order; :func:`_provenance_in_order` reads the features
off that order and checks the guess in full. Wherever it answers, the answer must be the one the
geometric match (each piece's middle against every input segment) gives, or the plan must be
refused all the same.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamfilter.geometry.noding as noding
from beamfilter.environment import Beam, Environment, validate
from beamfilter.errors import InvalidEnvironmentError
from strategies import TRANSFORMS, environments, near_pairs, shallow_plans, vertex_plans
from truth.plan import ExactPlan


def _spy(monkeypatch: pytest.MonkeyPatch, name: str, log: list[Any]) -> None:
    real: Callable[..., Any] = getattr(noding, name)

    def spy(*args: Any) -> Any:
        out = real(*args)
        log.append((args, out))
        return out

    monkeypatch.setattr(noding, name, spy)


def check_matches(env: Environment, monkeypatch: pytest.MonkeyPatch) -> bool | None:
    """Validate ``env``; where the fast match answered, compare it with the geometric one.
    Returns whether it answered (``None``: no noding was reached)."""
    env = env.original if env.original is not None else env  # as drawn, not yet noded
    shorts: list[Any] = []
    guesses: list[Any] = []
    with monkeypatch.context() as m:
        _spy(m, "_check_short", shorts)
        _spy(m, "_provenance_in_order", guesses)
        try:
            validate(env)
            refused = False
        except InvalidEnvironmentError:
            refused = True
    if not guesses:
        return None
    (pieces, lines, _, names), _ = shorts[-1]
    args, fast = guesses[-1]
    if fast is None:
        return False
    try:
        slow = noding._provenance(pieces, lines, args[-1], names)
    except InvalidEnvironmentError:
        assert refused, "the geometric match refuses what the fast one let through"
        return True
    assert fast.tolist() == slow.tolist()
    return True


@settings(max_examples=60, deadline=None)
@given(environments(max_obstacles=4, max_beams=9))
def test_fast_match_is_the_geometric_one_on_random_plans(env: Environment) -> None:
    with pytest.MonkeyPatch.context() as m:
        assert check_matches(env, m) is not False  # GEOS's order holds on every valid plan


@settings(max_examples=60, deadline=None)
@given(st.one_of(vertex_plans(), shallow_plans(), near_pairs().map(lambda pk: pk[0])),
       st.sampled_from(TRANSFORMS))
def test_fast_match_is_the_geometric_one_on_exact_plan_families(plan: ExactPlan,
                                                                transform: Any) -> None:
    with pytest.MonkeyPatch.context() as m:
        check_matches(plan.environment(transform), m)


def test_overlapping_beams_are_named_by_the_geometric_match(
        monkeypatch: pytest.MonkeyPatch) -> None:
    box = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0))
    env = Environment(boundary=box, beams=(Beam("a", (1, 5), (6, 5), label="a"),
                                           Beam("b", (4, 5), (9, 5), label="b")))
    with pytest.raises(InvalidEnvironmentError, match="overlaps beam 'a'"):
        validate(env)
    # a beam nearly along another, closer than the matching tolerance: still refused, naming both
    tol = validate(Environment(boundary=box)).resolution
    env = Environment(boundary=box, beams=(
        Beam("a", (1, 5), (9, 5), label="a"), Beam("b", (2, 5 + 1e-4 * tol), (8, 5), label="b")))
    with pytest.raises(InvalidEnvironmentError, match=r"'b'.*'a'|'a'.*'b'"):
        validate(env)


def test_dense_plan_takes_the_fast_match(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    beams = tuple(Beam(f"b{k}", tuple(rng.uniform(0.5, 9.5, 2).tolist()),  # type: ignore[arg-type]
                       tuple(rng.uniform(0.5, 9.5, 2).tolist()), label="x")  # type: ignore[arg-type]
                  for k in range(80))
    env = Environment(boundary=((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)), beams=beams)
    assert check_matches(env, monkeypatch) is True
