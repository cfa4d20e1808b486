"""The fast simulator (docs/simulate.md) against a slow reading of its own walks that shares no
code with it: each segment intersected with each beam by shapely, one at a time, and the region
after each crossing located in the exact arrangement of tests/truth/."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString

from beamfilter.environment import Environment
from beamfilter.geometry.decomposition import decompose
from beamfilter.observation import Observation
from beamfilter.simulate import simulate
from strategies import environments, seeds
from truth.compare import truth_regions


def _slow_reading(env: Environment, path: tuple[tuple[float, float], ...],
                  locate: Callable[[float, float], int]) -> tuple[list[Observation], list[int]]:
    """Word and regions of ``path``: per segment, every beam met, in order along it; the region
    after a crossing is that of the point halfway to the next crossing or the segment's end."""
    word: list[Observation] = []
    regions = [locate(*path[0])]
    for a, b in itertools.pairwise(path):
        seg = LineString([a, b])
        length = seg.length
        met = []
        for beam in env.beams:
            hit = seg.intersection(beam.segment)
            if hit.is_empty:
                continue
            assert hit.geom_type == "Point", f"segment {a}->{b} runs along beam {beam.id}"
            (px, py), (qx, qy) = beam.p, beam.q
            cross = (b[0] - a[0]) * (qy - py) - (b[1] - a[1]) * (qx - px)
            met.append((seg.project(hit) / length, beam, cross < 0))
        met.sort(key=lambda m: m[0])
        for k, (t, beam, forward) in enumerate(met):
            word.append(Observation(beam.label, negative=beam.directed and not forward))
            t_next = met[k + 1][0] if k + 1 < len(met) else None
            if t_next is None:
                x, y = b
            else:
                mid = (t + t_next) / 2
                x, y = a[0] + mid * (b[0] - a[0]), a[1] + mid * (b[1] - a[1])
            regions.append(locate(x, y))
    return word, regions


@settings(max_examples=20, deadline=None)
@given(env=environments(), seed=seeds, closed=st.booleans())
def test_words_and_regions_equal_a_slow_exact_reading(env: Environment, seed: int,
                                                      closed: bool) -> None:
    d = decompose(env)
    truth = truth_regions(d)
    sim = simulate(d, 120, seed=seed, closed=closed)
    assert len(sim.path) >= 121 if closed else len(sim.path) == 121
    if closed:
        assert sim.path[0] == sim.path[-1]
    word, regions = _slow_reading(env, sim.path, truth.region_at)
    assert list(sim.word) == word
    assert list(sim.region_indices) == regions


@settings(max_examples=10, deadline=None)
@given(env=environments(), seed=seeds)
def test_walks_keep_the_clearance_they_promise(env: Environment, seed: int) -> None:
    from beamfilter.simulate import CLEARANCE

    d = decompose(env)
    sim = simulate(d, 200, seed=seed)
    clearance = CLEARANCE * env.tolerance
    segs = shapely.linestrings([[a, b] for a, b in itertools.pairwise(sim.path)])
    # every segment stays the clearance inside X (walls and obstacles) ...
    assert shapely.covers(env.free_space, segs).all()
    walls = [o.shape.exterior for o in env.obstacles] + ([env.wall.exterior] if env.bounded else [])
    if walls:
        near = float(shapely.distance(segs, shapely.union_all(walls)).min())
        assert near >= clearance * (1 - 1e-9)
    # ... and every vertex the clearance off every beam
    if env.beams:
        beams = shapely.union_all([b.segment for b in env.beams])
        vertices = shapely.points(list(sim.path))
        assert float(shapely.distance(vertices, beams).min()) >= clearance * (1 - 1e-9)
    assert all(math.isfinite(x) and math.isfinite(y) for x, y in sim.path)
