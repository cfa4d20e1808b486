"""The region graph G: parallel edges, self-loops, exports (docs/environments.md)."""

from __future__ import annotations

import json

import beamfilter as bf
from beamfilter.environment import Beam, Environment
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import region_graph
from beamfilter.observation import Observation


def test_parallel_edges_are_kept_one_per_interval() -> None:
    # two separate beams with the same label between the same two regions
    env = Environment(boundary=((0, 0), (6, 0), (6, 4), (0, 4)),
                      beams=(Beam("x1", (3, 0), (3, 1.5), label="a"),
                             Beam("x2", (3, 2.5), (3, 4), label="a"),
                             Beam("w", (3, 1.5), (3, 2.5), label="w")))
    g = region_graph(decompose(env))
    left_to_right = [e for e in g.edges if e.source != e.target and str(e.observation) == "a"]
    assert len(left_to_right) == 4
    assert len({e.interval for e in left_to_right}) == 2
    # successors collapse them: sequences of regions, not walks
    assert g.successors(0, Observation("a")) == (1,)


def test_dangling_beam_gives_self_loops() -> None:
    env = Environment(boundary=((0, 0), (4, 0), (4, 4), (0, 4)),
                      beams=(Beam("d", (1, 1), (2, 2), label="d", directed=True),))
    g = region_graph(decompose(env))
    assert [(e.source, e.target, str(e.observation)) for e in g.edges] == [
        (0, 0, "d"), (0, 0, "d'")]


def test_json_export_shape() -> None:
    g = bf.examples.plan("fig7").graph
    data = json.loads(json.dumps(g.to_json()))
    assert set(data) == {"regions", "edges"}
    assert set(data["regions"][0]) == {"id", "sample", "area", "simply_connected", "encloses"}
    assert set(data["edges"][0]) == {"source", "target", "observation", "beam", "interval"}
    assert len(data["edges"]) == 8


def test_dot_export_has_every_edge() -> None:
    g = bf.examples.plan("fig3b").graph
    dot = g.to_dot()
    assert dot.startswith("digraph G {")
    assert dot.count("->") == len(g.edges)


def test_transition_matrices_match_successors() -> None:
    g = bf.examples.plan("fig3b").graph
    for c, obs in enumerate(g.alphabet):
        a = g.matrices[c].toarray()
        for u in range(g.n_regions):
            assert tuple(int(v) for v in a[u].nonzero()[0]) == g.successors(u, obs)
