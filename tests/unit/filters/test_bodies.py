"""BodiesFilter: initial specs, steps, runs, inconsistency, trackers and state objects."""

from __future__ import annotations

import itertools
import math

import pytest

import beamfilter as bf
from beamfilter.errors import BodiesSpecError, InconsistentWordError, ParseError, TooLargeError
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.bodies_state import BodiesState
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation


@pytest.fixture(scope="module")
def fig11() -> RegionGraph:
    return bf.examples.plan("fig11").graph


@pytest.fixture(scope="module")
def fig1() -> RegionGraph:
    return bf.examples.plan("fig1").graph


# -- initial specs --------------------------------------------------------------------------------


def test_spec_any_and_together(fig11: RegionGraph) -> None:
    lab = BodiesFilter(fig11, 2, labelled=True)
    occ = BodiesFilter(fig11, 2)
    assert len(lab.initial("any")) == 9 and len(occ.initial("ANY")) == 6
    assert sorted(lab.initial("together").assignments()) == [("r1", "r1"), ("r2", "r2"),
                                                            ("r3", "r3")]
    assert occ.initial(" together ").occupancies() == [{"r1": 2}, {"r2": 2}, {"r3": 2}]
    assert lab.initial() == lab.initial("any")


def test_spec_text_forms(fig11: RegionGraph) -> None:
    lab = BodiesFilter(fig11, 2, labelled=True)
    assert lab.initial("r1,r2").assignments() == [("r1", "r2")]
    assert lab.initial("r2, r1 ; r3 r3").assignments() == [("r2", "r1"), ("r3", "r3")]
    occ = BodiesFilter(fig11, 2)
    # unlabelled: the order of the bodies does not matter
    assert occ.initial("r2,r1;r1,r2") == occ.initial("r1,r2")
    assert occ.initial("r1,r2").occupancies() == [{"r1": 1, "r2": 1}]


def test_spec_python_forms(fig11: RegionGraph) -> None:
    lab = BodiesFilter(fig11, 3, labelled=True)
    assert lab.initial(("r1", 1, "r3")).assignments() == [("r1", "r2", "r3")]
    assert lab.initial([("r1", "r1", "r1"), [2, 2, 2]]).assignments() == [
        ("r1", "r1", "r1"), ("r3", "r3", "r3")]
    # an occupancy means every assignment with those counts: 3!/(2!1!) = 3 of them
    s = lab.initial({"r1": 2, "r3": 1})
    assert sorted(s.assignments()) == sorted(set(itertools.permutations(("r1", "r1", "r3"))))
    both = lab.initial([{"r1": 3}, ("r2", "r3", "r1")])
    assert len(both) == 2
    occ = BodiesFilter(fig11, 3)
    assert occ.initial({0: 1, "r2": 2}).occupancies() == [{"r1": 1, "r2": 2}]
    with pytest.raises(BodiesSpecError, match="different bodies filter"):
        occ.initial(s)
    assert lab.initial(s) is s


@pytest.mark.parametrize("spec,match", [
    ("r1", "gives 1 regions for 2 bodies"),
    ("r1,r2;r1", "alternative 2"),
    ("r1,r9", "unknown region 'r9' \\(regions are r1..r3\\)"),
    ("r1,r1;", "alternative 2 is empty"),
    ("", "alternative 1 is empty"),
    ({"r1": 1}, "holds 1 bodies, not 2"),
    ({"r1": -1, "r2": 3}, "non-negative"),
    ({"r4": 2}, "unknown region 'r4'"),
    ([], "empty"),
    ([("r1", "r1"), 3.5], "neither an assignment nor an occupancy"),
    (("r1", 7), "out of range"),
    (42, "expected a spec string"),
])
def test_spec_errors(fig11: RegionGraph, spec: object, match: str) -> None:
    with pytest.raises(BodiesSpecError, match=match):
        BodiesFilter(fig11, 2, labelled=True).initial(spec)  # type: ignore[arg-type]


def test_initial_too_large() -> None:
    g = bf.examples.plan("fig3b").graph
    bodies = BodiesFilter(g, 6, labelled=True, max_configurations=1000)
    with pytest.raises(TooLargeError, match="cap of 1000"):
        bodies.initial("any")
    small = BodiesFilter(g, 6, labelled=True, max_configurations=math.comb(6, 3) - 1)
    with pytest.raises(TooLargeError, match="occupancy"):
        small.initial({"r1": 3, "r2": 3})  # 20 assignments


# -- filtering ------------------------------------------------------------------------------------


def test_fig11_steps(fig11: RegionGraph) -> None:
    # b separates r1|r2, c separates r1|r3, a separates r2|r3
    lab = BodiesFilter(fig11, 2, labelled=True)
    run = lab.run("b a b", "r1,r1", strict=True)
    assert [sorted(s.assignments()) for s in run.states] == [
        [("r1", "r1")],
        [("r1", "r2"), ("r2", "r1")],
        [("r1", "r3"), ("r3", "r1")],
        [("r2", "r3"), ("r3", "r2")],
    ]
    occ = BodiesFilter(fig11, 2)
    assert [s.occupancies() for s in occ.run("b b", "r1,r1").states] == [
        [{"r1": 2}], [{"r1": 1, "r2": 1}], [{"r1": 2}, {"r2": 2}]]


def test_one_body_agrees_with_region_filter(fig1: RegionGraph) -> None:
    word = "a b d e e e f e"  # the paper's Fig. 1 alphabet
    single = RegionFilter(fig1).run(word)
    for labelled in (True, False):
        run = BodiesFilter(fig1, 1, labelled=labelled).run(word)
        assert run.consistent == single.consistent
        assert [s.possible_regions() for s in run.states] == [s.ids for s in single.states]


