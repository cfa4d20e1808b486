"""Magnus expansion, winding numbers and order-2 invariants, against independent references."""

from __future__ import annotations

import doctest
import time
from collections import defaultdict
from math import comb

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter.topology import magnus
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.magnus import magnus_coefficients, order2_invariants, winding_numbers

GENS = ["o1", "o2", "o3", "o4"]
letter_lists = st.lists(st.tuples(st.sampled_from(GENS), st.sampled_from([1, -1])), max_size=30)
words = letter_lists.map(FreeWord.from_letters)
degrees = st.integers(0, 4)

Series = dict[tuple[str, ...], int]


# --- references -------------------------------------------------------------------------------


def series_mul(a: Series, b: Series, degree: int) -> Series:
    out: defaultdict[tuple[str, ...], int] = defaultdict(int)
    for p, x in a.items():
        for q, y in b.items():
            if len(p) + len(q) <= degree:
                out[p + q] += x * y
    return {k: v for k, v in out.items() if v}


def letter_series(g: str, e: int, degree: int) -> Series:
    if e == 1:
        return {(): 1, (g,): 1} if degree else {(): 1}
    return {(g,) * k: (-1) ** k for k in range(degree + 1)}


def naive_magnus(word: FreeWord, generators: list[str], degree: int) -> Series:
    """Multiply out the letters' series one by one, with full truncated products."""
    result: Series = {(): 1}
    for g, e in word:
        if g in generators:
            result = series_mul(result, letter_series(g, e, degree), degree)
    return result


def collect_mod_gamma3(word: FreeWord, order: list[str]) -> tuple[dict[str, int], dict]:
    """Collect ``word`` as ``Π σ_i^a_i · Π_{i<j} [σ_i, σ_j]^c_ij`` modulo γ3, by bubble sort.

    Swapping adjacent ``x = σ_j^e`` and ``y = σ_i^f`` (``j`` after ``i``) uses
    ``x y = [x, y] y x`` with ``[x, y] ≡ [σ_j, σ_i]^(ef) = [σ_i, σ_j]^(-ef)`` central mod γ3.
    """
    rank = {g: k for k, g in enumerate(order)}
    letters = [(g, e) for g, e in word if g in rank]
    c: defaultdict[tuple[str, str], int] = defaultdict(int)
    swapped = True
    while swapped:
        swapped = False
        for k in range(len(letters) - 1):
            (gj, e), (gi, f) = letters[k], letters[k + 1]
            if rank[gj] > rank[gi]:
                letters[k], letters[k + 1] = letters[k + 1], letters[k]
                c[(gi, gj)] -= e * f
                swapped = True
    a = {g: sum(e for h, e in letters if h == g) for g in order}
    pairs = {(gi, gj): c[(gi, gj)] for k, gi in enumerate(order) for gj in order[k + 1 :]}
    return a, pairs


def matmul3(x: list[list[int]], y: list[list[int]]) -> list[list[int]]:
    return [[sum(x[r][k] * y[k][s] for k in range(3)) for s in range(3)] for r in range(3)]


HEIS = {
    1: [[1, 1, 0], [0, 1, 0], [0, 0, 1]],  # σ_i
    -1: [[1, -1, 0], [0, 1, 0], [0, 0, 1]],
    2: [[1, 0, 0], [0, 1, 1], [0, 0, 1]],  # σ_j
    -2: [[1, 0, 0], [0, 1, -1], [0, 0, 1]],
}


def heisenberg_c(word: FreeWord, gi: str, gj: str) -> int:
    """``c_ij`` read off the integer Heisenberg group, a faithful model of ``F(σ_i, σ_j)/γ3``.

    ``σ_i^a σ_j^b [σ_i, σ_j]^c`` is the matrix with entries ``a``, ``b`` above the diagonal and
    ``ab + c`` in the corner, and other generators go to the identity.
    """
    m = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    for g, e in word:
        if g == gi:
            m = matmul3(m, HEIS[e])
        elif g == gj:
            m = matmul3(m, HEIS[2 * e])
    return m[0][2] - m[0][1] * m[1][2]


