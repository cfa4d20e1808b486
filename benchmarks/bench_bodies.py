"""Several bodies (issue 5): labelled vs unlabelled filters, and reducing real question filters.

Part 1 filters ``n`` bodies in a ring of ``m`` rooms (the paper's Fig. 11 family,
``ring_environment``): one observation applied to the "any" state, as large as a state gets
(``m^n`` assignments labelled, ``C(m+n-1, n)`` occupancies unlabelled), and a random valid word
from a known start. The peer is the straightforward implementation, a Python ``set`` of
assignment tuples moved one tuple at a time, on the same input.

Part 2 builds question filters from environments (rings, and the example floor plans) and
reduces them three ways in the same run: Hopcroft minimisation with a dead state (the classic
baseline), the greedy heuristic, and the exact SAT search (with a time limit; "proven" says
whether it finished). ``bench_reduction.py`` does the same on random machines.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from beamfilter import examples
from beamfilter.errors import TooLargeError
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.questions import question_filter
from beamfilter.filters.reduction import hopcroft_minimize, reduce_filter
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.simulate_bodies import ring_environment

FILTER_SIZES = [(3, 2), (3, 6), (6, 3), (10, 2), (10, 4), (10, 6), (20, 3), (20, 5), (30, 4),
                (6, 10), (10, 8), (40, 5)]
QUICK_FILTER_SIZES = [(3, 2), (6, 3), (10, 4)]
WORD = 50
QUICK_WORD = 10
PEER_MAX = 300_000  # configurations beyond which the tuple-set peer is not run

REDUCTION_CASES: list[tuple[str, int, str]] = [
    ("fig11", 2, "together"), ("ring4", 2, "together"), ("ring5", 3, "parity"),
    ("ring6", 2, "together"), ("fig7", 3, "parity"), ("sufficient_tree", 3, "together"),
    ("unbounded_rays", 3, "together"), ("fig1", 2, "parity"), ("ring5d", 3, "together"),
    ("fig1", 3, "parity"), ("ring8", 2, "count:r1"), ("fig1", 3, "together"),
    ("ring6", 3, "together"),
]
QUICK_REDUCTION_CASES = REDUCTION_CASES[:3]


def _graph(name: str) -> RegionGraph:
    if name.startswith("ring"):
        directed = name.endswith("d")
        k = int(name[4:].rstrip("d"))
        return region_graph(decompose(ring_environment(k, directed=directed)))
    return examples.plan(name).graph


def random_word(g: RegionGraph, n: int, length: int, seed: int) -> list[int]:
    """A valid word: one random body crosses a random beam next to it, ``length`` times."""
    rng = np.random.default_rng(seed)
    where = rng.integers(0, g.n_regions, size=n)
    out_edges: dict[int, list[tuple[int, int]]] = {}
    for e in g.edges:
        out_edges.setdefault(e.source, []).append((g.code[e.observation], e.target))
    word = []
    while len(word) < length:
        i = int(rng.integers(n))
        options = out_edges.get(int(where[i]), [])
        if not options:
            continue
        obs, target = options[int(rng.integers(len(options)))]
        where[i] = target
        word.append(obs)
    return word


def _successors(g: RegionGraph) -> dict[tuple[int, int], tuple[int, ...]]:
    succ: dict[tuple[int, int], set[int]] = {}
    for e in g.edges:
        succ.setdefault((e.source, g.code[e.observation]), set()).add(e.target)
    return {k: tuple(sorted(v)) for k, v in succ.items()}


def tuple_set_filter(g: RegionGraph, state: set[tuple[int, ...]], word: list[int]
                     ) -> set[tuple[int, ...]]:
    """The peer: labelled bodies as a Python set of region tuples, moved one tuple at a time."""
    succ = _successors(g)
    for y in word:
        nxt = set()
        for t in state:
            for i, r in enumerate(t):
                for v in succ.get((r, y), ()):
                    nxt.add((*t[:i], v, *t[i + 1:]))
        state = nxt
    return state


def _all_tuples(m: int, n: int) -> set[tuple[int, ...]]:
    out: list[tuple[int, ...]] = [()]
    for _ in range(n):
        out = [(*t, r) for t in out for r in range(m)]
    return set(out)


def _timed(fn: Any) -> tuple[Any, float | None, str]:
    try:
        t0 = time.perf_counter()
        value = fn()
        return value, time.perf_counter() - t0, ""
    except TooLargeError as exc:
        if exc.limit is not None:  # the 64-bit code, not the configurable cap
            return None, None, "> 2^63 codes"
        return None, None, f"cap ({exc.count:,} configurations)"


def full_step_rows(quick: bool) -> list[dict[str, Any]]:
    """One observation applied to every configuration: the largest state there is."""
    rows = []
    for m, n in (QUICK_FILTER_SIZES if quick else FILTER_SIZES):
        g = _graph(f"ring{m}")
        y = g.code[g.edges[0].observation]
        row: dict[str, Any] = {"regions": m, "bodies": n, "assignments": m**n,
                               "occupancies": math.comb(m + n - 1, n)}
        for labelled in (True, False):
            def step(labelled: bool = labelled, g: RegionGraph = g, n: int = n,
                     y: int = y) -> tuple[int, float]:
                bf = BodiesFilter(g, n, labelled=labelled)
                everything = bf.any()
                bf.step(bf.state([0]), y)  # warm the lazily built move tables
                best = math.inf
                for _ in range(3 if len(everything) <= 100_000 else 1):
                    t0 = time.perf_counter()
                    size = len(bf.step(everything, y))
                    best = min(best, time.perf_counter() - t0)
                return size, best
            value, _, why = _timed(step)
            size, dt = value if value is not None else (None, None)
            row["labelled" if labelled else "unlabelled"] = {"size": size, "time": dt,
                                                             "limit": why}
        row["peer"] = None
        if m**n <= PEER_MAX:
            everything = _all_tuples(m, n)
            best = math.inf
            for _ in range(3):
                t0 = time.perf_counter()
                size = len(tuple_set_filter(g, everything, [y]))
                best = min(best, time.perf_counter() - t0)
            row["peer"] = best
            assert size == row["labelled"]["size"], "peer and beamfilter disagree"
        rows.append(row)
    return rows


def word_rows(quick: bool) -> list[dict[str, Any]]:
    """A word from a known start (every body in r1): how big the states get, time per step."""
    rows = []
    length = QUICK_WORD if quick else WORD
    for m, n in (QUICK_FILTER_SIZES if quick else FILTER_SIZES):
        # two labels around the ring (a b a b ...): crossings are ambiguous and states grow
        g = region_graph(decompose(ring_environment(m, labels=2)))
        word = random_word(g, n, length, seed=m * 100 + n)
        start = ",".join(["r1"] * n)
        row: dict[str, Any] = {"regions": m, "bodies": n}
        for labelled in (True, False):
            def track(labelled: bool = labelled, g: RegionGraph = g, n: int = n,
                      start: str = start, word: list[int] = word) -> int:
                bf = BodiesFilter(g, n, labelled=labelled)
                state = bf.initial(start)
                biggest = len(state)
                for y in word:
                    state = bf.step(state, y)
                    biggest = max(biggest, len(state))
                return biggest
            size, dt, why = _timed(track)
            row["labelled" if labelled else "unlabelled"] = {
                "size": size, "time": dt / length if dt is not None else None, "limit": why}
        row["peer"] = None
        biggest = row["labelled"]["size"]
        if biggest is not None and biggest <= PEER_MAX:
            t0 = time.perf_counter()
            tuple_set_filter(g, {(0,) * n}, word)
            row["peer"] = (time.perf_counter() - t0) / length
        rows.append(row)
    return rows


def reduction_rows(quick: bool) -> list[dict[str, Any]]:
    rows = []
    limit = 2.0 if quick else 20.0
    for name, n, q in (QUICK_REDUCTION_CASES if quick else REDUCTION_CASES):
        g = _graph(name)
        bf = BodiesFilter(g, n)
        start = ",".join(["r1"] * n)
        try:
            t0 = time.perf_counter()
            f = question_filter(bf, start, q, max_states=5_000, labels=False)
            build = time.perf_counter() - t0
        except TooLargeError:
            rows.append({"case": f"{name}, {n} bodies, {q}", "states": "> 5,000"})
            continue
        t0 = time.perf_counter()
        hop = hopcroft_minimize(f)
        t_hop = time.perf_counter() - t0
        t0 = time.perf_counter()
        heur = reduce_filter(f, "heuristic")
        t_heur = time.perf_counter() - t0
        t0 = time.perf_counter()
        exact = reduce_filter(f, "exact", time_limit=limit)
        t_exact = time.perf_counter() - t0
        rows.append({"case": f"{name}, {n} bodies, {q}", "states": f.n_states, "build": build,
                     "hopcroft": hop.n_states, "t_hop": t_hop,
                     "heuristic": heur.states_after, "t_heur": t_heur,
                     "exact": exact.states_after, "t_exact": t_exact, "proven": exact.minimal,
                     "lower": exact.lower_bound})
    return rows


def _fmt_time(t: float | None) -> str:
    if t is None:
        return "—"
    return f"{t * 1e3:.3f} ms" if t < 1 else f"{t:.2f} s"


def _cell(d: dict[str, Any], key: str = "size") -> str:
    return f"{d[key]:,}" if d[key] is not None else d["limit"]


def _ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.1f}×" if a and b else "—"


def run(quick: bool = False) -> dict[str, Any]:
    srows = full_step_rows(quick)
    wrows = word_rows(quick)
    rrows = reduction_rows(quick)
    lines = [
        "One observation on the whole configuration space (the \"any\" state) in a ring of m "
        "rooms; peer: a Python set of assignment tuples (run up to "
        f"{PEER_MAX:,} assignments).",
        "",
        "| m regions | n bodies | m^n | C(m+n-1,n) | labelled: after step | labelled: time "
        "| unlabelled: after step | unlabelled: time | tuple-set peer: time "
        "| labelled / unlabelled | peer / labelled |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in srows:
        lab, occ = r["labelled"], r["unlabelled"]
        lines.append(
            f"| {r['regions']} | {r['bodies']} | {r['assignments']:,} | {r['occupancies']:,} "
            f"| {_cell(lab)} | {_fmt_time(lab['time'])} | {_cell(occ)} "
            f"| {_fmt_time(occ['time'])} | {_fmt_time(r['peer'])} "
            f"| {_ratio(lab['time'], occ['time'])} | {_ratio(r['peer'], lab['time'])} |")
    lines += [
        "",
        f"A random word of {QUICK_WORD if quick else WORD} observations from a known start "
        "(every body in r1) in a ring whose beams carry two labels, a b a b …: largest state "
        "along the word, time per observation.",
        "",
        "| m regions | n bodies | labelled: largest state | labelled: per obs "
        "| unlabelled: largest state | unlabelled: per obs | tuple-set peer: per obs "
        "| peer / labelled |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in wrows:
        lab, occ = r["labelled"], r["unlabelled"]
        lines.append(
            f"| {r['regions']} | {r['bodies']} | {_cell(lab)} | {_fmt_time(lab['time'])} "
            f"| {_cell(occ)} | {_fmt_time(occ['time'])} | {_fmt_time(r['peer'])} "
            f"| {_ratio(r['peer'], lab['time'])} |")
    lines += [
        "",
        "Reducing question filters built from environments (start: every body in r1); peer: "
        "Hopcroft minimisation with a dead state.",
        "",
        "| case | filter states | build | Hopcroft (dead state) | Hopcroft time | heuristic "
        "| heuristic time | exact | exact time | proven minimal | exact / Hopcroft states |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|",
    ]
    for r in rrows:
        if "hopcroft" not in r:
            lines.append(f"| {r['case']} | {r['states']} | — | — | — | — | — | — | — | — | — |")
            continue
        proven = "yes" if r["proven"] else f"no (≥ {r['lower']})"
        lines.append(
            f"| {r['case']} | {r['states']:,} | {_fmt_time(r['build'])} | {r['hopcroft']} "
            f"| {_fmt_time(r['t_hop'])} | {r['heuristic']} | {_fmt_time(r['t_heur'])} "
            f"| {r['exact']} | {_fmt_time(r['t_exact'])} | {proven} "
            f"| {r['exact'] / r['hopcroft']:.2f} |")
    return {"full_step": srows, "word": wrows, "reduction": rrows,
            "markdown": "\n".join(lines)}


if __name__ == "__main__":
    print(run()["markdown"])
