"""RegionFilter and RegionSet: the filter step of docs/filters.md on hand-made and example
environments."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import beamfilter as bf
from beamfilter.environment import Beam, Environment
from beamfilter.errors import InconsistentWordError, LocationError, ParseError
from beamfilter.filters import FilterError, RegionFilter, RegionSet, encode_word
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation

BOX = ((0, 0), (6, 0), (6, 2), (0, 2))


def corridor(directed: bool = False, same_label: bool = False) -> RegionGraph:
    """r1 | a | r2 | b | r3 along x."""
    b_label = "a" if same_label else "b"
    env = Environment(boundary=BOX, beams=(
        Beam("a", (2, 0), (2, 2), label="a", directed=directed),
        Beam("b", (4, 0), (4, 2), label=b_label, directed=directed)))
    return region_graph(decompose(env))


def reference(g: RegionGraph, initial: set[int], word: list[Observation],
              bounce: bool = False) -> list[set[int]]:
    """The filter straight from docs/filters.md over the edge list (states until the first empty
    one)."""
    states = [set(initial)]
    for y in word:
        nxt = {e.target for e in g.edges if e.source in states[-1] and e.observation == y}
        if bounce:
            nxt |= {e.source for e in g.edges if e.source in states[-1] and e.observation == y}
        states.append(nxt)
        if not nxt:
            break
    return states


def test_regionset_is_an_immutable_hashable_value() -> None:
    s = RegionSet.of(["r3", 0])
    assert s == RegionSet.of([2, 0]) and hash(s) == hash(RegionSet(0b101))
    assert s.ids == ("r1", "r3") and s.indices == (0, 2) and len(s) == 2
    assert {s: 1}[RegionSet.of(["r1", "r3"])] == 1
    assert 2 in s and "r3" in s and "r2" not in s and "x" not in s and None not in s
    with pytest.raises(AttributeError):
        s.mask = 3  # type: ignore[misc]
    assert not RegionSet() and str(s) == "{r1, r3}"
    assert (s - RegionSet.of([0])).ids == ("r3",) and RegionSet.of([0]) <= s
    with pytest.raises(FilterError):
        RegionSet.of(["q1"])


def test_update_is_pure_and_matches_the_paper_rule() -> None:
    g = corridor()
    f = RegionFilter(g)
    start = f.initial
    after = f.update(start, Observation("a"))
    assert start == RegionSet.full(3)
    assert after.ids == ("r1", "r2")
    assert f.update(after, g.code[Observation("b")]).ids == ("r3",)


def test_run_states_and_consistency() -> None:
    g = corridor()
    run = RegionFilter(g, ["r1"]).run("a b b a")
    assert [s.ids for s in run.states] == [("r1",), ("r2",), ("r3",), ("r2",), ("r1",)]
    assert run.consistent and run.failed_at is None and run.final.ids == ("r1",)
    assert [str(o) for o in run.word] == ["a", "b", "b", "a"]


def test_inconsistent_word_reports_first_index_and_last_state() -> None:
    g = corridor()
    run = RegionFilter(g, ["r1"]).run("a b a a")
    # r1 -a-> r2 -b-> r3, and r3 has no beam a
    assert not run.consistent and run.failed_at == 2
    assert run.last_state.ids == ("r3",) and len(run.states) == 3
    assert run.final == RegionSet()
    doc = run.to_json()
    assert doc["failed_at"] == 2 and doc["final"] == [] and doc["steps"][-1]["possible"] == []
    assert doc["last_state"] == {"after": 2, "possible": ["r3"]}
    with pytest.raises(InconsistentWordError) as info:
        RegionFilter(g, ["r1"]).run("a b a a", strict=True)
    assert info.value.index == 2 and info.value.last_state.ids == ("r3",)
    assert info.value.observation == "a"


def test_initial_by_point_ids_and_errors() -> None:
    g = corridor()
    assert RegionFilter.from_point(g, (5, 1)).initial.ids == ("r3",)
    with pytest.raises(LocationError):
        RegionFilter.from_point(g, (2, 1))
    with pytest.raises(ParseError) as info:
        RegionFilter(g, ["r1", "r9"])
    assert info.value.index == 1 and info.value.token == "r9"
    with pytest.raises(FilterError, match="empty"):
        RegionFilter(g, [])


def test_unknown_observations_are_parse_errors() -> None:
    g = corridor()
    f = RegionFilter(g)
    with pytest.raises(ParseError) as info:
        f.run("a b z")
    assert info.value.index == 2 and info.value.token == "z"
    with pytest.raises(ParseError):
        f.update(f.initial, Observation("q"))
    with pytest.raises(ParseError):
        f.update(f.initial, 7)
    with pytest.raises(ParseError) as info2:
        encode_word(g, np.array([0, 1, 5]))
    assert info2.value.index == 2


def test_bounce_lets_a_region_stay_where_a_beam_borders_it() -> None:
    g = corridor(directed=True)
    # beam a points up, so its positive crossing goes from its right (r2) to its left (r1)
    plain = RegionFilter(g, ["r2"]).run("a a")
    assert not plain.consistent and plain.failed_at == 1
    bounced = RegionFilter(g, ["r2"], bounce=True).run("a a")
    assert bounced.consistent
    assert bounced.states[1].ids == ("r1", "r2")
    # r2 still moves to r1 on a, and a bounce keeps a region only where it borders a beam
    # reporting that observation: r3 does not border a
    assert RegionFilter(g, ["r3"], bounce=True).run("a").failed_at == 0


def test_bounce_matches_reference() -> None:
    g = corridor(same_label=True)
    letters = [Observation("a")]
    for word in itertools.product(letters, repeat=4):
        for start in range(3):
            ref = reference(g, {start}, list(word), bounce=True)
            run = RegionFilter(g, [start], bounce=True).run(list(word))
            assert [set(s) for s in run.states] == [s for s in ref if s]


@pytest.mark.parametrize("name", ["fig1", "fig3b", "fig7", "fig11", "unbounded_rays"])
def test_every_short_word_matches_reference(name: str) -> None:
    g = region_graph(decompose(bf.examples.plan(name).environment))
    f = RegionFilter(g)
    for word in itertools.islice(itertools.product(g.alphabet, repeat=3), 400):
        ref = reference(g, set(range(g.n_regions)), list(word))
        run = f.run(list(word))
        assert [set(s) for s in run.states] == [s for s in ref if s]
        assert run.consistent == (len(ref) == len(word) + 1 and bool(ref[-1]))
        code_run = f.run_codes(encode_word(g, list(word)))
        assert code_run.failed_at == run.failed_at and code_run.last_state == run.last_state


def test_run_codes_vectorised_kernel_on_ddd_corridor() -> None:
    g = corridor(directed=True)
    f = RegionFilter(g)
    assert all(f.is_fixing(c) for c in range(len(g.alphabet)))
    word = "a' b' b a a' b' b a"
    codes = encode_word(g, word)
    fast = f.run_codes(codes)
    slow = f.run(word)
    assert fast.regions is not None
    assert [fast.state(i) for i in range(len(codes) + 1)] == list(slow.states)
    broken = np.concatenate([codes, encode_word(g, "a")])
    res = f.run_codes(broken)
    assert res.failed_at == len(codes) and res.last_state.ids == ("r1",)
    assert f.run_codes(encode_word(g, "b")).failed_at is None
    assert RegionFilter(g, ["r1"]).run_codes(encode_word(g, "b")).failed_at == 0
    with pytest.raises(IndexError):
        res.state(len(codes) + 1)


def test_run_codes_general_kernel_keeps_masks() -> None:
    g = corridor(same_label=True)
    f = RegionFilter(g)
    codes = encode_word(g, "a a a")
    res = f.run_codes(codes)
    assert res.regions is None and res.masks is not None
    assert [res.state(i) for i in range(4)] == list(f.run("a a a").states)
    lean = f.run_codes(codes, keep=False)
    assert lean.state(3) == res.state(3)
    with pytest.raises(IndexError):
        lean.state(1)


def test_empty_word() -> None:
    g = corridor()
    run = RegionFilter(g, ["r2"]).run("")
    assert run.states == (RegionSet.of(["r2"]),) and run.consistent
    assert RegionFilter(g).run_codes([]).last_state == RegionSet.full(3)


# --------------------------------------------------------------------------------------------
# Paired beams (docs/filters.md)


def paired_env() -> Environment:
    """Box 10 × 6; the pair x|y splits it at x = 5; z hangs off x on the left; w on the right."""
    from beamfilter.environment import Obstacle

    return Environment(
        boundary=((0, 0), (10, 0), (10, 6), (0, 6)),
        obstacles=(Obstacle("o", ((7, 3.5), (8, 3.5), (8, 4.5), (7, 4.5))),),
        beams=(Beam("x", (4.9, 0), (4.9, 6), label="x", pair="y"),
               Beam("y", (5.1, 0), (5.1, 6), label="y"),
               Beam("z", (0, 3), (4.9, 3), label="z"),
               Beam("w", (5.1, 2), (10, 2), label="w", directed=True)))


def test_paired_environment_replaces_the_pair_by_one_directed_beam() -> None:
    from beamfilter.filters.paired import beam_pairs, paired_environment

    env = paired_env()
    (pair,) = beam_pairs(env)
    assert (pair.first.id, pair.second.id, pair.label) == ("x", "y", "x")
    penv = paired_environment(env)
    assert [b.id for b in penv.beams] == ["x", "z", "w"]
    virtual = penv.beam("x")
    assert virtual.directed and virtual.pair is None
    # the second beam (x = 5.1) is on the virtual beam's left
    (px, py), (qx, qy) = virtual.p, virtual.q
    assert (qx - px) * (3 - py) - (qy - py) * (5.1 - px) > 0
    d_raw, d_pair = decompose(env), decompose(penv)
    assert len(d_raw.regions) == len(d_pair.regions) + 1  # the strip is gone
    # crossing west to east (x then y) is the positive crossing of the virtual beam
    from beamfilter.simulate import polyline_crossings

    east = polyline_crossings(d_pair, [(3, 1), (6, 1)])
    assert [str(c.observation) for c in east] == ["x"]
    raw = polyline_crossings(d_raw, [(3, 1), (6, 1)])
    assert [str(c.observation) for c in raw] == ["x", "y"]
    assert paired_environment(corridor().decomposition.environment).beams == (
        corridor().decomposition.environment.beams)


def test_pair_word_conversions_and_errors() -> None:
    from beamfilter.errors import PairingError
    from beamfilter.filters.paired import pair_word

    env = paired_env()
    pw = pair_word(env, "z x y w w' y x z")
    assert [str(o) for o in pw.word] == ["z", "x", "w", "w'", "x'", "z"]
    assert pw.sources == (0, 2, 3, 4, 6, 7) and pw.unfinished is None
    with pytest.raises(PairingError) as info:
        pair_word(env, "x y y y")
    assert (info.value.index, info.value.token) == (3, "y") and "half crossing" in str(info.value)
    tolerant = pair_word(env, "x y y y", bounce=True)
    assert [str(o) for o in tolerant.word] == ["x"]
    assert [(h.label, h.index, h.back) for h in tolerant.half_crossings] == [("y", 2, 3)]
    with pytest.raises(PairingError, match="between the paired beams") as info2:
        pair_word(env, "x z", bounce=True)
    assert info2.value.index == 1
    ends = pair_word(env, "z x")
    assert [str(o) for o in ends.word] == ["z"] and ends.unfinished is not None
    assert ends.unfinished.index == 1 and ends.to_json()["unfinished"]["label"] == "x"


@pytest.mark.parametrize("seed", range(8))
def test_paired_filter_is_sound_on_simulated_paths(seed: int) -> None:
    from beamfilter.filters.paired import pair_word, paired_environment
    from beamfilter.simulate import simulate

    env = paired_env()
    d_raw = decompose(env)
    d_pair = decompose(paired_environment(env))
    sim = simulate(d_raw, 14, seed=seed)
    pw = pair_word(env, sim.word, bounce=True)
    truth = [d_pair.locate(*d_raw.regions[d_raw.index_of(sim.regions[s + 1])].sample).index
             for s in pw.sources]
    start = d_pair.locate(*sim.path[0]).index
    run = RegionFilter(region_graph(d_pair)).run(pw.word)
    assert run.consistent
    assert start in run.states[0]
    assert all(r in s for s, r in zip(run.states[1:], truth, strict=True))
    if pw.unfinished is None:
        assert d_pair.locate(*sim.path[-1]).index in run.final


def test_fixing_kernel_finds_the_first_failure_at_any_position() -> None:
    from beamfilter.filters.region_filter import _CHUNK, _first_unfollowed_u8

    rng = np.random.default_rng(0)
    table = np.ones(1 << 16, dtype=bool)
    bad_pair = 3 + 256 * 5  # code 3 followed by code 5 is impossible
    table[bad_pair] = False
    k = 2 * _CHUNK * 2 + 7
    base = rng.integers(0, 3, size=k).astype(np.uint8)  # codes 0..2 only: always fine
    assert _first_unfollowed_u8(base, table) is None
    for i in [1, 2, 3, 2 * _CHUNK - 1, 2 * _CHUNK, 2 * _CHUNK + 1, 4 * _CHUNK, k - 1]:
        arr = base.copy()
        arr[i - 1], arr[i] = 3, 5
        later = min(k - 1, i + 11)
        arr[later - 1], arr[later] = 3, 5
        assert _first_unfollowed_u8(arr, table) == i, i


def test_long_ddd_word_through_both_kernels() -> None:
    g = corridor(directed=True)
    f = RegionFilter(g)
    unit = encode_word(g, "a' b' b a")  # r1 → r2 → r3 → r2 → r1 … from r1
    codes = np.tile(unit, 150_001)
    fast = f.run_codes(codes)
    assert fast.consistent and fast.last_state.ids == ("r1",)
    broken = codes.copy()
    broken[400_001] = broken[400_000]  # repeat a crossing of a directed beam: impossible
    res = f.run_codes(broken)
    strided = np.zeros(2 * len(broken), dtype=np.uint8)[::2]
    strided[:] = broken  # not contiguous: the general pair-gather path
    wide = f.run_codes(strided)
    slow = f.run(broken.tolist())
    assert res.failed_at == wide.failed_at == slow.failed_at == 400_001
    assert res.last_state == slow.last_state
