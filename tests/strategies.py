"""Shared hypothesis strategies: random valid environments (see beamfilter.testing).

Import as ``from strategies import environments`` (tests/conftest.py puts this folder on the path).
Environments are drawn from a seed, so hypothesis shrinks towards small seeds rather than small
geometry; the seed is shown in every failure report and reproduces the case exactly.
"""

from __future__ import annotations

from hypothesis import strategies as st

from beamfilter.environment import Environment
from beamfilter.testing import EnvironmentKind, random_environment

__all__ = [
    "ddd_environments",
    "environments",
    "seeds",
    "sufficient_ddd_environments",
    "undirected_environments",
]

seeds = st.integers(min_value=0, max_value=2**31 - 1)


def environments(kind: EnvironmentKind = "general", bounded: bool | None = None,
                 max_obstacles: int = 4, max_beams: int = 7) -> st.SearchStrategy[Environment]:
    """Random valid environments of the given kind; bounded or not at random unless fixed."""
    bounds = st.booleans() if bounded is None else st.just(bounded)
    return st.builds(
        lambda seed, b: random_environment(seed, kind, bounded=b, max_obstacles=max_obstacles,
                                           max_beams=max_beams),
        seeds, bounds)


def ddd_environments(bounded: bool | None = None) -> st.SearchStrategy[Environment]:
    """Disjoint, distinguishable, directed beams (SPEC §2: the paper's DDD case)."""
    return environments("ddd", bounded)


def sufficient_ddd_environments(bounded: bool | None = None) -> st.SearchStrategy[Environment]:
    """DDD beams with every region simply connected (the paper's sufficient collections)."""
    return environments("sufficient_ddd", bounded)


def undirected_environments(bounded: bool | None = None) -> st.SearchStrategy[Environment]:
    """Every beam undirected, labels shared at random (indistinguishable beams)."""
    return environments("undirected", bounded)