def test_references_agree_on_normal_forms():
    # σ1^a σ2^b [σ1, σ2]^c for a few a, b, c, built literally.
    s1, s2 = FreeWord.generator("o1"), FreeWord.generator("o2")
    commutator = s1 * s2 * s1.inverse() * s2.inverse()
    for a in (-2, 0, 3):
        for b in (-1, 0, 2):
            for c in (-2, 0, 1, 3):
                w = s1**a * s2**b * commutator**c
                assert heisenberg_c(w, "o1", "o2") == c
                assert collect_mod_gamma3(w, ["o1", "o2"]) == (
                    {"o1": a, "o2": b},
                    {("o1", "o2"): c},
                )


# --- the paper's example ----------------------------------------------------------------------


def test_paper_fig19_commutator_loop():
    loop = FreeWord.parse("o1 o2 o1^-1 o2^-1")
    assert winding_numbers(loop, ["o1", "o2"]) == {"o1": 0, "o2": 0}
    assert order2_invariants(loop, ["o1", "o2"]) == {("o1", "o2"): 1}
    mu = magnus_coefficients(loop, ["o1", "o2"], 2)
    assert mu == {(): 1, ("o1", "o2"): 1, ("o2", "o1"): -1}


# --- properties -------------------------------------------------------------------------------


@given(words)
def test_order2_matches_heisenberg_and_collection(w):
    c = order2_invariants(w, GENS)
    a_ref, c_ref = collect_mod_gamma3(w, GENS)
    assert c == c_ref
    assert a_ref == winding_numbers(w, GENS)
    for (gi, gj), value in c.items():
        assert value == heisenberg_c(w, gi, gj)


@given(words, st.permutations(GENS))
def test_order2_under_reordering(w, order):
    # Collecting σ_j before σ_i instead: c'_ji = -μ(ij) = μ(ji) - a_i a_j = -c_ij - a_i a_j.
    c, a = order2_invariants(w, GENS), abelianize(w, GENS)
    for (gi, gj), value in order2_invariants(w, order).items():
        assert value == (c[(gi, gj)] if (gi, gj) in c else -c[(gj, gi)] - a[gi] * a[gj])


@given(words, degrees)
def test_matches_naive_series_product(w, degree):
    assert magnus_coefficients(w, GENS, degree) == naive_magnus(w, GENS, degree)


@given(words, words, degrees)
def test_homomorphism(u, v, degree):
    mu, mv = magnus_coefficients(u, GENS, degree), magnus_coefficients(v, GENS, degree)
    assert magnus_coefficients(u * v, GENS, degree) == series_mul(mu, mv, degree)
    assert series_mul(mu, magnus_coefficients(u.inverse(), GENS, degree), degree) == {(): 1}
    assert magnus_coefficients(u * u.inverse(), GENS, degree) == {(): 1}


@given(words)
def test_degree_one_is_abelianization(w):
    mu = magnus_coefficients(w, GENS, 1)
    exponent_sums = abelianize(w, GENS)
    assert {g: mu.get((g,), 0) for g in GENS} == exponent_sums == winding_numbers(w, GENS)


@given(words)
def test_degree_two_shuffle_relations(w):
    # μ(ii) = C(a_i, 2) and μ(ij) + μ(ji) = a_i a_j: the degree-2 part is determined mod c_ij.
    mu, a = magnus_coefficients(w, GENS, 2), abelianize(w, GENS)
    for gi in GENS:
        assert mu.get((gi, gi), 0) == a[gi] * (a[gi] - 1) // 2
        for gj in GENS:
            if gi != gj:
                assert mu.get((gi, gj), 0) + mu.get((gj, gi), 0) == a[gi] * a[gj]


@given(words, st.lists(st.sampled_from(GENS), unique=True), degrees)
def test_unlisted_generators_are_set_to_zero(w, subset, degree):
    full = magnus_coefficients(w, GENS, degree)
    restricted = {k: v for k, v in full.items() if set(k) <= set(subset)}
    assert magnus_coefficients(w, subset, degree) == restricted


@given(words, degrees)
def test_output_is_ordered_by_degree_then_generator_order(w, degree):
    order = ["o3", "o1", "o4", "o2"]
    keys = list(magnus_coefficients(w, order, degree))
    rank = {g: k for k, g in enumerate(order)}
    assert keys == sorted(keys, key=lambda m: (len(m), [rank[g] for g in m]))
    assert keys[0] == ()


@given(words, degrees)
def test_sparse_and_dense_agree(w, degree):
    dense = magnus_coefficients(w, GENS, degree)
    limit = magnus._DENSE_LIMIT
    try:
        magnus._DENSE_LIMIT = 0
        assert magnus_coefficients(w, GENS, degree) == dense
    finally:
        magnus._DENSE_LIMIT = limit


