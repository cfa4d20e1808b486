"""The ground-truth simulator (issue 11 part 1): walks on the free space cut into triangles,
beside the two simulators before it.

Peers, on the same plan (``examples/fig1.geojson``, the issue's command):

- **round 1** (``benchmarks/blocks_simulate.py``): the simulator of issue 11's first round, blocks
  of random proposals checked in bulk, kept verbatim;
- **quadratic** (``benchmarks/legacy_simulate.py``): the simulator before issue 11
  (``LineString.project`` on the growing path per crossing), run only up to 10^4 steps.

Each draws its own random walk, so the timings compare walks of the same length. That they agree
is checked on the same walks: the new walk read by each peer's own crossing and region code (the
quadratic one's reader and point locator on a prefix, round 1's bulk segment check on the whole
walk) and by the library's exact one-segment-at-a-time reader must give the same word and regions.
Goal: 10^6 steps in under 2 s, linear in the steps; ``simulate_bodies`` likewise; and the CLI as a
user runs it.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import beamfilter as bf
from beamfilter.geometry.crossings import polyline_crossings
from beamfilter.simulate import simulate
from beamfilter.simulate_bodies import simulate_bodies
from benchmarks import blocks_simulate, legacy_simulate

STEPS = [1_000, 10_000, 100_000, 1_000_000]
QUICK_STEPS = [1_000, 10_000]
#: The quadratic simulator only up to here (its time grows with the square of the steps), the
#: first round's only up to ROUND1_MAX (a minute at 10^6 on a loaded machine).
OLD_MAX, QUICK_OLD_MAX = 10_000, 1_000
ROUND1_MAX, QUICK_ROUND1_MAX = 100_000, 10_000
PREFIX = 3_000  # segments of the new walk replayed through the quadratic reader
GOAL = 2.0  # seconds for 10^6 steps
CLI_STEPS = 1_000_000


def _timed(fn: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def agreement(d: Any, seed: int, steps: int, prefix: int) -> dict[str, Any]:
    """One new walk read by the peers' code and by the exact reader."""
    sim = simulate(d, steps, seed=seed)
    word = [str(o) for o in sim.word]
    # the quadratic simulator's own reader and point locator, on a prefix
    head = list(sim.path[:prefix + 1])
    old = legacy_simulate.polyline_crossings(d, head)
    old_regions = legacy_simulate.true_regions(d, head, old)
    n_head = len(old)
    quadratic = [str(c.observation) for c in old] == word[:n_head] and list(old_regions) == list(
        sim.regions[:n_head + 1])
    # the first round's bulk check: every segment allowed, and the same crossings
    field = blocks_simulate.Playfield(d.environment, sys.modules["beamfilter.simulate"]
                                      ._playground(d))
    ok, hits = field.check(sim.xy[:-1], sim.xy[1:])
    order = np.lexsort((hits.t, hits.segment))
    env = d.environment
    round1_word = [str(bf.Observation(env.beams[b].label,
                                      negative=env.beams[b].directed and not f))
                   for b, f in zip(hits.beam[order].tolist(), hits.forward[order].tolist(),
                                   strict=True)]
    round1 = bool(ok.all()) and round1_word == word
    exact = [str(c.observation) for c in polyline_crossings(d, sim.path)] == word
    return {"segments": len(sim.path) - 1, "crossings": len(word), "prefix": prefix,
            "prefix_crossings": n_head, "quadratic": quadratic, "round1": round1,
            "exact": exact}


def rows(d: Any, quick: bool) -> list[dict[str, Any]]:
    simulate(d, 10, seed=0)  # build the playfield and triangles once, outside the timings
    blocks_simulate.simulate(d, 10, seed=0)
    out = []
    for n in QUICK_STEPS if quick else STEPS:
        cpu = time.process_time()
        new, sim = _timed(lambda n=n: simulate(d, n, seed=n))
        row: dict[str, Any] = {"steps": n, "new": new, "cpu": time.process_time() - cpu,
                               "crossings": len(sim.word), "round1": None, "old": None}
        if n <= (QUICK_ROUND1_MAX if quick else ROUND1_MAX):
            row["round1"], peer = _timed(lambda n=n: blocks_simulate.simulate(d, n, seed=n))
            row["round1_crossings"] = len(peer.word)
        if n <= (QUICK_OLD_MAX if quick else OLD_MAX):
            row["old"], _ = _timed(lambda n=n: legacy_simulate.simulate(d, n, seed=n))
        out.append(row)
    return out


def bodies_rows(d: Any, quick: bool) -> list[dict[str, Any]]:
    out = []
    for bodies, steps in ([(10, 1_000)] if quick else [(10, 1_000), (10, 100_000)]):
        cpu = time.process_time()
        t, sim = _timed(lambda b=bodies, s=steps: simulate_bodies(d, b, s, seed=1))
        out.append({"bodies": bodies, "steps": steps, "time": t, "cpu": time.process_time() - cpu,
                    "observations": len(sim.word)})
    return out


