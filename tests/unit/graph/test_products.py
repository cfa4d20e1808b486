"""Products of G for several bodies: codes, the one-body-moves kernel, the materialised product."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamfilter as bf
from beamfilter.errors import BodiesValueError, TooLargeError
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.products import LabelledProduct, OccupancyProduct, body_product
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.simulate_bodies import ring_environment
from strategies import environments


def graph_of(name: str) -> RegionGraph:
    return region_graph(decompose(bf.examples.plan(name).environment))


def brute_moves(g: RegionGraph, config: tuple[int, ...], obs: int) -> set[tuple[int, ...]]:
    """One body moves along one edge of G carrying obs: straight from the edge list."""
    out = set()
    for i, r in enumerate(config):
        for e in g.edges:
            if e.source == r and g.code[e.observation] == obs:
                out.add((*config[:i], e.target, *config[i + 1:]))
    return out


@pytest.mark.parametrize("m,n", [(1, 1), (1, 4), (3, 2), (5, 3), (8, 1), (2, 6)])
def test_sizes_and_codes_are_a_bijection(m: int, n: int) -> None:
    g = region_graph(decompose(ring_environment(m)))
    lab, occ = LabelledProduct(g, n), OccupancyProduct(g, n)
    assert lab.size == m**n
    assert occ.size == math.comb(m + n - 1, n)
    # every assignment once, in lexicographic order
    rows = lab.decode(lab.all_codes())
    assert [tuple(r) for r in rows.tolist()] == list(itertools.product(range(m), repeat=n))
    assert lab.encode(rows).tolist() == list(range(lab.size))
    # every multiset once; decode gives sorted rows and encode inverts it
    rows = occ.decode(occ.all_codes())
    multisets = {tuple(r) for r in rows.tolist()}
    assert multisets == set(itertools.combinations_with_replacement(range(m), n))
    assert (np.diff(rows, axis=1) >= 0).all()
    assert occ.encode(rows).tolist() == list(range(occ.size))
    # encode sorts: any order of the same bodies is the same occupancy
    shuffled = rows[:, ::-1]
    assert occ.encode(shuffled).tolist() == list(range(occ.size))
    counts = occ.counts(occ.all_codes())
    assert (counts.sum(axis=1) == n).all()
    assert occ.encode_counts(counts).tolist() == list(range(occ.size))


@given(environments(max_beams=5), st.integers(1, 3), st.booleans(), st.integers(0, 2**32 - 1))
@settings(max_examples=25)
def test_step_matches_brute_force(env, n: int, labelled: bool, seed: int) -> None:
    g = region_graph(decompose(env))
    p = body_product(g, n, labelled=labelled)
    rng = np.random.default_rng(seed)
    codes = p.normalize(rng.integers(0, p.size, size=min(p.size, 6)))
    rows = [tuple(r) for r in p.decode(codes).tolist()]
    for obs in range(len(g.alphabet)):
        expected = set()
        for r in rows:
            expected |= brute_moves(g, r, obs)
        got = p.step(codes, obs)
        assert (np.diff(got) > 0).all()  # sorted, unique
        got_rows = {tuple(r) for r in p.decode(got).tolist()}
        if labelled:
            assert got_rows == expected
        else:
            assert got_rows == {tuple(sorted(r)) for r in expected}


@given(environments(max_beams=5), st.integers(1, 3), st.integers(0, 2**32 - 1))
@settings(max_examples=25)
def test_counting_commutes_with_moving(env, n: int, seed: int) -> None:
    """Occupancies of the labelled step = unlabelled step of the occupancies."""
    g = region_graph(decompose(env))
    lab, occ = LabelledProduct(g, n), OccupancyProduct(g, n)
    rng = np.random.default_rng(seed)
    codes = lab.normalize(rng.integers(0, lab.size, size=min(lab.size, 5)))
    as_occ = occ.normalize(occ.encode(lab.decode(codes)))
    for obs in range(len(g.alphabet)):
        left = occ.normalize(occ.encode(lab.decode(lab.step(codes, obs))))
        right = occ.step(as_occ, obs)
        assert left.tolist() == right.tolist()


def test_one_body_is_g() -> None:
    g = graph_of("fig1")
    for labelled in (True, False):
        p = body_product(g, 1, labelled=labelled)
        for r in range(g.n_regions):
            for obs in range(len(g.alphabet)):
                got = p.decode(p.step(p.encode([[r]]), obs))[:, 0].tolist()
                assert got == list(g.successors(r, obs))


def test_edges_are_the_product_graph() -> None:
    g = graph_of("fig11")
    for labelled in (True, False):
        p = body_product(g, 2, labelled=labelled)
        src, dst, obs = p.edges()
        got = set(zip(src.tolist(), dst.tolist(), obs.tolist(), strict=True))
        assert len(got) == len(src)
        expected = set()
        for code, row in enumerate(p.decode(p.all_codes()).tolist()):
            for y in range(len(g.alphabet)):
                for new in brute_moves(g, tuple(row), y):
                    expected.add((code, int(p.encode([list(new)])[0]), y))
        assert got == expected
    # Fig. 11: two beams around every room, each crossable by either body
    assert len(LabelledProduct(g, 2).edges()[0]) == 9 * 2 * 2


def test_self_loops_keep_the_configuration() -> None:
    # a ring cut by one beam is one room with a beam from it to itself (self-loops in G)
    g = region_graph(decompose(ring_environment(1)))
    assert g.n_regions == 1 and all(e.source == e.target for e in g.edges)
    for labelled in (True, False):
        p = body_product(g, 3, labelled=labelled)
        assert p.step(p.all_codes(), "a").tolist() == [0]


def test_too_large_and_caps() -> None:
    g = region_graph(decompose(ring_environment(3)))
    with pytest.raises(TooLargeError, match="40 labelled bodies in 3 regions"):
        LabelledProduct(g, 40)
    assert OccupancyProduct(g, 40).size == math.comb(42, 40)
    big = region_graph(decompose(ring_environment(40)))
    with pytest.raises(TooLargeError, match="unlabelled"):
        OccupancyProduct(big, 40)
    p = LabelledProduct(g, 4, max_configurations=10)
    with pytest.raises(TooLargeError, match="cap of 10"):
        p.all_codes()
    codes = p.normalize(range(9))
    with pytest.raises(TooLargeError):
        p.step(codes, "a")


def test_bad_arguments() -> None:
    g = region_graph(decompose(ring_environment(3)))
    p = LabelledProduct(g, 2)
    for bad in (0, -1, True, 1.5):
        with pytest.raises(BodiesValueError, match="positive integer"):
            LabelledProduct(g, bad)  # type: ignore[arg-type]
    with pytest.raises(BodiesValueError, match="unknown observation 'z'"):
        p.step(p.all_codes(), "z")
    with pytest.raises(BodiesValueError, match="out of range"):
        p.step(p.all_codes(), 7)
    with pytest.raises(BodiesValueError, match="region index 3"):
        p.encode([[0, 3]])
    with pytest.raises(BodiesValueError, match="rows of 2"):
        p.encode([[0, 1, 2]])
    with pytest.raises(BodiesValueError, match="code 9"):
        p.normalize([9])
    occ = OccupancyProduct(g, 2)
    with pytest.raises(BodiesValueError, match="has 3 bodies"):
        occ.encode_counts([[1, 1, 1]])
    assert p.step(np.zeros(0, np.int64), "a").tolist() == []


@pytest.mark.parametrize("m,n,k", [(3, 2, 40), (10, 6, 50), (10, 6, 200_000), (30, 12, 1000)])
def test_unique_matches_numpy(m: int, n: int, k: int) -> None:
    # dense codes take the bitmap path, sparse ones the sort path; both must equal np.unique
    p = LabelledProduct(region_graph(decompose(ring_environment(m))), n)
    codes = np.random.default_rng(k).integers(0, min(p.size, 10 * k), size=k)
    assert p.unique(codes).tolist() == np.unique(codes).tolist()
    with pytest.raises(BodiesValueError):
        p.normalize([-1, 0])
