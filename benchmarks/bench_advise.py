"""Placement advisor (issue 12): candidate generation and selection at scale, beside exhaustive
search on small cases.

- **sufficient**: the minimum spanning forest over components beside an exhaustive search over
  every set of k candidate segments (the 3 best free segments of every pair of components) that
  joins every component to the wall, on random plans with at most 4 obstacles: the same total
  length, and the ratio of times.
- **tight, 50 obstacles, K = 20**: candidate generation and lazy greedy selection on a grid of 50
  obstacles with 20 random beams (20 walks of 30 steps, 200 candidates).
- **tight, lazy vs plain greedy**: the same selection with every candidate re-scored every round
  (plain greedy), on a medium plan: the beams chosen, plans scored, and the ratio of times.
- **tight, greedy vs exhaustive**: the best pair of beams by trying all pairs of candidates,
  beside greedy's pair: the mean possible share of each, and the ratio of times.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from beamfilter.advise.geometry import Mounts, _alternatives, free_segment
from beamfilter.advise.sufficient import _mount_names, advise_sufficient, enclosed_components
from beamfilter.advise.tight import (
    _greedy,
    _Scorer,
    candidates,
    exhaustive,
    greedy_plain,
    walks,
)
from beamfilter.environment import Environment, validate
from beamfilter.geometry.decomposition import decompose
from beamfilter.testing import random_environment
from benchmarks.bench_decomposition import grid_environment


def _exhaustive_sufficient(env: Environment) -> float:
    """Least total length of k segments joining all k enclosed components to the wall, by trying
    every k-set of candidate segments."""
    from beamfilter.advise.geometry import components

    env = validate(env)
    mounts = Mounts(env)
    comps = components(env)
    nodes = [comps[0], *enclosed_components(env)]
    segs: list[tuple[int, int, float]] = []
    for i, j in itertools.combinations(range(len(nodes)), 2):
        found = []
        best = free_segment(mounts, _mount_names(nodes[j]), _mount_names(nodes[i]))
        if best is not None:
            found.append(math.dist(*best))
        for ma in _mount_names(nodes[i]):
            for mb in _mount_names(nodes[j]):
                for p, q in _alternatives(mounts.ring_of(ma), mounts.ring_of(mb), 4):
                    if mounts.is_free(p, q):
                        found.append(math.dist(p, q))
        segs += [(i, j, d) for d in sorted(set(found))[:3]]
    k = len(nodes) - 1
    best_total = math.inf
    n = len(nodes)
    for combo in itertools.combinations(segs, k):
        links = coo_matrix((np.ones(k), ([i for i, _, _ in combo], [j for _, j, _ in combo])),
                           shape=(n, n))
        if connected_components(links, directed=False)[0] == 1:
            best_total = min(best_total, sum(d for _, _, d in combo))
    return best_total


def _sufficient_rows(n_cases: int) -> list[str]:
    rows = []
    same = flagged = 0
    t_ours = t_peer = 0.0
    cases = 0
    seed = 0
    while cases < n_cases and seed < 500:
        env = random_environment(seed, "ddd", bounded=True, max_obstacles=4, max_beams=3)
        seed += 1
        if not enclosed_components(env):
            continue
        cases += 1
        t0 = time.perf_counter()
        advice = advise_sufficient(env)
        t1 = time.perf_counter()
        peer = _exhaustive_sufficient(env)
        t2 = time.perf_counter()
        t_ours += t1 - t0
        t_peer += t2 - t1
        ours = advice.total_length
        ok = abs(ours - peer) <= 1e-9 * max(peer, 1.0) or ours < peer
        same += ok
        # a longer answer must be one the advisor itself reports as not proved optimal
        flagged += (not ok) and not advice.exact
    rows.append("| sufficient: random plans, ≤ 4 obstacles | cases | same or shorter total "
                "length | longer, and flagged not exact | spanning forest (s) | exhaustive (s) | "
                "exhaustive / forest |")
    rows.append("|---|---|---|---|---|---|---|")
    rows.append(f"| all | {cases} | {same} of {cases} | {flagged} of {cases - same} | "
                f"{t_ours:.2f} | {t_peer:.2f} | {t_peer / t_ours:.1f}× |")
    return rows


def _tight_scale(n_obstacles: int, budget: int) -> list[str]:
    env = validate(grid_environment(20, n_obstacles))
    t0 = time.perf_counter()
    cands = candidates(env, limit=200)
    t1 = time.perf_counter()
    paths = walks(decompose(env), 20, 30, 0)
    t2 = time.perf_counter()
    scorer = _Scorer(env, cands, paths, [f"x{k}" for k in range(budget)])
    chosen, curve, _ = _greedy(scorer, budget, None)
    t3 = time.perf_counter()
    return [
        f"| tight: {n_obstacles} obstacles, {len(env.beams)} beams, K = {budget} | candidates | "
        "plans scored | generation (s) | walks (s) | selection (s) | share before → after |",
        "|---|---|---|---|---|---|---|",
        f"| lazy greedy | {len(cands)} | {scorer.evaluations} | {t1 - t0:.2f} | {t2 - t1:.2f} | "
        f"{t3 - t2:.1f} | {curve[0]['share']:.3f} → {curve[-1]['share']:.3f} "
        f"({len(chosen)} beams) |",
    ]


def _lazy_vs_plain(budget: int, limit: int) -> list[str]:
    env = validate(random_environment(3, "general", bounded=True, max_obstacles=4, max_beams=4))
    paths = walks(decompose(env), 10, 20, 0)
    cands = candidates(env, limit=limit)
    names = [f"x{k}" for k in range(budget)]
    # best of two alternating runs each: the machine is shared, and the first run warms caches
    t_lazy = t_plain = math.inf
    for _ in range(2):
        lazy = _Scorer(env, cands, paths, names)
        t0 = time.perf_counter()
        chosen, _, _ = _greedy(lazy, budget, None)
        t1 = time.perf_counter()
        plain = _Scorer(env, cands, paths, names)
        picked = greedy_plain(plain, budget)
        t2 = time.perf_counter()
        t_lazy, t_plain = min(t_lazy, t1 - t0), min(t_plain, t2 - t1)
    return [
        f"| tight: lazy vs plain greedy, {len(env.obstacles)} obstacles, {len(cands)} "
        f"candidates, K = {budget} | same beams | plans scored (lazy / plain) | lazy (s) | "
        "plain (s) | plain / lazy |",
        "|---|---|---|---|---|---|",
        f"| selection | {'yes' if chosen == picked else 'no'} | {lazy.evaluations} / "
        f"{plain.evaluations} | {t_lazy:.2f} | {t_plain:.2f} | {t_plain / t_lazy:.1f}× |",
    ]


def _greedy_vs_exhaustive(limit: int) -> list[str]:
    env = validate(random_environment(5, "general", bounded=True, max_obstacles=3, max_beams=3))
    paths = walks(decompose(env), 6, 15, 0)
    cands = candidates(env, limit=limit)
    names = ["x0", "x1"]
    greedy = _Scorer(env, cands, paths, names)
    t0 = time.perf_counter()
    _, curve, _ = _greedy(greedy, 2, None)
    t1 = time.perf_counter()
    full = _Scorer(env, cands, paths, names)
    _, best = exhaustive(full, 2)
    t2 = time.perf_counter()
    return [
        f"| tight: greedy vs exhaustive, {len(cands)} candidates, K = 2 | greedy share | "
        "optimal share | greedy / optimal | greedy (s) | exhaustive (s) | exhaustive / greedy |",
        "|---|---|---|---|---|---|---|",
        f"| pairs of beams | {curve[-1]['share']:.4f} | {best:.4f} | "
        f"{curve[-1]['share'] / best:.3f} | {t1 - t0:.2f} | {t2 - t1:.2f} | "
        f"{(t2 - t1) / (t1 - t0):.1f}× |",
    ]


def run(quick: bool) -> dict[str, Any]:
    parts = [
        _sufficient_rows(3 if quick else 12),
        _tight_scale(12 if quick else 50, 4 if quick else 20),
        _lazy_vs_plain(2 if quick else 4, 20 if quick else 40),
        _greedy_vs_exhaustive(12 if quick else 24),
    ]
    return {"markdown": "\n\n".join("\n".join(p) for p in parts)}
