"""Winding vectors and Magnus invariants of all walks, against the classes one by one."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_homotopy_set import GENS, brute, layered

from beamfilter.errors import TooLargeError, WindingError
from beamfilter.topology import winding as winding_module
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.magnus import magnus_coefficients, order2_invariants
from beamfilter.topology.walks import WalkLayers
from beamfilter.topology.winding import (
    MAX_MONOMIALS,
    MagnusSpace,
    invariant_set,
    magnus_series_set,
    winding_vector_set,
    word_invariants,
)


@given(layered())
def test_winding_vectors_are_the_abelianised_classes(w: WalkLayers) -> None:
    expect = sorted({tuple(abelianize(c, GENS).values()) for c in brute(w)})
    assert winding_vector_set(w) == expect


@given(layered(), st.permutations(GENS).map(lambda p: tuple(p[:2])))
def test_winding_vectors_over_some_generators(w: WalkLayers, gens: tuple[str, ...]) -> None:
    expect = sorted({tuple(abelianize(c, gens).values()) for c in brute(w)})
    assert winding_vector_set(w, gens) == expect


@given(layered())
def test_python_fallback_gives_the_same_vectors(w: WalkLayers) -> None:
    packed = winding_vector_set(w)
    saved = winding_module._INT64_SAFE
    winding_module._INT64_SAFE = 0  # forces the set-of-tuples path
    try:
        assert winding_vector_set(w) == packed
    finally:
        winding_module._INT64_SAFE = saved


@given(layered(max_steps=4), st.integers(1, 3))
def test_magnus_series_are_those_of_the_classes(w: WalkLayers, degree: int) -> None:
    space, series = magnus_series_set(w, degree)
    expect = set()
    for c in brute(w):
        coeffs = magnus_coefficients(c, GENS, degree)
        expect.add(tuple(coeffs.get(m, 0) for m in space.monomials))
    assert series == sorted(expect)


@given(layered(max_steps=3))
def test_magnus_object_fallback_agrees(w: WalkLayers) -> None:
    _, fast = magnus_series_set(w, 2)
    saved = winding_module._INT64_SAFE
    winding_module._INT64_SAFE = 0  # forces exact Python integers
    try:
        assert magnus_series_set(w, 2)[1] == fast
    finally:
        winding_module._INT64_SAFE = saved


@given(layered(max_steps=4))
def test_invariant_set_matches_order2_of_each_class(w: WalkLayers) -> None:
    expect = {(tuple(abelianize(c, GENS).values()),
               tuple(order2_invariants(c, GENS).values())) for c in brute(w)}
    got = invariant_set(w, 2)
    assert len(got) == len(expect)
    assert {(tuple(i["winding"].values()), tuple(i["order2"].values())) for i in got} == expect
    assert all(list(i["order2"]) == ["a b", "a c", "b c"] for i in got)


def test_fig19_commutator() -> None:
    fig19 = FreeWord.parse("o1 o2 o1^-1 o2^-1")
    inv = word_invariants(fig19, ("o1", "o2"), order=2)
    assert inv == {"winding": {"o1": 0, "o2": 0}, "order2": {"o1 o2": 1}}
    # the inverse loop winds the other way at order 2, and the order of generators matters
    assert word_invariants(fig19.inverse(), ("o1", "o2"))["order2"] == {"o1 o2": -1}
    assert word_invariants(fig19, ("o2", "o1"))["order2"] == {"o2 o1": -1}


def test_order3_lists_every_nonzero_coefficient() -> None:
    w = FreeWord.parse("o1 o2 o1^-1 o2^-1")
    inv = word_invariants(w, ("o1", "o2"), order=3)
    mu = magnus_coefficients(w, ("o1", "o2"), 3)
    assert inv["magnus"] == {" ".join(m): c for m, c in mu.items() if m}


def test_space_left_map_is_left_multiplication() -> None:
    space = MagnusSpace(("x", "y"), 3)
    u, v = FreeWord.parse("x y^-1 x"), FreeWord.parse("y y x^-1")
    a, s = space.series(u), space.series(v)
    product = space.left_map(a) @ list(s) + list(a)
    assert tuple(int(c) for c in product) == space.series(u * v)


def test_bad_orders() -> None:
    with pytest.raises(WindingError):
        MagnusSpace(("x",), 0)
    with pytest.raises(WindingError):
        word_invariants(FreeWord.identity(), ("x",), order=0)


def test_empty_walks() -> None:
    one = FreeWord.identity()
    w = WalkLayers.build(("a",), (one,), [[(0, 1, 0)]], {0: one}, {0: one})
    assert winding_vector_set(w) == []
    assert magnus_series_set(w, 2)[1] == []
    assert invariant_set(w, 2) == []


def test_winding_of_long_walks_is_exact() -> None:
    # 60 steps each reading a, b or nothing: exactly the (i, j) with i, j >= 0, i + j <= 60
    a, b, one = FreeWord.parse("a"), FreeWord.parse("b"), FreeWord.identity()
    w = WalkLayers.build(("a", "b"), (a, b, one), [[(0, 0, 0), (0, 0, 1), (0, 0, 2)]] * 60,
                         {0: one}, {0: one})
    vecs = winding_vector_set(w)
    assert len(vecs) == 61 * 62 // 2
    assert (60, 0) in vecs and (30, 30) in vecs and (31, 30) not in vecs


def test_too_large_a_magnus_space_is_refused_up_front() -> None:
    with pytest.raises(TooLargeError, match="order 8 over 4 generators") as info:
        MagnusSpace(("a", "b", "c", "d"), 8)
    assert (info.value.count, info.value.cap) == (sum(4**k for k in range(1, 9)), MAX_MONOMIALS)
    with pytest.raises(TooLargeError, match="order 10000 over 3 generators: more than 1024"):
        MagnusSpace(("a", "b", "c"), 10_000)


def test_high_orders_work_over_the_generators_that_occur() -> None:
    # o3 occurs nowhere: its coefficients are 0, and leaving it out keeps the space small
    one, c = FreeWord.identity(), FreeWord.parse("o1 o2 o1^-1 o2^-1")
    gens = ("o1", "o2", "o3")
    w = WalkLayers.build(gens, (c, one), [[(0, 0, 0), (0, 0, 1)]], {0: one}, {0: one})
    got = invariant_set(w, 9)
    assert len(got) == 2
    for inv, klass in zip(got, [one, c], strict=True):
        assert inv == word_invariants(klass, gens, 9)
        mu = magnus_coefficients(klass, gens, 9)
        assert inv.get("magnus", {}) == {" ".join(m): x for m, x in mu.items() if m and x}
        assert list(inv["winding"]) == list(gens)
