"""Fleets on Dask (issue 13): `beamfilter batch` on 1 and 2 workers, beside the serial loop of
`beamfilter filter` + `beamfilter sequences --count` calls and an in-process loop over the
library; one 10^7-event log in pieces on 2 workers beside one process.

Fixture: 500 sites × 20,000 events (quick: 40 × 2,000; the section below says which size was
run: ``BEAMFILTER_BENCH_BATCH=50x20000,1000000`` scales it down on a busy machine), CSV logs
``t,label,dir`` written from random walks on ``G`` (:func:`beamfilter.batch.fleet.make_fleet`)
over three plans (the paper's Fig. 3b with indistinguishable beams, Fig. 1 and Fig. 7),
generated once and cached under ``benchmarks/.cache/`` (git-ignored). Per site the batch reads
the log, filters it (final regions, first impossible event, occupancy per hour) and counts the
region sequences exactly.

- **batch, N workers**: :func:`beamfilter.batch.run_batch` on an embedded ``LocalCluster`` of N
  processes, started beforehand (its start-up is reported apart); every site computed
  (no ``--resume``).
- **library loop**: in this process, for each site ``read_events`` → ``events_to_word`` →
  ``RegionFilter.run_codes`` → ``PossibleSequences.count`` (what ``filter`` and ``sequences``
  do), on the first 100 sites (or all, if fewer), extrapolated to the fleet by its events.
- **CLI loop**: ``beamfilter filter ENV --log LOG --json`` and ``beamfilter sequences ENV --log
  LOG --count --json`` as subprocesses, on 10 sites (quick: 4), extrapolated by events.
- **one long log**: 10^7 events (quick: 2·10^5) of Fig. 3b in one CSV file: the batch on 2
  workers splits it in 16 pieces whose filter states compose (:mod:`beamfilter.batch.chunks`),
  beside :func:`beamfilter.batch.compute_site` reading it whole in this process.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from beamfilter import Plan, examples
from beamfilter.batch.engine import local_client, run_batch
from beamfilter.batch.fleet import make_fleet, random_walk, write_log
from beamfilter.batch.manifest import read_manifest
from beamfilter.batch.reading import file_digest
from beamfilter.batch.site import Options, compute_site
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.filters.tables import encode_word
from beamfilter.io.logs import events_to_word, read_events

HERE = Path(__file__).resolve().parent
CACHE = HERE / ".cache" / "batch"
PLANS = [examples.path("fig3b"), examples.path("fig1"), examples.path("fig7")]
BEAMFILTER = Path(sys.executable).parent / "beamfilter"


def _fleet(sites: int, events: int) -> Path:
    folder = CACHE / f"fleet-{sites}x{events}"
    stamp = folder / "done"
    if not stamp.exists():
        shutil.rmtree(folder, ignore_errors=True)
        make_fleet(folder, PLANS, sites, events, seed=13, suffix=".csv")
        stamp.write_text("ok\n")
    return folder / "manifest.csv"


def _long_log(events: int) -> Path:
    folder = CACHE / f"long-{events}"
    manifest = folder / "manifest.csv"
    if not (folder / "done").exists():
        shutil.rmtree(folder, ignore_errors=True)
        plan = Plan.load(PLANS[0])
        g = plan.graph
        _, word = random_walk(g, events, seed=21)
        write_log(folder / "long.csv", word, plan.alphabet, spacing=0.5)
        with manifest.open("w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["site", "environment", "log"])
            w.writerow(["long", str(PLANS[0]), "long.csv"])
        (folder / "done").write_text("ok\n")
    return manifest


def _batch(manifest: Path, workers: int, out: Path, options: Options) -> dict[str, Any]:
    t0 = time.perf_counter()
    client = local_client(workers, dashboard=None)
    started = time.perf_counter() - t0
    try:
        t = time.perf_counter()
        report = run_batch(manifest, out, client=client, options=options)
        took = time.perf_counter() - t
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert not report.failed, report.failed[:1]
    return {"seconds": took, "startup": started, "events": report.events, "report": report}


def _library(manifest: Path, sample: int) -> dict[str, Any]:
    sites = read_manifest(manifest).sites[:sample]
    graphs: dict[Path, Any] = {}
    events = 0
    t = time.perf_counter()
    for s in sites:
        if s.environment not in graphs:
            plan = Plan.load(s.environment)
            graphs[s.environment] = (plan.graph, plan.alphabet)
        g, alphabet = graphs[s.environment]
        word = events_to_word(read_events(s.logs[0], alphabet=alphabet), alphabet)
        codes = encode_word(g, word)
        RegionFilter(g).run_codes(codes, keep=False)
        PossibleSequences(g, codes).count()
        events += len(word)
    return {"seconds": time.perf_counter() - t, "events": events}


def _cli(manifest: Path, sample: int) -> dict[str, Any]:
    sites = read_manifest(manifest).sites[:sample]
    events = sum(len(read_events(s.logs[0])) for s in sites)
    t = time.perf_counter()
    for s in sites:
        for args in (["filter", str(s.environment), "--log", str(s.logs[0]), "--json"],
                     ["sequences", str(s.environment), "--log", str(s.logs[0]), "--count",
                      "--json"]):
            res = subprocess.run([str(BEAMFILTER), *args], capture_output=True, text=True,
                                 check=False)
            assert res.returncode in (0, 3), res.stderr
            json.loads(res.stdout)
    return {"seconds": time.perf_counter() - t, "events": events}


def _scale(quick: bool) -> tuple[int, int, int]:
    """Sites, events per site, events of the long log: the issue's sizes, or a quick run, or
    ``BEAMFILTER_BENCH_BATCH=SITESxEVENTS,LONG`` (e.g. ``50x20000,1000000``) on a busy machine."""
    if quick:
        return 40, 2_000, 200_000
    spec = os.environ.get("BEAMFILTER_BENCH_BATCH")
    if spec:
        fleet, long = spec.split(",")
        sites, events = fleet.lower().split("x")
        return int(sites), int(events), int(long)
    return 500, 20_000, 10_000_000


def run(quick: bool = False) -> dict[str, Any]:
    sites, per_site, long_events = _scale(quick)
    load_before = os.getloadavg()[0]
    manifest = _fleet(sites, per_site)
    opts = Options()
    work = CACHE / "out"
    one = _batch(manifest, 1, work / "w1", opts)
    two = _batch(manifest, 2, work / "w2", opts)
    assert [r.final for r in one["report"].results] == [r.final for r in two["report"].results]
    lib = _library(manifest, min(sites, 100))
    cli = _cli(manifest, 4 if quick else 10)
    total = one["events"]
    rate = {name: d["events"] / d["seconds"] for name, d in
            (("one", one), ("two", two), ("lib", lib), ("cli", cli))}

    long_manifest = _long_log(long_events)
    size = (long_manifest.parent / "long.csv").stat().st_size
    pieces = Options(piece_bytes=max(1, size // 16))
    chunked = _batch(long_manifest, 2, work / "long", pieces)
    site = read_manifest(long_manifest).sites[0]
    t = time.perf_counter()
    whole = compute_site(site, "", file_digest(site.environment), Options())
    whole_s = time.perf_counter() - t
    got = chunked["report"].results[0]
    same = (got.final, got.first_impossible, got.sequences, got.occupancy) == (
        whole.final, whole.first_impossible, whole.sequences, whole.occupancy)
    assert same, "the pieces composed to another answer"

    rows = [
        ("`beamfilter batch`, 1 worker", one["seconds"], rate["one"], "measured"),
        ("`beamfilter batch`, 2 workers", two["seconds"], rate["two"], "measured"),
        ("library loop in one process", total / rate["lib"], rate["lib"],
         f"{lib['events']:,} events measured, extrapolated"),
        ("`beamfilter filter` + `sequences --count` per site", total / rate["cli"], rate["cli"],
         f"{cli['events']:,} events measured, extrapolated"),
    ]
    lines = [
        f"Fleet: {sites} sites × {per_site:,} events = {total:,} events; Dask start-up "
        f"{one['startup']:.1f} s (1 worker), {two['startup']:.1f} s (2 workers), not counted.",
        "",
        "| how | seconds for the fleet | events/s | vs library loop | note |",
        "|---|---:|---:|---:|---|",
    ]
    for name, secs, r, note in rows:
        lines.append(f"| {name} | {secs:,.1f} | {r:,.0f} | {r / rate['lib']:.2f}× | {note} |")
    lines += [
        "",
        f"Scaling 1 → 2 workers: **{rate['two'] / rate['one']:.2f}×**; batch on 2 workers vs "
        f"the serial CLI loop: **{rate['two'] / rate['cli']:.1f}×**.",
        "",
        f"One log of {long_events:,} events ({size / 2**20:,.0f} MiB CSV, its count of region "
        f"sequences has {len(whole.sequences or '')} digits):",
        "",
        "| how | seconds | events/s |",
        "|---|---:|---:|",
        f"| one process, read whole (`compute_site`) | {whole_s:,.1f} | "
        f"{long_events / whole_s:,.0f} |",
        f"| 2 workers, {got.pieces} pieces composed | {chunked['seconds']:,.1f} | "
        f"{long_events / chunked['seconds']:,.0f} |",
        "",
        f"Pieces on 2 workers vs one process: **{whole_s / chunked['seconds']:.2f}×** (same "
        "final regions, first impossible event, count and occupancy).",
        "",
        f"Machine load (1-minute average) {load_before:.1f} before, {os.getloadavg()[0]:.1f} "
        f"after, on {os.cpu_count()} cores: other work shares the cores, so the scaling ratio "
        "is a floor.",
    ]
    return {"markdown": "\n".join(lines), "rates": rate}
