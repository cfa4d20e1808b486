"""The one per-object cache (beamfilter.caching.cached_on): once per owner and arguments, and
gone with its owner."""

from __future__ import annotations

import gc
import weakref
from dataclasses import dataclass

import beamfilter as bf
from beamfilter.caching import cached_on
from beamfilter.filters.tables import transition_tables
from beamfilter.graph.sample_paths import edge_paths


@dataclass(frozen=True, eq=False)
class Owner:
    name: str


def test_built_once_per_owner_build_and_arguments() -> None:
    calls: list[tuple[str, int]] = []

    def build(owner: Owner, k: int) -> list[object]:
        calls.append((owner.name, k))
        return [owner, k]

    def other(owner: Owner, k: int) -> list[object]:
        return [k]

    a, b = Owner("a"), Owner("b")
    first = cached_on(a, build, 1)
    assert cached_on(a, build, 1) is first  # a frozen dataclass holds it too
    assert cached_on(a, build, 2) == [a, 2] and cached_on(b, build, 1) == [b, 1]
    assert cached_on(a, other, 1) == [1]  # another builder, another value
    assert calls == [("a", 1), ("a", 2), ("b", 1)]


def test_a_value_that_refers_to_its_owner_dies_with_it() -> None:
    owner = Owner("x")
    value = cached_on(owner, lambda o: {"owner": o})
    gone = weakref.ref(owner)
    del owner, value
    gc.collect()
    assert gone() is None


def test_equal_graphs_do_not_share_what_is_cached_on_each() -> None:
    g1 = bf.examples.plan("fig7").graph
    g2 = bf.Plan(g1.decomposition.environment).graph
    assert g1 is not g2
    assert transition_tables(g1, False) is transition_tables(g1, False)
    assert transition_tables(g1, False) is not transition_tables(g2, False)
    assert transition_tables(g1, True) is not transition_tables(g1, False)
    assert edge_paths(g1) is edge_paths(g1) and edge_paths(g1) == edge_paths(g2)
