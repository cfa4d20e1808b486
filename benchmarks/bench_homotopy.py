"""Benchmark: counting and testing homotopy classes on ambiguous fixtures, against brute force.

Fixtures (both in ``examples/``, every beam undirected and indistinguishable from its fellows):

- ``ambiguous.geojson``: a row of four obstacles joined to each other and to the walls by five
  beams all labelled ``a``. The word ``a^k`` has ``5^k`` walks of ``G``; ``k = 24`` gives
  ``5^24 ≈ 2^55.7`` walks and about ``2^48`` distinct classes.
- ``ambiguous_grid.geojson``: a 3×3 grid of obstacles joined by beams labelled ``a``
  (horizontal) and ``b`` (vertical); the word is that of a long simulated loop (seeded).

For each, :func:`beamfilter.topology.homotopy.homotopy_classes` (general method) is timed from
the word to the minimal automaton of the classes, then ``count()``, membership of the true class
of the simulated loop (or of a class drawn uniformly), of a word that is not a class, and the
shortlex listing of the first 1,000 classes. The environment's one-off preparation
(decomposition, sample paths, their crossing words) is timed separately.

The peer is the paper's own procedure (Sec. 5.3, steps 1–5) done naively: enumerate the walks of
``H``, multiply each walk's edge words out with :class:`FreeWord` (linear-time reduction) and
collect the distinct classes in a set. It cannot run on the full words (``2^55`` walks), so it
runs on a prefix-sized word that it finishes in a second or so, its throughput in walks per
second is measured, and its time on the full word is extrapolated from that throughput (marked
"extrapolated"); on the small word both answers are checked to be the same set. A second peer
reduces the same walks with sympy's ``free_groups`` (multiplying elements, as its users write
it), measured on a sample of walks.

Run with ``python -m benchmarks.bench_homotopy [--quick]`` from the repository root.
"""

from __future__ import annotations

import itertools
import platform
import random
import sys
import time
from pathlib import Path
from typing import Any

try:
    import beamfilter  # noqa: F401
except ModuleNotFoundError:  # a checkout that is not installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from beamfilter import examples
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.simulate import simulate
from beamfilter.topology.basis import HomotopyBasis, crossing_word
from beamfilter.topology.freegroup import FreeWord
from beamfilter.topology.general import edge_words, general_walks
from beamfilter.topology.homotopy import homotopy_classes
from beamfilter.topology.walks import WalkLayers


def _timed(fn: Any, repeat: int = 1) -> tuple[float, Any]:
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _walks(w: WalkLayers) -> Any:
    """Every walk of ``H`` as (start region, end region, edge indices), by depth-first search."""
    def go(i: int, here: int, edges: tuple[int, ...]) -> Any:
        if i == w.length:
            if here in w.ends:
                yield here, edges
            return
        for u, v, e in w.steps[i]:
            if u == here:
                yield from go(i + 1, v, (*edges, e))

    for s in w.starts:
        for end, edges in go(0, s, ()):
            yield s, end, edges


def brute_force(w: WalkLayers) -> set[FreeWord]:
    """The paper's steps 1-5, naively: every walk multiplied out, duplicates removed."""
    out: set[FreeWord] = set()
    words = w.edge_words
    for s, t, edges in _walks(w):
        out.add(FreeWord.product([w.starts[s], *(words[e] for e in edges), w.ends[t]]))
    return out


def sympy_rate(w: WalkLayers, samples: int, seed: int) -> float:
    """Walks per second reduced by multiplying sympy free-group elements."""
    from sympy.combinatorics.free_groups import free_group

    group, *gens = free_group(" ".join(w.generators))
    letter = {}
    for g, x in zip(w.generators, gens, strict=True):
        letter[(g, 1)] = x
        letter[(g, -1)] = x**-1

    def element(word: FreeWord) -> Any:
        out = group.identity
        for lt in word.letters:
            out = out * letter[lt]
        return out

    images = {e: element(x) for e, x in enumerate(w.edge_words)}
    ends = {r: element(x) for r, x in w.ends.items()}
    starts = {r: element(x) for r, x in w.starts.items()}
    rng = random.Random(seed)
    walks = [_random_walk(w, rng) for _ in range(samples)]
    t = time.perf_counter()
    seen = set()
    for s, end, edges in walks:
        g = starts[s]
        for e in edges:
            g = g * images[e]
        seen.add(g * ends[end])
    return samples / (time.perf_counter() - t)


