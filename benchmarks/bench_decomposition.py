"""Decomposition and region graph at scale, beside bare shapely noding + polygonize (issue 2),
and beside the code as it was before the exact geometry of issue 9.

The peer does only what GEOS does for us — ``polygonize(unary_union(linework))`` of the very same
rings and beam segments — so the ratio says what validation, interval extraction, region
bookkeeping and ``G`` cost on top of the geometry kernel.

The "before" columns run the same plans through the code of commit :data:`BEFORE` (the last one
before issue 9), unpacked with ``git archive`` into a temporary directory and run in a
subprocess of the same benchmark run; they are left out when git or that commit is missing.
Where the counts differ, the code before was wrong: it pushed snapped beam ends a fixed length
past what they touch, and at 20,000 beams one such stub (of beam b17390) crossed beam b7693
0.004 away, adding a node, an interval and a sliver region that are not in the plan.

Times are the process's CPU time (``time.process_time``), best of a few runs: on a machine
shared with other work a process gets a varying share of a core, which wall-clock times (also
given, as a ratio) count as if it were our code's. Both sides are single-threaded (GEOS, numpy,
scipy as used here), so CPU time is the work each side does.

Goals (issues 9 and 11), read off the 20,000-beam row: beamfilter at most 2.5× bare polygonize
(issue 9) and at most 2× (issue 11), and its ratio at most 1.2× the code before's.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString

from beamfilter.environment import Beam, Environment, Obstacle, validate
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import region_graph

SIZES = [(1_000, 100), (5_000, 500), (20_000, 2_000)]
#: The code before issue 9 (exact geometry), measured side by side.
BEFORE = "41841ca"
ROOT = Path(__file__).resolve().parents[1]
QUICK_SIZES = [(300, 30)]


def grid_environment(n_beams: int, n_obstacles: int, seed: int = 0) -> Environment:
    """Square obstacles on a jittered grid and random short beams between them, some crossing."""
    rng = np.random.default_rng(seed)
    k = math.ceil(math.sqrt(n_obstacles))
    cell = 10.0
    side = k * cell
    obstacles = []
    cells = rng.permutation(k * k)[:n_obstacles]
    for n, c in enumerate(cells.tolist()):
        i, j = divmod(c, k)
        cx, cy = (i + 0.5) * cell + rng.uniform(-1, 1), (j + 0.5) * cell + rng.uniform(-1, 1)
        h = rng.uniform(1.0, 2.5)
        obstacles.append(Obstacle(f"o{n + 1}", ((cx - h, cy - h), (cx + h, cy - h),
                                               (cx + h, cy + h), (cx - h + 0.01, cy + h))))
    tree = shapely.STRtree([o.shape.buffer(0.05) for o in obstacles])
    beams: list[Beam] = []
    while len(beams) < n_beams:
        m = 2 * (n_beams - len(beams))
        p = rng.uniform(0.5, side - 0.5, size=(m, 2))
        theta = rng.uniform(0, math.pi, size=m)
        length = rng.uniform(0.5, 2.0, size=m) * cell
        q = p + np.column_stack([np.cos(theta), np.sin(theta)]) * length[:, None]
        q = np.clip(q, 0.5, side - 0.5)
        lines = shapely.linestrings(np.stack([p, q], axis=1))
        hit, _ = tree.query(lines, predicate="intersects")
        bad = np.zeros(m, dtype=bool)
        bad[hit] = True
        for a, b, skip in zip(p.tolist(), q.tolist(), bad.tolist(), strict=True):
            if skip or len(beams) >= n_beams:
                continue
            beams.append(Beam(f"b{len(beams) + 1}", (a[0], a[1]), (b[0], b[1]),
                              label=f"l{len(beams) % 50}", directed=False))
    boundary = ((0.0, 0.0), (side, 0.0), (side, side), (0.0, side))
    return Environment(boundary=boundary, obstacles=tuple(obstacles), beams=tuple(beams))


def _linework(env: Environment) -> list[Any]:
    return [env.wall.exterior] + [o.shape.exterior for o in env.obstacles] + [
        LineString([b.p, b.q]) for b in env.beams]


def measure(n_beams: int, n_obstacles: int, repeat: int = 1) -> dict[str, Any]:
    """Best CPU times of beamfilter (validate, decompose, ``G``) and of the peer on one plan,
    and their best wall-clock times."""
    env = grid_environment(n_beams, n_obstacles)
    best_ours = best_peer = wall_ours = wall_peer = math.inf
    stats: dict[str, Any] = {}
    for _ in range(repeat):
        w0, t0 = time.perf_counter(), time.process_time()
        resolved = validate(env)
        t1 = time.process_time()
        d = decompose(resolved)
        t2 = time.process_time()
        g = region_graph(d)
        t3, w3 = time.process_time(), time.perf_counter()
        lines = _linework(env)
        w4, t4 = time.perf_counter(), time.process_time()
        faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(
            shapely.unary_union(np.array(lines, dtype=object)))))
        t5, w5 = time.process_time(), time.perf_counter()
        if t3 - t0 < best_ours:
            best_ours = t3 - t0
            stats = {"validate": t1 - t0, "decompose": t2 - t1, "graph": t3 - t2,
                     "regions": len(d.regions), "intervals": len(d.intervals),
                     "edges": len(g.edges), "faces": len(faces)}
        best_peer = min(best_peer, t5 - t4)
        wall_ours, wall_peer = min(wall_ours, w3 - w0), min(wall_peer, w5 - w4)
    return {"beams": n_beams, "obstacles": n_obstacles, "ours": best_ours, "peer": best_peer,
            "ratio": best_ours / best_peer, "wall_ratio": wall_ours / wall_peer, **stats}


def measure_before(sizes: list[tuple[int, int]], repeats: list[int]) -> list[dict[str, Any]] | None:
    """:func:`measure` on the code of commit :data:`BEFORE`, in a subprocess (``None`` if git
    cannot provide it)."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", BEFORE, "src"],
                                     check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        except (OSError, subprocess.CalledProcessError):
            return None
        script = (
            "import json, sys\n"
            f"sys.path.insert(0, {str(ROOT)!r})\n"
            "from benchmarks.bench_decomposition import measure\n"
            f"print(json.dumps([measure(n, o, repeat=r) for (n, o), r in "
            f"zip({sizes!r}, {repeats!r})]))\n")
        env = {**os.environ, "PYTHONPATH": str(Path(tmp) / "src")}
        out = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                             capture_output=True, text=True).stdout
        rows: list[dict[str, Any]] = json.loads(out.strip().splitlines()[-1])
        return rows


