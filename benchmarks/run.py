"""Run every benchmark and write benchmarks/RESULTS.md with the machine's figures.

    python -m benchmarks.run            # full run, writes RESULTS.md
    python -m benchmarks.run --quick    # seconds, prints only
    python -m benchmarks.run decomposition filter   # selected benchmarks

Each ``benchmarks/bench_<topic>.py`` exposes ``run(quick) -> dict`` with a ``"markdown"`` table
measured side by side with its peer in the same run.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
TOPICS = ["decomposition", "filter", "freegroup", "homotopy", "bodies", "reduction", "live",
          "simulate"]
PEERS = ["shapely", "numpy", "scipy", "automata-lib", "hmmlearn", "sympy", "python-sat",
         "paho-mqtt"]
TOPICS += ["advise"]  # the placement advisor (issue 12), on its own line to merge cleanly


def machine() -> str:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f", {kb / 2**20:.0f} GiB RAM"
    except (OSError, ValueError, IndexError):
        pass
    versions = []
    for name in PEERS:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    return (f"{cpu}, {os.cpu_count()} cores{mem}; {platform.system()} {platform.release()}; "
            f"Python {platform.python_version()}; " + ", ".join(versions))


def _sections(text: str) -> dict[str, str]:
    """The ``## topic`` sections of an existing RESULTS.md, by topic."""
    out: dict[str, str] = {}
    for chunk in text.split("\n## ")[1:]:
        topic = chunk.split("\n", 1)[0].strip()
        out[topic] = "## " + chunk.rstrip() + "\n"
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("topics", nargs="*", default=TOPICS)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    sections = []
    for topic in args.topics:
        try:
            module = importlib.import_module(f"benchmarks.bench_{topic}")
        except ModuleNotFoundError:
            print(f"(no benchmark for {topic})", file=sys.stderr)
            continue
        print(f"running {topic} …", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        result = module.run(quick=args.quick)
        took = time.perf_counter() - t0
        doc = (module.__doc__ or "").strip()
        sections.append(f"## {topic}\n\n{doc}\n\n{result['markdown']}\n\n"
                        f"_(this benchmark took {took:.0f} s)_\n")
        print(result["markdown"], flush=True)
    if args.quick:
        return 0
    stamp = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    sections = [s.replace("_(this benchmark took", f"_(measured {stamp}; this benchmark took", 1)
                for s in sections]
    # a partial run replaces only its own sections and keeps the others as they were measured
    results = HERE / "RESULTS.md"
    kept = _sections(results.read_text(encoding="utf-8")) if results.exists() else {}
    fresh = {s.split("\n", 1)[0][3:].strip(): s for s in sections}
    kept.update(fresh)
    sections = [kept[t] for t in TOPICS if t in kept] + [
        v for k, v in kept.items() if k not in TOPICS]
    head = ("# Benchmark results\n\n"
            "Written by `python -m benchmarks.run` (see README.md beside this file). Every figure "
            "below was measured in one run, beside its peer, on this machine:\n\n"
            f"- machine: {machine()}\n- last written: {stamp}\n\n"
            "Ratios compare beamfilter with the peer in the same run; absolute times depend on "
            "the machine and its load (each section says when it was measured).\n\n")
    (HERE / "RESULTS.md").write_text(head + "\n".join(sections), encoding="utf-8")
    print(f"wrote {HERE / 'RESULTS.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
