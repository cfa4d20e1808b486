"""Question-filter reduction on random partial Moore machines and ring filters, beside MeMin.

Side by side in the same run: Hopcroft minimisation with a dead state (the classic baseline,
which treats impossible observations as meaningful), the greedy heuristic
(``reduce_filter(..., "heuristic")``), the exact SAT search (``reduce_filter(..., "exact")``,
with a time limit; "proven" says whether it proved its result minimal, else the proven lower
bound is shown) and MeMin (Abel & Reineke, ICCAD 2015: SAT-based exact minimisation of
incompletely specified Mealy machines, C++ with MiniSat), the state of the art for this problem.
MeMin is built from ``../shared/peers/MeMin`` (relative to the repository root) in a temporary
folder at the start of the run (its column is skipped with a note when that fails) and gets each
filter as KISS2 in the query-input encoding (``mealy_from_filter``: one query input that loops
on every state and outputs its answer, observations output don't-care), which has the same
minimum. Its result is read back and checked with ``verify_mealy``. MeMin's times are those of
its process (parse, solve, write ``result.kiss``; the floor of starting it is measured on a
one-state machine and shown below the tables), ours those of the ``reduce_filter`` call in a
warm process. Both are shown as wall time and as CPU time (user + system: the process's own for
ours, the child's for MeMin); on a shared, loaded machine CPU time is the steadier of the two,
and the ratio is taken on it. The runs of the two alternate (ours, MeMin's, ours, …), so that
both see the machine in the same state (a shared virtual machine's speed drifts by up to 2×
over minutes), and each side takes the best of up to 9 runs while its runs take under a second
in all; both get the same time limit.

Random machines: ``n`` states, every state reachable through a random spanning tree from state 0,
then each other (state, observation) defined with probability 0.3 over 3 observations, so most
observations are impossible ("don't care"); two outputs, as for a yes/no question. One fixed seed
per size. Ring filters: ``m`` rooms in a ring with one undirected beam between neighbours, ``n``
unlabelled bodies all starting in room r1, question "are all bodies together?" (the paper's
Fig. 11 is ``m = 3, n = 2``); the filter's states are the reachable sets of occupancy vectors.

Goals (issue 11): never a different minimum where both finish; total time over the instances
both finish at most MeMin's, no instance more than 2× slower; random n=200 and ring m=9 n=2
proven minimal in under 60 s.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.mealy import mealy_from_filter
from beamfilter.filters.reduction import (
    Reduction,
    hopcroft_minimize,
    reduce_filter,
    verify_mealy,
)
from beamfilter.io.kiss2 import dump_kiss2, parse_kiss2

RANDOM_SIZES = [10, 20, 50, 100, 200, 500, 1000, 2000]
QUICK_RANDOM_SIZES = [10, 20, 50]
RINGS = [(3, 2), (4, 2), (5, 2), (6, 2), (8, 2), (9, 2), (4, 3), (5, 3), (6, 3), (5, 4)]
QUICK_RINGS = [(3, 2), (5, 2), (4, 3)]
TIME_LIMIT = 20.0
QUICK_TIME_LIMIT = 2.0
LONG_LIMIT = 60.0  # the two instances the goal wants proven in under 60 s
LONG_CASES = {"random n=200", "ring m=9 n=2"}
EXACT_MAX_STATES = 600  # beyond this the exact encoding is not even built (see MAX_CLAUSES)
REPEAT_BUDGET = 1.0  # seconds: repeat a measurement while the runs so far take less
REPEATS = 9
_ROOT = Path(__file__).resolve().parents[1]
# ../shared/peers/MeMin beside the checkout; a git worktree one level deeper finds it one up
MEMIN_SOURCE = next((p for p in (_ROOT.parent / "shared" / "peers" / "MeMin",
                                 _ROOT.parent.parent / "shared" / "peers" / "MeMin")
                     if p.is_dir()), _ROOT.parent / "shared" / "peers" / "MeMin")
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


def _best_of(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """Result, least wall time and least CPU time of up to :data:`REPEATS` short runs."""
    best_wall = best_cpu = float("inf")
    spent = 0.0
    out = None
    for _ in range(REPEATS):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
        spent += wall
        if spent + wall > REPEAT_BUDGET:
            break
    return out, best_wall, best_cpu


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


class MeMin:
    """MeMin built in a temporary folder from the shared peer source (``binary`` None if not)."""

    def __init__(self) -> None:
        self.folder = Path(tempfile.mkdtemp(prefix="memin-"))
        self.binary: Path | None = None
        self.note = ""
        self.floor = self.floor_cpu = self.build_time = 0.0
        try:
            src = self.folder / "MeMin"
            shutil.copytree(MEMIN_SOURCE, src)
            for f in src.rglob("*"):
                f.chmod(0o755 if f.is_dir() else 0o644)
            header = src / "minisat" / "core" / "SolverTypes.h"
            text = header.read_text()
            # The one-line fix a current g++ needs (see ../shared/peers/README.md): the default
            # argument of mkLit moves from the friend declaration to the definition.
            text = text.replace("friend Lit mkLit(Var var, bool sign = false);",
                                "friend Lit mkLit(Var var, bool sign);")
            text = text.replace("inline  Lit  mkLit     (Var var, bool sign) {",
                                "inline  Lit  mkLit     (Var var, bool sign = false) {")
            header.write_text(text)
            t0 = time.perf_counter()
            subprocess.run(["make", "-j2"], cwd=src, check=True, capture_output=True,
                           timeout=600)
            self.build_time = time.perf_counter() - t0
            self.binary = src / "MeMin"
            one = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 0},
                                 outputs=(0,))
            self.floor = min(self.run(one, 5.0)[1] for _ in range(5))
            self.floor_cpu = min(self.run(one, 5.0)[2] for _ in range(5))
        except (OSError, subprocess.SubprocessError) as exc:
            self.binary = None
            self.note = f"MeMin could not be built from {MEMIN_SOURCE} ({exc}); column skipped"

    def run(self, f: QuestionFilter, limit: float) -> tuple[int | None, float, float]:
        """MeMin's minimum for ``f`` (``None`` on time-out), its wall time and CPU time."""
        assert self.binary is not None
        work = Path(tempfile.mkdtemp(dir=self.folder))
        kiss = work / "machine.kiss2"
        mealy = mealy_from_filter(f)
        kiss.write_text(dump_kiss2(mealy))
        c0, t0 = _children_cpu(), time.perf_counter()
        try:
            subprocess.run([str(self.binary), str(kiss)], cwd=work, check=True,
                           capture_output=True, timeout=limit)
        except subprocess.TimeoutExpired:
            return None, time.perf_counter() - t0, _children_cpu() - c0
        took, cpu = time.perf_counter() - t0, _children_cpu() - c0
        result = parse_kiss2((work / "result.kiss").read_text(), source="MeMin's result.kiss")
        verify_mealy(mealy, result)
        shutil.rmtree(work, ignore_errors=True)
        return result.n_states, took, cpu

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def measure(f: QuestionFilter, time_limit: float, memin: MeMin | None) -> dict[str, Any]:
    hop, t_hop, _ = _best_of(lambda: hopcroft_minimize(f))
    heur, t_heur, _ = _best_of(lambda: reduce_filter(f, "heuristic"))
    row: dict[str, Any] = {
        "states": f.n_states,
        "transitions": len(f.transitions),
        "hopcroft": hop.n_states,
        "hopcroft_no_dead": hop.without_dead().n_states,
        "t_hop": t_hop,
        "heuristic": heur.states_after,
        "t_heur": t_heur,
        "limit": time_limit,
    }
    if hop.without_dead().n_states <= EXACT_MAX_STATES:
        with_memin = memin is not None and memin.binary is not None
        ours: list[tuple[Reduction, float, float]] = []
        theirs: list[tuple[int | None, float, float]] = []
        # alternating, so that a drift in the machine's speed hits both sides alike
        for _ in range(REPEATS):
            if not ours or sum(r[1] for r in ours) < REPEAT_BUDGET:
                c0, t0 = time.process_time(), time.perf_counter()
                exact = reduce_filter(f, "exact", time_limit=time_limit)
                ours.append((exact, time.perf_counter() - t0, time.process_time() - c0))
            if with_memin and (not theirs or (theirs[0][0] is not None
                                              and sum(r[1] for r in theirs) < REPEAT_BUDGET)):
                assert memin is not None
                theirs.append(memin.run(f, time_limit))
            if (sum(r[1] for r in ours) >= REPEAT_BUDGET
                    and (not with_memin or theirs[0][0] is None
                         or sum(r[1] for r in theirs) >= REPEAT_BUDGET)):
                break
        exact = ours[0][0]
        row.update(exact=exact.states_after, t_exact=min(r[1] for r in ours),
                   c_exact=min(r[2] for r in ours), proven=exact.minimal,
                   lower=exact.lower_bound)
        if theirs:
            row.update(memin=theirs[0][0], t_memin=min(r[1] for r in theirs),
                       c_memin=min(r[2] for r in theirs))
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
        exact = f"{r['exact']} | {_fmt_time(r['t_exact'])} | {_fmt_time(r['c_exact'])} | {proven}"
    else:
        exact = "— | — | — | not run"
    if "t_memin" in r:
        if r["memin"] is None:
            memin = f"gave up | > {r['limit']:g} s | — | —"
        else:
            ratio = f"{r['c_exact'] / r['c_memin']:.2f}" if r["proven"] and r["c_memin"] else "—"
            memin = (f"{r['memin']} | {_fmt_time(r['t_memin'])} | {_fmt_time(r['c_memin'])} "
                     f"| {ratio}")
    else:
        memin = "— | — | — | —"
    return (f"| {case} | {r['states']:,} | {r['transitions']:,} | {r['hopcroft']:,} "
            f"| {_fmt_time(r['t_hop'])} | {r['heuristic']:,} | {_fmt_time(r['t_heur'])} "
            f"| {exact} | {memin} |")