def _random_walk(w: WalkLayers, rng: random.Random) -> tuple[int, int, list[int]]:
    """A random walk of ``H`` (uniform choices among alive edges at each step)."""
    s = rng.choice(sorted(w.starts))
    here, edges = s, []
    for layer in w.steps:
        _, v, e = rng.choice([x for x in layer if x[0] == here])
        edges.append(e)
        here = v
    return s, here, edges


def _fixture(name: str) -> tuple[RegionGraph, float]:
    t = time.perf_counter()
    g = examples.plan(name).graph
    edge_words(g)  # sample paths and their crossing words: the one-off part
    return g, time.perf_counter() - t


def _case(label: str, g: RegionGraph, word: list[str], x0: tuple[float, float],
          truth: FreeWord | None, small: list[str], repeat: int) -> dict[str, Any]:
    build, result = _timed(lambda: homotopy_classes(g, word, x0), repeat)
    count_s = float("inf")
    for _ in range(repeat):  # counting caches its table: time it on fresh sets
        fresh = homotopy_classes(g, word, x0).classes
        t = time.perf_counter()
        count = fresh.count()
        count_s = min(count_s, time.perf_counter() - t)
    classes = result.classes
    member = truth if truth is not None else classes.sample(7)
    assert member in classes
    outsider = FreeWord.parse(" ".join([g.decomposition.environment.obstacles[0].id] * 99))
    n_probe = 1000
    mem_s, _ = _timed(lambda: [member in classes for _ in range(n_probe)], repeat)
    out_s, absent = _timed(lambda: outsider in classes, repeat)
    list_s, first = _timed(lambda: list(classes.enumerate(1000)), repeat)
    walks = result.walks
    assert walks is not None
    # the naive peer on a word it can finish, checked against ours there
    small_walks, _ = general_walks(g, small, x0)
    peer_s, peer_set = _timed(lambda: brute_force(small_walks))
    ours_small_s, ours_small = _timed(lambda: homotopy_classes(g, small, x0).classes, repeat)
    assert set(ours_small) == peer_set
    rate = small_walks.walk_count() / peer_s
    extrapolated = walks.walk_count() / rate
    sym_rate = sympy_rate(walks, 200, 1)
    return {
        "fixture": label, "letters": len(word), "walks": walks.walk_count(), "classes": count,
        "states": classes.states, "build_s": build, "count_s": count_s,
        "member_us": mem_s / n_probe * 1e6, "nonmember_us": out_s * 1e6,
        "nonmember_absent": not absent, "list1000_s": list_s, "listed": len(first),
        "small_letters": len(small), "small_walks": small_walks.walk_count(),
        "small_classes": len(peer_set), "peer_small_s": peer_s, "ours_small_s": ours_small_s,
        "peer_walks_per_s": rate, "peer_extrapolated_s": extrapolated,
        "sympy_walks_per_s": sym_rate, "sympy_extrapolated_s": walks.walk_count() / sym_rate,
    }


def _fmt_time(s: float) -> str:
    if s >= 3.15e7:
        return f"{s / 3.15e7:.3g} years"
    if s >= 86400:
        return f"{s / 86400:.3g} days"
    if s >= 1:
        return f"{s:.3g} s"
    return f"{s * 1e3:.3g} ms"


def _pow2(n: int) -> str:
    return f"2^{n.bit_length() - 1}" if n > 1 else str(n)


