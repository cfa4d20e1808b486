"""Simulated fleets for tests, benchmarks and examples: many sites with long logs, fast.

A log is a random walk on the region graph ``G`` (each step an edge out of the current region,
chosen uniformly), so every log is a word some path produces, and a walk of ``n`` events costs
``n`` choices — unlike the geometric simulator (:func:`beamfilter.simulate.simulate`), which
moves a body through the plan and is far too slow for millions of events. Events are spaced
``spacing`` seconds apart from ``start_time``.
"""

from __future__ import annotations

import csv
import json
import random
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation
from beamfilter.plan import Plan
from beamfilter.words import Alphabet

__all__ = ["FleetSite", "make_fleet", "random_walk", "write_log"]


def random_walk(graph: RegionGraph, steps: int, seed: int,
                start: int | None = None) -> tuple[int, list[Observation]]:
    """A random walk of ``steps`` edges on ``G``: its start region index and its word.

    Examples
    --------
    >>> from beamfilter.filters.region_filter import RegionFilter
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig7").graph
    >>> start, word = random_walk(g, 5, seed=1)
    >>> len(word), RegionFilter(g, [start]).run(word).consistent
    (5, True)
    """
    rng = random.Random(seed)
    out: dict[int, list[tuple[int, Observation]]] = {}
    for e in graph.edges:
        out.setdefault(e.source, []).append((e.target, e.observation))
    movable = sorted(out)
    u = rng.choice(movable) if start is None else start
    first = u
    word: list[Observation] = []
    for _ in range(steps):
        choices = out.get(u)
        if not choices:
            break
        u, obs = rng.choice(choices)
        word.append(obs)
    return first, word


def write_log(path: Path, word: Sequence[Observation], alphabet: Alphabet, *,
              start_time: float = 1.7e9, spacing: float = 5.0, seq: bool = False) -> None:
    """Write a word as an event log (``.jsonl`` or ``.csv`` by the suffix)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, o in enumerate(word):
        d = (-1 if o.negative else 1) if alphabet.directed[o.label] else None
        rows.append((round(start_time + i * spacing, 3), o.label, d, i if seq else None))
    with path.open("w", newline="") as f:
        if path.suffix.lower() == ".csv":
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(["t", "label", "dir", "seq"] if seq else ["t", "label", "dir"])
            for t, label, d, s in rows:
                cells = [t, label, "" if d is None else d]
                writer.writerow([*cells, s] if seq else cells)
        else:
            for t, label, d, s in rows:
                doc: dict[str, object] = {"t": t, "label": label, "dir": d}
                if seq:
                    doc["seq"] = s
                f.write(json.dumps(doc) + "\n")


@dataclass(frozen=True)
class FleetSite:
    """A generated site: its name, plan, log, the region its walk started in."""

    site: str
    environment: Path
    log: Path
    start_region: str
    events: int


def make_fleet(folder: Path, environments: Sequence[Path], sites: int, events: int, *,
               seed: int = 0, suffix: str = ".csv", spacing: float = 5.0,
               manifest: str = "manifest.csv") -> list[FleetSite]:
    """Write ``sites`` logs of ``events`` events each (plans used in turn) and a manifest.

    The manifest lists the environments by absolute path and the logs relative to ``folder``.
    Returns the sites in manifest order (the first site is manifest row 2).
    """
    folder.mkdir(parents=True, exist_ok=True)
    plans = []
    for env_path in environments:
        plan = Plan.load(env_path)
        # the walk is over the beams as a body meets them: a raw log, both members of a pair
        graph = plan.graph if not plan.paired else region_graph(plan.beams_decomposition)
        plans.append((Path(env_path).resolve(), graph, plan.alphabet))
    out: list[FleetSite] = []
    for k in range(sites):
        env_path, graph, alphabet = plans[k % len(plans)]
        start, word = random_walk(graph, events, seed=seed * 100_003 + k)
        log = folder / "logs" / f"site{k:04d}{suffix}"
        write_log(log, word, alphabet, start_time=1.7e9 + 86_400 * (k % 7), spacing=spacing)
        out.append(FleetSite(f"site{k:04d}", env_path, log, graph.region_ids[start], len(word)))
    with (folder / manifest).open("w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["site", "environment", "log"])
        for s in out:
            writer.writerow([s.site, str(s.environment), str(s.log.relative_to(folder))])
    return out