def _summary(rows: list[tuple[str, dict[str, Any]]], memin: MeMin | None) -> list[str]:
    if memin is None or memin.binary is None:
        return [memin.note if memin is not None else "MeMin not run."]
    both = [(c, r) for c, r in rows
            if r.get("memin") is not None and r.get("proven") and r.get("c_memin")]
    differ = [c for c, r in both if r["memin"] != r["exact"]]
    lines = [f"Over the {len(both)} instances both finish: the same minimum on "
             f"{len(both) - len(differ)}"
             + (f", a different one on {', '.join(differ)}" if differ else "") + "."]
    if both:
        for key, what in (("c", "CPU"), ("t", "wall")):
            ours = sum(r[f"{key}_exact"] for _, r in both)
            theirs = sum(r[f"{key}_memin"] for _, r in both)
            lines.append(f"Total {what} time: ours {_fmt_time(ours)}, MeMin {_fmt_time(theirs)} "
                         f"(ratio {ours / theirs:.2f}).")
        c, r = max(both, key=lambda cr: cr[1]["c_exact"] / cr[1]["c_memin"])
        lines.append(f"Largest single CPU-time ratio: {r['c_exact'] / r['c_memin']:.2f} ({c}).")
    for c, r in rows:
        if c in LONG_CASES and "exact" in r:
            state = "proven minimal" if r["proven"] else f"not proven (lower bound {r['lower']})"
            mm = ("gave up" if r.get("memin") is None and "t_memin" in r
                  else f"{r.get('memin')} states")
            lines.append(f"{c} with a {r['limit']:g} s limit: ours {r['exact']} states, {state}, "
                         f"in {_fmt_time(r['t_exact'])}; MeMin {mm}.")
    if both:
        ours = sum(r["c_exact"] for _, r in both)
        theirs = sum(r["c_memin"] for _, r in both)
        worst_ratio = max(r["c_exact"] / r["c_memin"] for _, r in both)
        long_rows = [r for c, r in rows if c in LONG_CASES]
        long_ok = bool(long_rows) and all(r.get("proven") and r["t_exact"] < LONG_LIMIT
                                          for r in long_rows)

        def met(ok: bool) -> str:
            return "met" if ok else "not met"

        lines.append(f"Goals: the same minimum wherever both finish — {met(not differ)}; total "
                     f"time at most MeMin's — {met(ours <= theirs)}; no instance more than 2× "
                     f"slower — {met(worst_ratio <= 2)}; random n=200 and ring m=9 n=2 proven "
                     f"minimal in under 60 s — "
                     f"{met(long_ok) if long_rows else 'not measured (quick run)'}.")
    lines.append(f"MeMin's floor (a one-state machine, process start included): "
                 f"{_fmt_time(memin.floor)} wall, {_fmt_time(memin.floor_cpu)} CPU; built in "
                 f"{memin.build_time:.0f} s.")
    return [f"- {x}" for x in lines]