@given(words, degrees)
def test_object_and_int64_agree(w, degree):
    fast = magnus_coefficients(w, GENS, degree)
    limit = magnus._INT64_MAX
    try:
        magnus._INT64_MAX = 0
        assert magnus_coefficients(w, GENS, degree) == fast
    finally:
        magnus._INT64_MAX = limit


# --- powers, exactness, speed -----------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 7, -2, -5])
def test_powers_use_binomial_coefficients(n):
    w = FreeWord.generator("o1") ** n
    mu = magnus_coefficients(w, ["o1"], 6)
    expected = {("o1",) * k: v for k in range(7) if (v := _binom(n, k))}
    assert mu == expected
    assert mu == naive_magnus(w, ["o1"], 6)


def _binom(n: int, k: int) -> int:
    out = 1
    for j in range(k):
        out = out * (n - j) // (j + 1)
    return out


def test_large_coefficients_are_exact():
    n = 100_000
    w = FreeWord.generator("o1") ** n * FreeWord.generator("o2") ** n
    mu = magnus_coefficients(w, ["o1", "o2"], 4)
    assert mu[("o1", "o1", "o2", "o2")] == comb(n, 2) ** 2  # > 2**63
    assert mu[("o1",) * 4] == comb(n, 4)
    assert magnus_coefficients(FreeWord.generator("o1") ** -n, ["o1"], 5)[("o1",) * 5] == -comb(
        n + 4, 5
    )


def test_long_word_is_fast():
    letters = [(GENS[(7 * k * k + k) % 4], 1 if k % 3 else -1) for k in range(20_000)]
    w = FreeWord.from_letters(letters)
    start = time.perf_counter()
    mu = magnus_coefficients(w, GENS, 3)
    assert time.perf_counter() - start < 2.0
    assert {g: mu.get((g,), 0) for g in GENS} == abelianize(w, GENS)


def test_trivial_cases():
    assert magnus_coefficients(FreeWord.identity(), GENS, 3) == {(): 1}
    assert magnus_coefficients(FreeWord.parse("o1 o2"), GENS, 0) == {(): 1}
    assert magnus_coefficients(FreeWord.parse("o1 o2"), [], 3) == {(): 1}
    assert magnus_coefficients(FreeWord.parse("o1"), GENS, 3) == {(): 1, ("o1",): 1}
    assert order2_invariants(FreeWord.parse("o1"), ["o1"]) == {}
    # Deleting o2 merges o1 o1^-1: the projected word is trivial.
    assert magnus_coefficients(FreeWord.parse("o1 o2 o1^-1"), ["o1"], 3) == {(): 1}


def test_gamma3_elements_have_zero_order2_invariants():
    a, b = FreeWord.generator("o1"), FreeWord.generator("o2")

    def comm(x: FreeWord, y: FreeWord) -> FreeWord:
        return x * y * x.inverse() * y.inverse()

    for w in (comm(comm(a, b), a), comm(b, comm(a, b)), comm(comm(a, b), comm(b, a.inverse()))):
        assert order2_invariants(w, ["o1", "o2"]) == {("o1", "o2"): 0}
        assert winding_numbers(w, ["o1", "o2"]) == {"o1": 0, "o2": 0}


def test_errors():
    w = FreeWord.parse("o1 o2")
    with pytest.raises(ValueError, match="degree"):
        magnus_coefficients(w, GENS, -1)
    with pytest.raises(ValueError, match="repeat"):
        magnus_coefficients(w, ["o1", "o1"], 2)
    with pytest.raises(ValueError, match="repeat"):
        order2_invariants(w, ["o1", "o2", "o1"])
    with pytest.raises(ValueError, match="repeat"):
        winding_numbers(w, ["o2", "o2"])
    with pytest.raises(TypeError):
        magnus_coefficients("o1 o2", GENS, 2)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        winding_numbers("o1 o2", GENS)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        magnus_coefficients(w, ["o1", 2], 2)  # type: ignore[list-item]
    with pytest.raises(TypeError):
        magnus_coefficients(w, GENS, 2.0)  # type: ignore[arg-type]


def test_docstring_examples():
    result = doctest.testmod(magnus)
    assert result.attempted > 0
    assert result.failed == 0
