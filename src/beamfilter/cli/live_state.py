"""``beamfilter state``: print, check, salvage a state file, and see or clear its quarantine."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from beamfilter.cli.common import handles_errors, print_json, stderr, stdout


@contextlib.contextmanager
def state_errors(path: Path | None) -> Iterator[None]:
    """SQLite errors met while the state file is used (a damaged page) as one clear line."""
    import sqlite3

    from beamfilter.live.store import damaged

    try:
        yield
    except sqlite3.DatabaseError as exc:
        raise damaged(path, exc) from exc


def consistent_text(s: dict[str, Any]) -> str:
    gaps = len(s.get("gaps") or ())
    tail = f", with {gaps} gap{'s' if gaps != 1 else ''}" if gaps else ""
    if s["consistent"]:
        return "yes" + tail
    return f"no ({s.get('impossible', '?')} impossible event(s){tail})"


def print_state(s: dict[str, Any]) -> None:
    from beamfilter.live.counts import format_count

    table = Table(show_header=False, box=None)
    table.add_column(style="bold")
    table.add_column()
    table.add_row("events", str(s["events"]))
    table.add_row("rejected inputs", str(s["rejected"]))
    if "duplicates" in s:
        table.add_row("duplicates ignored", str(s["duplicates"]))
    table.add_row("possible regions", " ".join(s["possible"]) or "—")
    table.add_row("possible sequences", format_count(s.get("sequences")))
    table.add_row("consistent", consistent_text(s))
    if s.get("quarantined"):
        table.add_row("quarantined", f"{s['quarantined']} event(s) (beamfilter state FILE "
                      "--quarantine)")
    stdout.print(table)
    for g in (s.get("gaps") or [])[-10:]:
        stdout.print(f"gap: {g['source']}: seq {g['first']} .. {g['last']} missing",
                     markup=False, highlight=False)


@handles_errors
def state_cmd(
    file: Path = typer.Argument(..., help="A state file written by beamfilter watch."),
    json: bool = typer.Option(False, "--json", help="Print JSON."),
    check: bool = typer.Option(False, "--check",
                               help="Check the file: SQLite's integrity check and the store's "
                                    "own invariants (exit 1 when a check fails)."),
    salvage: Path | None = typer.Option(None, "--salvage",
                                        help="Copy the readable events of a damaged file into "
                                             "this new state file."),
    quarantine: bool = typer.Option(False, "--quarantine",
                                    help="List the events held in quarantine."),
    clear_quarantine: bool = typer.Option(False, "--clear-quarantine",
                                          help="Drop the events held in quarantine."),
) -> None:
    """Print the persisted state of a watch run (checkpoint plus the events logged after it)."""
    from beamfilter.live.store import Store

    if sum((check, salvage is not None, quarantine, clear_quarantine)) > 1:
        raise typer.BadParameter("give one of --check, --salvage, --quarantine, "
                                 "--clear-quarantine")
    if check:
        _check(file, json)
        return
    if salvage is not None:
        from beamfilter.live.repair import salvage as run_salvage

        got = run_salvage(file, salvage)
        stderr.print(f"salvaged {got['events']} event(s), {got['rejected']} rejected input(s), "
                     f"{got['gaps']} gap(s) and {got['quarantined']} quarantined event(s) into "
                     f"{salvage}" + (f"; {got['unreadable_event_ids']} event id(s) could not be "
                                     "read" if got["unreadable_event_ids"] else ""))
        if json:
            print_json(got)
        return
    if clear_quarantine:
        with state_errors(file):
            store = Store(file)
            try:
                n = store.clear_quarantine()
            finally:
                store.close()
        stderr.print(f"dropped {n} quarantined event(s) from {file}")
        return
    store = Store(file, readonly=True)
    try:
        store.verify()
        with state_errors(file):
            if quarantine:
                held = store.quarantine()
            else:
                result = offline_state_of(store)
    finally:
        store.close()
    if quarantine:
        if json:
            print_json({"quarantine": held})
            return
        for q in held:
            stdout.print(f"{q['source']} seq {q['seq']} ({q['observation']}, {q['position']}): "
                         f"{q['reason']}", markup=False, highlight=False)
        if not held:
            stdout.print("nothing in quarantine")
        return
    if json:
        print_json(result)
    else:
        print_state(result)
        if result["rejected_by_reason"]:
            stdout.print("rejected: " + ", ".join(f"{k} {v}" for k, v in
                                                  result["rejected_by_reason"].items()),
                         markup=False, highlight=False)


def offline_state_of(store: Any) -> dict[str, Any]:
    """``offline_state`` of a store, with the environment it holds."""
    from beamfilter.live.watcher import offline_state

    return offline_state(stored_graph(store), store)


def stored_graph(store: Any) -> Any:
    """The region graph of the environment a state file holds: the one its watcher filtered
    over (a paired plan's paired environment, which declares no pairs itself)."""
    from beamfilter.graph.region_graph import region_graph
    from beamfilter.plan import Plan

    # the parsed object: text that does not look like JSON must not be opened as a path
    plan = Plan.load(store.environment_data())
    # a file written before watchers filtered paired plans over their paired environment holds
    # the beams as drawn, and events over their own labels: read it as it was written
    return region_graph(plan.beams_decomposition) if plan.paired else plan.graph


def _check(file: Path, json: bool) -> None:
    from beamfilter.live.repair import check

    def replay(store: Any) -> dict[str, Any]:
        from beamfilter.live.watcher import offline_state

        graph = stored_graph(store)
        a = offline_state(graph, store)
        b = offline_state(graph, store, from_start=True)
        return {"from_checkpoint": (a["possible"], a["impossible"]),
                "from_start": (b["possible"], b["impossible"])}

    result = check(file, replay)
    if json:
        print_json(result)
    else:
        for line in result["checked"]:
            stdout.print(f"checked: {line}", markup=False, highlight=False)
        for line in result["problems"]:
            stdout.print(f"problem: {line}", markup=False, highlight=False)
        stdout.print(f"{file}: " + ("ok" if result["ok"] else
                                    f"{len(result['problems'])} problem(s)"),
                     markup=False, highlight=False)
    if not result["ok"]:
        raise typer.Exit(1)