def _beside(rows: list[tuple[str, dict[str, Any]]]) -> list[str]:
    """Per instance both solved exactly: our CPU time, MeMin's, the ratio and both minima."""
    out = ["| case | exact CPU | MeMin CPU | ratio | minimum (ours / MeMin) |",
           "|---|---:|---:|---:|---|"]
    ours = theirs = 0.0
    for c, r in rows:
        if "c_memin" not in r or "exact" not in r:
            continue
        if r["memin"] is None or not r["proven"]:
            mm = "gave up" if r["memin"] is None else str(r["memin"])
            us = str(r["exact"]) + ("" if r["proven"] else f" (not proven, ≥ {r['lower']})")
            out.append(f"| {c} | {_fmt_time(r['c_exact'])} | {_fmt_time(r['c_memin'])} | — "
                       f"| {us} / {mm} |")
            continue
        ours += r["c_exact"]
        theirs += r["c_memin"]
        out.append(f"| {c} | {_fmt_time(r['c_exact'])} | {_fmt_time(r['c_memin'])} "
                   f"| {r['c_exact'] / r['c_memin']:.2f} | {r['exact']} / {r['memin']} |")
    if theirs:
        out.append(f"| **total, both finish** | {_fmt_time(ours)} | {_fmt_time(theirs)} "
                   f"| {ours / theirs:.2f} | |")
    return out