def test_inconsistent_word_reports_index_and_last_state(fig11: RegionGraph) -> None:
    bodies = BodiesFilter(fig11, 2)
    run = bodies.run("b c a", "r2,r2")  # r2*2 -b-> r1+r2 -c-> r2+r3 -a-> {r2*2, r3*2}
    assert run.consistent and run.final.occupancies() == [{"r2": 2}, {"r3": 2}]
    bad = bodies.run("a", "r1,r1")  # a separates r2 from r3, where no body is
    assert not bad.consistent and bad.failed_at == 0 and len(bad.final) == 0
    assert str(bad.last_state) == "{r1*2}"
    three = BodiesFilter(fig11, 3)
    with pytest.raises(InconsistentWordError) as info:
        three.run("a", "r1,r1,r1", strict=True)
    assert info.value.index == 0 and info.value.last_state == three.initial("r1,r1,r1")
    assert "observation 1 (a)" in str(info.value)  # the message counts from 1, index from 0


def test_inconsistent_after_some_steps() -> None:
    # a corridor left | right cut by one directed beam: a' goes left to right, a back
    from beamfilter.environment import Beam, Environment

    env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
                      beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    g = region_graph(decompose(env))
    left = g.decomposition.locate(1, 1).id
    right = g.decomposition.locate(3, 1).id
    bodies = BodiesFilter(g, 2, labelled=True)
    start = f"{left},{left}"
    assert sorted(bodies.final("a'", start).assignments()) == [(left, right), (right, left)]
    run = bodies.run("a' a a a'", start)
    # a' sends one body right, a brings it back: nobody is right of the beam for the second a
    assert not run.consistent and run.failed_at == 2 and len(run.states) == 3
    assert run.last_state.assignments() == [(left, left)]
    assert run.states[1] == bodies.final("a'", start)
    tracker = bodies.tracker(start)
    for y in ("a'", "a"):
        tracker.update(y)
    with pytest.raises(InconsistentWordError) as info:
        tracker.update("a")
    assert info.value.index == 2 and info.value.last_state == run.last_state
    assert tracker.index == 2 and tracker.state == run.last_state
    tracker.update("a'")  # the tracker goes on after the report
    assert tracker.index == 3


def test_words_in_every_form(fig11: RegionGraph) -> None:
    bodies = BodiesFilter(fig11, 2)
    a = bodies.final("bac", "r1,r1")
    assert bodies.final(["b", "a", "c"], "r1,r1") == a
    assert bodies.final([Observation("b"), Observation("a"), Observation("c")], "r1,r1") == a
    with pytest.raises(ParseError, match="position 2") as bad:  # 'z', the second token
        bodies.run("b z", "r1,r1")
    assert bad.value.index == 1
    with pytest.raises(ParseError):
        bodies.run([1, 2], "r1,r1")  # type: ignore[list-item]


# -- states ---------------------------------------------------------------------------------------


def test_state_value_semantics(fig11: RegionGraph) -> None:
    lab = BodiesFilter(fig11, 2, labelled=True)
    s = lab.initial("r1,r2;r3,r3")
    t = lab.initial("r3,r3;r1,r2")
    assert s == t and hash(s) == hash(t) and {s: 1}[t] == 1
    assert s != lab.initial("r1,r2")
    assert s != BodiesFilter(fig11, 2).initial("r1,r2;r3,r3")  # a different product
    with pytest.raises(ValueError):
        s.codes[0] = 5  # read-only: states are values
    assert ("r1", "r2") in s and (0, 1) in s and ("r2", "r1") not in s
    assert {"r1": 1, "r2": 1} in s and {"r2": 2} not in s and "r1" not in s
    assert ("r1",) not in s and ("r9", "r1") not in s
    assert s.possible_regions() == ("r1", "r2", "r3")
    assert s.possible_regions(0) == ("r1", "r3") and s.possible_regions(1) == ("r2", "r3")
    with pytest.raises(Exception, match="out of range"):
        s.possible_regions(2)
    with pytest.raises(Exception, match="no identity"):
        BodiesFilter(fig11, 2).initial("any").possible_regions(0)


def test_state_json_and_text(fig11: RegionGraph) -> None:
    lab = BodiesFilter(fig11, 2, labelled=True)
    doc = lab.initial("r1,r2;r3,r3").to_json()
    assert doc == {"labelled": True, "bodies": 2, "size": 2,
                   "assignments": [["r1", "r2"], ["r3", "r3"]], "truncated": False}
    occ = BodiesFilter(fig11, 2)
    doc = occ.initial("any").to_json(limit=2)
    assert doc["size"] == 6 and len(doc["occupancies"]) == 2 and doc["truncated"]
    assert all(sum(o.values()) == 2 for o in doc["occupancies"])
    text = str(lab.initial("any"))
    assert text.startswith("{(r1, r1), ") and text.endswith("… (9 in all)}")
    assert "9 assignments" in repr(lab.initial("any"))
    run = occ.run("a", "r1,r1")
    j = run.to_json()
    assert j["consistent"] is False and j["failed_at"] == 0
    assert j["steps"] == [{"observation": "a", "size": 0}]
    assert j["last_state"]["after"] == 0 and j["last_state"]["occupancies"] == [{"r1": 2}]
    assert j["final"]["size"] == 0


def test_state_from_codes(fig11: RegionGraph) -> None:
    bodies = BodiesFilter(fig11, 2, labelled=True)
    assert bodies.state([8, 0, 8]).assignments() == [("r1", "r1"), ("r3", "r3")]
    assert isinstance(bodies.step(bodies.state([0]), "b"), BodiesState)
    assert "2 labelled bodies" in repr(bodies)