def run(quick: bool = False) -> dict[str, Any]:
    """Time count and membership on both fixtures, with the brute-force peers in the same run.

    Parameters
    ----------
    quick
        Shorter words (``a^12``, a grid loop of about 60 letters) for a run of a few seconds.

    Returns
    -------
    dict
        ``rows`` (one dict per fixture), ``setup`` (one-off preparation per fixture, seconds),
        ``machine``, ``notes`` and ``markdown``.
    """
    repeat = 1 if quick else 3
    row_g, row_setup = _fixture("ambiguous")
    k = 12 if quick else 24
    rows = [_case(f"ambiguous a^{k}", row_g, ["a"] * k, (13.0, 7.0), None,
                  ["a"] * (6 if quick else 8), repeat)]
    grid_g, grid_setup = _fixture("ambiguous_grid")
    d = grid_g.decomposition
    steps = 40 if quick else 200
    sim = simulate(d, steps, seed=steps, closed=True, start=(2.0, 2.0))
    truth = crossing_word(HomotopyBasis.of(grid_g), sim.path)
    word = [str(o) for o in sim.word]
    # a shorter simulated loop whose walks the brute force can go through in about a second
    limit = 3_000 if quick else 100_000
    small_sim = next(
        s for s in (simulate(d, n, seed=n, closed=True, start=(2.0, 2.0))
                    for n in itertools.count(12))
        if limit // 10 <= general_walks(grid_g, s.word, (2.0, 2.0))[0].walk_count() <= limit)
    rows.append(_case(f"ambiguous_grid loop ({len(word)} letters)", grid_g, word, (2.0, 2.0),
                      truth, [str(o) for o in small_sim.word], repeat))
    lines = [
        "| fixture | walks of G | distinct classes | automaton states | build set | count | "
        "membership | not a member | first 1,000 classes | brute force (FreeWord) | "
        "brute force (sympy) | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ours = r["build_s"] + r["count_s"]
        lines.append(
            f"| {r['fixture']} | {r['walks']:,} (≈{_pow2(r['walks'])}) | {r['classes']:,} "
            f"(≈{_pow2(r['classes'])}) | {r['states']} | {_fmt_time(r['build_s'])} | "
            f"{r['count_s'] * 1e3:.3g} ms | {r['member_us']:.3g} µs | {r['nonmember_us']:.3g} µs | "
            f"{_fmt_time(r['list1000_s'])} | {_fmt_time(r['peer_extrapolated_s'])} "
            f"(extrapolated from {r['peer_walks_per_s']:,.0f} walks/s) | "
            f"{_fmt_time(r['sympy_extrapolated_s'])} (extrapolated from "
            f"{r['sympy_walks_per_s']:,.0f} walks/s) | "
            f"{r['peer_extrapolated_s'] / ours:.2g}× |")
    lines += [
        "",
        "Same-size check (the brute force finishes): "
        + "; ".join(f"{r['fixture']}: a {r['small_letters']}-letter word, {r['small_walks']:,} "
                    f"walks, {r['small_classes']:,} classes — brute force "
                    f"{_fmt_time(r['peer_small_s'])}, ours {_fmt_time(r['ours_small_s'])} "
                    f"({r['peer_small_s'] / r['ours_small_s']:.3g}×), same set"
                    for r in rows) + ".",
        f"One-off preparation per environment (decomposition, sample paths, crossing words): "
        f"ambiguous {_fmt_time(row_setup)}, ambiguous_grid {_fmt_time(grid_setup)}.",
        "Ratio: extrapolated brute-force time over ours (build + count). Membership is the mean "
        "of 1,000 tests of the true class of the simulated loop (row fixture: a class drawn "
        "uniformly); 'not a member' tests a 99-letter word.",
    ]
    return {"rows": rows, "setup": {"ambiguous": row_setup, "ambiguous_grid": grid_setup},
            "machine": f"{platform.processor() or platform.machine()}, Python "
                       f"{platform.python_version()}",
            "notes": "brute force times beyond a few seconds are extrapolated from measured "
                     "throughput", "markdown": "\n".join(lines)}


if __name__ == "__main__":
    print(run("--quick" in sys.argv)["markdown"])