def run(quick: bool = False) -> dict[str, Any]:
    """Measure every case; returns the rows and a ``"markdown"`` table."""

    import pysat.solvers  # noqa: F401  # warm: the import is not part of any measurement

    limit = QUICK_TIME_LIMIT if quick else TIME_LIMIT
    load_before = os.getloadavg()[0]
    memin = MeMin()
    try:
        random_rows = []
        for n in QUICK_RANDOM_SIZES if quick else RANDOM_SIZES:
            name = f"random n={n}"
            lim = LONG_LIMIT if name in LONG_CASES and not quick else limit
            random_rows.append((name, {"n": n, **measure(random_filter(n, seed=n), lim, memin)}))
        ring_rows = []
        for m, n in QUICK_RINGS if quick else RINGS:
            name = f"ring m={m} n={n}"
            lim = LONG_LIMIT if name in LONG_CASES and not quick else limit
            f, t_build = _timed(partial(ring_filter, m, n))
            ring_rows.append((name, {"rooms": m, "bodies": n, "build": t_build,
                                     **measure(f, lim, memin)}))
        summary = _summary(random_rows + ring_rows, memin)
    finally:
        memin.close()
    load_after = os.getloadavg()[0]
    head = (
        "| case | states | transitions | Hopcroft (dead state incl.) | Hopcroft time "
        "| heuristic | heuristic time | exact | exact time | exact CPU | proven minimal "
        "| MeMin | MeMin time | MeMin CPU | CPU ratio exact / MeMin |"
    )
    rule = "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|"
    lines = [
        f"Random partial Moore machines (3 observations, 2 outputs); exact time limit {limit:g} s "
        f"({LONG_LIMIT:g} s for random n=200), the same for MeMin.",
        "",
        head,
        rule,
        *(_row(c, r) for c, r in random_rows),
        "",
        f"Ring filters, n bodies in m rooms, \"together?\"; exact time limit {limit:g} s "
        f"({LONG_LIMIT:g} s for ring m=9 n=2), the same for MeMin.",
        "",
        head,
        rule,
        *(_row(c, r) for c, r in ring_rows),
        "",
        "Beside MeMin, CPU time (the ratio is ours / MeMin's):",
        "",
        *_beside(random_rows + ring_rows),
        "",
        *summary,
        f"- Machine: {os.cpu_count()} cores, load average {load_before:.1f} at the start of "
        f"this run and {load_after:.1f} at the end"
        + (" (shared with other work: wall times are inflated, CPU times somewhat; the ratios, "
           "measured side by side in this one run, are what count)"
           if max(load_before, load_after) > 1.5 else " (quiet)")
        + ". The time limits are wall-clock limits.",
    ]
    return {"random": [r for _, r in random_rows], "rings": [r for _, r in ring_rows],
            "markdown": "\n".join(lines)}


if __name__ == "__main__":
    import sys

    print(run(quick="--quick" in sys.argv[1:])["markdown"])