def run(quick: bool = False) -> dict[str, Any]:
    sizes = QUICK_SIZES if quick else SIZES
    # small plans take a fraction of a second, so more repeats keep their best time steady
    repeats = [1 if quick else (7 if n <= 1_000 else (3 if n <= 5_000 else 2)) for n, _ in sizes]
    rows = [measure(n, o, repeat=r) for (n, o), r in zip(sizes, repeats, strict=True)]
    before = measure_before(sizes, repeats)
    lines = [
        "| beams | obstacles | regions | intervals | edges of G | validate s | decompose s "
        "| graph s | beamfilter total s | shapely polygonize s | ratio | wall-clock ratio "
        "| before total s | before ratio | now / before |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for k, r in enumerate(rows):
        b = before[k] if before else None
        tail = (f"| {b['ours']:.3f} | {b['ratio']:.2f}× | {r['ratio'] / b['ratio']:.2f}× |"
                if b else "| – | – | – |")
        lines.append(
            f"| {r['beams']:,} | {r['obstacles']:,} | {r['regions']:,} | {r['intervals']:,} "
            f"| {r['edges']:,} | {r['validate']:.3f} | {r['decompose']:.3f} | {r['graph']:.3f} "
            f"| {r['ours']:.3f} | {r['peer']:.3f} | {r['ratio']:.2f}× "
            f"| {r['wall_ratio']:.2f}× " + tail)
    lines.append("")
    for k, r in enumerate(rows):
        b = before[k] if before else None
        if b and (b["regions"], b["intervals"]) != (r["regions"], r["intervals"]):
            lines.append(f"At {r['beams']:,} beams the code before counts {b['regions']:,} "
                         f"regions and {b['intervals']:,} intervals (see above).")
    lines.append("")
    lines += _goals(rows[-1], before[-1] if before else None)
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    lines.append("")
    lines.append(f"Load average (1, 5, 15 min) at the end of the run: {load} on "
                 f"{os.cpu_count()} cores: the machine was shared with other work (several "
                 "engineers' test runs), hence CPU times; the wall-clock ratio is given for "
                 "comparison.")
    lines.append("")
    lines.append(
        "Times: CPU seconds of the process, best of the runs. Ratio: beamfilter's total "
        "(validate, decompose, G) over bare polygonize in the same process. \"Before\": the "
        f"code of commit {BEFORE} (before issue 9) on the same plans, in a subprocess of the same "
        "run, with its own polygonize ratio; \"now / before\" compares the two ratios.")
    return {"rows": rows, "before": before, "markdown": "\n".join(lines)}


def _goals(row: dict[str, Any], before: dict[str, Any] | None) -> list[str]:
    """The goals of issues 9 and 11 on the largest plan, and whether each is met."""
    size = f"{row['beams']:,} beams and {row['obstacles']:,} obstacles"
    if row["beams"] != SIZES[-1][0]:
        return [f"Goals are stated for 20,000 beams; this quick run stops at {size}."]

    def verdict(value: float, goal: float) -> str:
        return "met" if value <= goal else "not met"

    out = [f"Goals at {size}:", "",
           f"- at most 2.5× bare polygonize (issue 9): {row['ratio']:.2f}×, "
           f"{verdict(row['ratio'], 2.5)};",
           f"- at most 2× bare polygonize (issue 11, part 4): {row['ratio']:.2f}×, "
           f"{verdict(row['ratio'], 2.0)};"]
    if before:
        now = row["ratio"] / before["ratio"]
        out.append(f"- no slower than the code before issue 9 by more than 1.2× (issue 9): "
                   f"{now:.2f}× its ratio, {verdict(now, 1.2)}.")
    else:
        out.append("- no slower than the code before by more than 1.2× (issue 9): not measured "
                   f"(commit {BEFORE} unavailable).")
    return out


if __name__ == "__main__":
    print(run()["markdown"])