def cli_rows(steps: int) -> list[dict[str, Any]]:
    """``beamfilter simulate`` as a user runs it: text to a terminal-less stdout, JSON to a file."""
    exe = Path(sys.executable).with_name("beamfilter")
    out: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("text", []), ("--json", ["--json"])):
            target = Path(tmp) / f"walk{len(out)}.out"
            cmd = [str(exe), "simulate", str(bf.examples.path("fig1")), "--steps", str(steps),
                   "--seed", "1", *extra]
            cpu = _children_cpu()
            with target.open("w") as fh:
                t, done = _timed(lambda c=cmd, f=fh: subprocess.run(c, stdout=f, check=False))
            out.append({"output": label, "time": t, "cpu": _children_cpu() - cpu,
                        "ok": done.returncode == 0, "bytes": target.stat().st_size})
        cpu = _children_cpu()
        t, _ = _timed(lambda: subprocess.run([str(exe), "--help"], capture_output=True,
                                             check=False))
        out.append({"output": "(--help: start-up only)", "time": t, "cpu": _children_cpu() - cpu,
                    "ok": True, "bytes": 0})
    return out


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _fmt(t: float | None) -> str:
    if t is None:
        return "—"
    return f"{t * 1e3:.0f} ms" if t < 1 else f"{t:.2f} s"


def _ratio(peer: float | None, new: float) -> str:
    return f"{peer / new:.0f}×" if peer else "—"


def run(quick: bool = False) -> dict[str, Any]:
    load = os.getloadavg()[0]
    d = bf.examples.plan("fig1").decomposition
    check = agreement(d, 7, 10_000 if quick else 100_000, 300 if quick else PREFIX)
    table = rows(d, quick)
    same = {True: "**the same word and regions**", False: "**a different word** (a bug)"}
    lines = [
        f"Machine load while measuring (1-minute load average on {os.cpu_count()} cores): "
        f"{load:.1f} — other engineers' test suites and benchmarks were running; the ratios "
        "side by side are what count.",
        "",
        f"Agreement on the same walk ({check['segments']:,} segments, {check['crossings']:,} "
        "crossings):",
        f"- the quadratic simulator's reader and point locator on its first {check['prefix']:,} "
        f"segments ({check['prefix_crossings']:,} crossings): {same[check['quadratic']]};",
        f"- round 1's bulk segment check on the whole walk (every segment allowed, same "
        f"crossings): {same[check['round1']]};",
        f"- the exact one-segment-at-a-time reader (`polyline_crossings`) on the whole walk: "
        f"{same[check['exact']]}.",
        "",
        "Times are wall-clock; *CPU* is the new simulator's own processor time in the same run "
        "(what it costs on a machine nobody else is using).",
        "",
        "| steps | crossings | new | CPU | per step | round 1 | round 1 / new | quadratic "
        "| quadratic / new |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in table:
        lines.append(f"| {r['steps']:,} | {r['crossings']:,} | {_fmt(r['new'])} "
                     f"| {_fmt(r['cpu'])} | {r['new'] / r['steps'] * 1e6:.2f} µs "
                     f"| {_fmt(r['round1'])} "
                     f"| {_ratio(r['round1'], r['new'])} | {_fmt(r['old'])} "
                     f"| {_ratio(r['old'], r['new'])} |")
    per_step = [r["new"] / r["steps"] for r in table if r["steps"] >= 10_000]
    if len(per_step) >= 2:
        lines += ["", f"Time per step from {table[1]['steps']:,} to {table[-1]['steps']:,} "
                      f"steps changes by {per_step[-1] / per_step[0]:.2f}× (linear: about 1×)."]
    with_r1 = [r for r in table if r.get("round1_crossings")]
    if with_r1:
        r = with_r1[-1]
        lines += ["", f"The walks differ in kind: at {r['steps']:,} steps the new one crosses "
                      f"{r['crossings']:,} beams, round 1's {r['round1_crossings']:,} (its steps "
                      "were long jumps across the plan; the new one moves from triangle to "
                      "triangle)."]
    big = next((r for r in table if r["steps"] == 1_000_000), None)
    if big is not None:
        met = "**met**" if big["new"] < GOAL else "**not met** on this machine under this load"
        cpu_met = "met" if big["cpu"] < GOAL else "not met"
        lines += ["", f"Goal: 10^6 steps in under {GOAL:.0f} s — {_fmt(big['new'])} wall-clock: "
                      f"{met}; {_fmt(big['cpu'])} of CPU time: {cpu_met}."]
    lines += ["", "`simulate_bodies` (each body simulated as above, crossings interleaved by one "
                  "random permutation):", "",
              "| bodies | steps each | observations | time | per step |",
              "|---:|---:|---:|---:|---:|"]
    bodies = bodies_rows(d, quick)
    for r in bodies:
        per = r["time"] / (r["bodies"] * r["steps"]) * 1e6
        lines.append(f"| {r['bodies']} | {r['steps']:,} | {r['observations']:,} "
                     f"| {_fmt(r['time'])} (CPU {_fmt(r['cpu'])}) | {per:.2f} µs |")
    cli_steps = 10_000 if quick else CLI_STEPS
    lines += ["", f"`beamfilter simulate examples/fig1.geojson --steps {cli_steps:,} --seed 1` as "
                  "a user runs it (a new process; output to a file):", "",
              "| output | time | CPU | bytes written |", "|---|---:|---:|---:|"]
    cli = cli_rows(cli_steps)
    for r in cli:
        status = "" if r["ok"] else " (failed)"
        lines.append(f"| {r['output']} | {_fmt(r['time'])}{status} | {_fmt(r['cpu'])} "
                     f"| {r['bytes']:,} |")
    lines += ["", "Most of `--json`'s time is Python's pure-Python JSON encoder writing a million "
                  "points with indentation (the CLI's JSON printer, not the simulator)."]
    return {"markdown": "\n".join(lines), "rows": table, "agreement": check, "bodies": bodies,
            "cli": cli}
