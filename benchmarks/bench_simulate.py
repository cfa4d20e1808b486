"""The ground-truth simulator (issue 11 part 1): blocks of proposals checked in bulk, against the
quadratic simulator it replaced.

Peer: ``benchmarks/legacy_simulate.py``, the simulator as it was before (kept only here), on the
same plan (``examples/fig1.geojson``, the issue's command) with the same default step length.
Both draw their own random walks, so the timings compare walks of the same length; to show that
the two agree, the old implementation's crossing reader and region locator are also run on a
prefix of the new walk, and its word and regions must equal the new ones. Goal: 10^6 steps in
under 2 s, linear in the steps; ``simulate_bodies`` likewise.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from beamfilter.geometry.decomposition import decompose
from beamfilter.io.geojson import load_environment
from beamfilter.simulate import simulate
from beamfilter.simulate_bodies import simulate_bodies
from benchmarks import legacy_simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STEPS = [1_000, 10_000, 100_000, 1_000_000]
QUICK_STEPS = [1_000, 10_000]
#: The old simulator only up to here: its time grows with the square of the steps.
OLD_MAX = 10_000
QUICK_OLD_MAX = 1_000
PREFIX = 3_000  # segments of the new walk replayed through the old crossing reader
GOAL = 2.0  # seconds for 10^6 steps


def _timed(fn: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def agreement(d: Any, seed: int, prefix: int) -> dict[str, Any]:
    """The new walk's first ``prefix`` segments through the old word and region reader."""
    sim = simulate(d, prefix, seed=seed)
    path = list(sim.path)
    crossings = legacy_simulate.polyline_crossings(d, path)
    regions = legacy_simulate.true_regions(d, path, crossings)
    old_word = [str(c.observation) for c in crossings]
    new_word = [str(o) for o in sim.word]
    return {"segments": len(path) - 1, "crossings": len(new_word),
            "same": old_word == new_word and list(regions) == list(sim.regions)}


def rows(quick: bool) -> list[dict[str, Any]]:
    d = decompose(load_environment(EXAMPLES / "fig1.geojson"))
    simulate(d, 10, seed=0)  # build the playfield once, outside the timings
    out = []
    for n in QUICK_STEPS if quick else STEPS:
        new, sim = _timed(lambda n=n: simulate(d, n, seed=n))
        row: dict[str, Any] = {"steps": n, "new": new, "crossings": len(sim.word), "old": None}
        if n <= (QUICK_OLD_MAX if quick else OLD_MAX):
            row["old"], _ = _timed(lambda n=n: legacy_simulate.simulate(d, n, seed=n))
        out.append(row)
    return out


def bodies_rows(quick: bool) -> list[dict[str, Any]]:
    d = decompose(load_environment(EXAMPLES / "fig1.geojson"))
    out = []
    for bodies, steps in ([(10, 1_000)] if quick else [(10, 1_000), (10, 100_000)]):
        t, sim = _timed(lambda b=bodies, s=steps: simulate_bodies(d, b, s, seed=1))
        out.append({"bodies": bodies, "steps": steps, "time": t, "observations": len(sim.word)})
    return out


def _fmt(t: float | None) -> str:
    if t is None:
        return "—"
    return f"{t * 1e3:.0f} ms" if t < 1 else f"{t:.2f} s"


def run(quick: bool = False) -> dict[str, Any]:
    load = os.getloadavg()[0]
    check = agreement(decompose(load_environment(EXAMPLES / "fig1.geojson")), 7,
                      300 if quick else PREFIX)
    table = rows(quick)
    lines = [
        f"Machine load while measuring (1-minute load average on {os.cpu_count()} cores): "
        f"{load:.1f}.",
        "",
        f"Agreement: the new walk's first {check['segments']} segments ({check['crossings']} "
        "crossings) read by the old crossing reader and region locator give "
        + ("**the same word and regions**." if check["same"] else "**a different word or "
           "regions** (a bug)."),
        "",
        "| steps | crossings | new | per step | old (legacy) | old / new |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in table:
        ratio = f"{r['old'] / r['new']:.0f}×" if r["old"] else "— (not run: quadratic)"
        lines.append(f"| {r['steps']:,} | {r['crossings']:,} | {_fmt(r['new'])} "
                     f"| {r['new'] / r['steps'] * 1e6:.1f} µs | {_fmt(r['old'])} | {ratio} |")
    per_step = [r["new"] / r["steps"] for r in table if r["steps"] >= 10_000]
    if len(per_step) >= 2:
        growth = per_step[-1] / per_step[0]
        lines += ["", f"Time per step from {table[1]['steps']:,} to {table[-1]['steps']:,} "
                      f"steps changes by {growth:.2f}× (linear: about 1×)."]
    big = next((r for r in table if r["steps"] == 1_000_000), None)
    if big is not None:
        met = "met" if big["new"] < GOAL else "**not met** on this machine under this load"
        lines += ["", f"Goal: 10^6 steps in under {GOAL:.0f} s — {_fmt(big['new'])}: {met}."]
    lines += ["", "`simulate_bodies` (bodies simulated one after the other, crossings "
                  "interleaved by one random permutation):", "",
              "| bodies | steps each | observations | time | per step |",
              "|---:|---:|---:|---:|---:|"]
    for r in bodies_rows(quick):
        per = r["time"] / (r["bodies"] * r["steps"]) * 1e6
        lines.append(f"| {r['bodies']} | {r['steps']:,} | {r['observations']:,} "
                     f"| {_fmt(r['time'])} | {per:.1f} µs |")
    return {"markdown": "\n".join(lines), "rows": table, "agreement": check}
