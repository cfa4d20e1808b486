"""Question-filter reduction (SPEC §7) on random partial Moore machines and ring filters.

Three reductions side by side in the same run: Hopcroft minimisation with a dead state (the
classic baseline, which treats impossible observations as meaningful), the greedy heuristic
(``reduce_filter(..., "heuristic")``) and the exact SAT search (``reduce_filter(..., "exact")``,
with a time limit; "proven" says whether it proved its result minimal, else the proven lower
bound is shown).

Random machines: ``n`` states, every state reachable through a random spanning tree from state 0,
then each other (state, observation) defined with probability 0.3 over 3 observations, so most
observations are impossible ("don't care"); two outputs, as for a yes/no question. One fixed seed
per size. Ring filters: ``m`` rooms in a ring with one undirected beam between neighbours, ``n``
unlabelled bodies all starting in room r1, question "are all bodies together?" (the paper's
Fig. 11 is ``m = 3, n = 2``); the filter's states are the reachable sets of occupancy vectors.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.reduction import Reduction, hopcroft_minimize, reduce_filter

RANDOM_SIZES = [10, 20, 50, 100, 200, 500, 1000, 2000]
QUICK_RANDOM_SIZES = [10, 20, 50]
RINGS = [(3, 2), (4, 2), (5, 2), (6, 2), (8, 2), (9, 2), (4, 3), (5, 3), (6, 3), (5, 4)]
QUICK_RINGS = [(3, 2), (5, 2), (4, 3)]
TIME_LIMIT = 20.0
QUICK_TIME_LIMIT = 2.0
EXACT_MAX_STATES = 600  # beyond this the exact encoding is not even built (see MAX_CLAUSES)


def random_filter(n: int, *, seed: int, symbols: int = 3, p: float = 0.3,
                  outputs: int = 2) -> QuestionFilter:
    """A random partial Moore machine with all ``n`` states reachable."""
    rng = np.random.default_rng(seed)
    alphabet = tuple("abcdefgh"[:symbols])
    transitions: dict[tuple[int, str], int] = {}
    for s in range(1, n):
        while True:
            key = (int(rng.integers(s)), alphabet[int(rng.integers(symbols))])
            if key not in transitions:
                transitions[key] = s
                break
    for s in range(n):
        for y in alphabet:
            if (s, y) not in transitions and rng.random() < p:
                transitions[(s, y)] = int(rng.integers(n))
    return QuestionFilter(
        initial=0,
        alphabet=alphabet,
        transitions=transitions,
        outputs=tuple(int(o) for o in rng.integers(outputs, size=n)),
    )


def ring_filter(m: int, n: int) -> QuestionFilter:
    """"Are all bodies together?" for ``n`` unlabelled bodies in a ring of ``m`` rooms."""
    beams = {chr(ord("a") + i): (i, (i + 1) % m) for i in range(m)}
    start = tuple(n if r == 0 else 0 for r in range(m))

    def step(info: frozenset[tuple[int, ...]], y: str) -> frozenset[tuple[int, ...]] | None:
        u, w = beams[y]
        out = set()
        for v in info:
            for src, dst in ((u, w), (w, u)):
                if v[src]:
                    x = list(v)
                    x[src] -= 1
                    x[dst] += 1
                    out.add(tuple(x))
        return frozenset(out) or None

    f, _ = QuestionFilter.explore(
        frozenset({start}), tuple(beams), step, lambda info: frozenset(max(v) == n for v in info)
    )
    return f


def _timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def measure(f: QuestionFilter, time_limit: float) -> dict[str, Any]:
    hop, t_hop = _timed(lambda: hopcroft_minimize(f))
    heur, t_heur = _timed(lambda: reduce_filter(f, "heuristic"))
    row: dict[str, Any] = {
        "states": f.n_states,
        "transitions": len(f.transitions),
        "hopcroft": hop.n_states,
        "hopcroft_no_dead": hop.without_dead().n_states,
        "t_hop": t_hop,
        "heuristic": heur.states_after,
        "t_heur": t_heur,
    }
    if hop.without_dead().n_states <= EXACT_MAX_STATES:
        exact: Reduction
        exact, t_exact = _timed(lambda: reduce_filter(f, "exact", time_limit=time_limit))
        row.update(exact=exact.states_after, t_exact=t_exact, proven=exact.minimal,
                   lower=exact.lower_bound)
    return row


def _fmt_time(t: float) -> str:
    if t < 1e-3:
        return f"{t * 1e6:.0f} µs"
    if t < 1:
        return f"{t * 1e3:.1f} ms"
    return f"{t:.2f} s"


def _row(case: str, r: dict[str, Any]) -> str:
    if "exact" in r:
        proven = "yes" if r["proven"] else f"no (≥ {r['lower']})"
        exact = f"{r['exact']} | {_fmt_time(r['t_exact'])} | {proven}"
        ratio = f"{r['exact'] / r['hopcroft']:.2f}"
    else:
        exact, ratio = "— | — | not run", "—"
    return (f"| {case} | {r['states']:,} | {r['transitions']:,} | {r['hopcroft']:,} "
            f"| {_fmt_time(r['t_hop'])} | {r['heuristic']:,} | {_fmt_time(r['t_heur'])} "
            f"| {exact} | {ratio} |")


def run(quick: bool = False) -> dict[str, Any]:
    """Measure every case; returns the rows and a ``"markdown"`` table."""
    limit = QUICK_TIME_LIMIT if quick else TIME_LIMIT
    random_rows = []
    for n in QUICK_RANDOM_SIZES if quick else RANDOM_SIZES:
        row = measure(random_filter(n, seed=n), limit)
        random_rows.append({"n": n, **row})
    ring_rows = []
    for m, n in QUICK_RINGS if quick else RINGS:
        f, t_build = _timed(lambda m=m, n=n: ring_filter(m, n))
        ring_rows.append({"rooms": m, "bodies": n, "build": t_build, **measure(f, limit)})
    head = (
        "| case | states | transitions | Hopcroft (dead state incl.) | Hopcroft time "
        "| heuristic | heuristic time | exact | exact time | proven minimal "
        "| exact / Hopcroft |"
    )
    rule = "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|"
    lines = [
        f"Random partial Moore machines (3 observations, 2 outputs); exact time limit {limit:g} s.",
        "",
        head,
        rule,
        *(_row(f"random n={r['n']}", r) for r in random_rows),
        "",
        f"Ring filters, n bodies in m rooms, \"together?\"; exact time limit {limit:g} s.",
        "",
        head,
        rule,
        *(_row(f"ring m={r['rooms']} n={r['bodies']}", r) for r in ring_rows),
    ]
    return {"random": random_rows, "rings": ring_rows, "markdown": "\n".join(lines)}


if __name__ == "__main__":
    import sys

    print(run(quick="--quick" in sys.argv[1:])["markdown"])
