"""``beamfilter batch MANIFEST``: every site of a fleet, on Dask (docs/batch.md).

``beamfilter batch MANIFEST [--scheduler ADDRESS] [--workers N] [-o RESULTS_DIR] [--resume]
[--bucket 1h] [--homotopy] [--winding] [--memory-limit auto] [--piece-size 32MB] [--json]``

Results on stdout (a table of the sites, or one JSON document), the progress bar, the dashboard
link and "wrote FILE" lines on stderr. Exit 0 when every row ran; 1 when a row was bad or a site
failed (the others are written all the same); 2 for bad usage.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from beamfilter.cli.common import handles_errors, print_json, stderr, stdout

_UNITS = {"s": 1, "sec": 1, "m": 60, "min": 60, "h": 3600, "hr": 3600, "d": 86400, "w": 604800}
_SIZES = {"": 1, "b": 1, "kb": 1 << 10, "mb": 1 << 20, "gb": 1 << 30}


def register(app: typer.Typer) -> None:
    app.command("batch")(batch_cmd)


def parse_duration(text: str) -> float:
    """``1h``, ``15min``, ``30s``, ``1d`` or plain seconds → seconds (usage error otherwise)."""
    match = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([a-z]*)\s*", text.lower())
    if match is None or match.group(2) not in ("", *_UNITS):
        raise typer.BadParameter(f"{text!r} is not a duration like 1h, 15min, 30s or 1d",
                                 param_hint="--bucket")
    seconds = float(match.group(1)) * _UNITS.get(match.group(2), 1)
    if seconds <= 0:
        raise typer.BadParameter("must be positive", param_hint="--bucket")
    return seconds


def parse_size(text: str) -> int:
    """``32MB``, ``512kB``, ``1GB`` or bytes → bytes (usage error otherwise)."""
    match = re.fullmatch(r"\s*(\d+)\s*([a-z]*)\s*", text.lower())
    if match is None or match.group(2) not in _SIZES or int(match.group(1)) <= 0:
        raise typer.BadParameter(f"{text!r} is not a size like 32MB", param_hint="--piece-size")
    return int(match.group(1)) * _SIZES[match.group(2)]


@handles_errors
def batch_cmd(
    manifest: Path = typer.Argument(..., help="Manifest of sites: CSV, JSON Lines or Parquet "
                                               "(columns site, environment, log, ...)."),
    scheduler: str | None = typer.Option(None, "--scheduler",
                                         help="A running Dask scheduler, tcp://host:8786 "
                                              "(default: an embedded local cluster)."),
    workers: int | None = typer.Option(None, "--workers", min=1,
                                       help="Worker processes of the local cluster "
                                            "(default: one per core)."),
    output: Path = typer.Option(Path("batch-results"), "-o", "--output",
                                help="Results folder."),
    resume: bool = typer.Option(False, "--resume",
                                help="Skip the sites an earlier run finished with the same "
                                     "inputs."),
    bucket: str = typer.Option("1h", "--bucket",
                               help="Time bucket of the occupancy over time (1h, 15min, 1d)."),
    homotopy: bool = typer.Option(False, "--homotopy",
                                  help="Count homotopy classes (sites with a start x,y)."),
    winding: bool = typer.Option(False, "--winding",
                                 help="Winding vectors (sites with a start x,y)."),
    memory_limit: str = typer.Option("auto", "--memory-limit",
                                     help="Memory per local worker, e.g. 2GB (default: the "
                                          "machine's memory shared)."),
    piece_size: str = typer.Option("32MB", "--piece-size",
                                   help="Logs longer than two pieces are filtered in pieces "
                                        "of about this size, in parallel."),
    json: bool = typer.Option(False, "--json", help="Print one JSON document."),
) -> None:
    """Filter every site of a manifest on Dask and write summary.csv, Parquet and an HTML
    overview (docs/batch.md)."""
    from beamfilter.batch.engine import run_batch
    from beamfilter.batch.site import Options, SiteResult

    if scheduler is not None and workers is not None:
        raise typer.BadParameter("--workers is for the local cluster; a scheduler has its own",
                                 param_hint="--workers")
    options = Options(bucket=parse_duration(bucket), homotopy=homotopy, winding=winding,
                      piece_bytes=parse_size(piece_size))
    # the cluster's own log lines (a worker restarted, a port taken) are not ours to print
    logging.getLogger("distributed").setLevel(logging.ERROR)
    progress = Progress(TextColumn("[bold]sites"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[events]:,} events"), TimeElapsedColumn(),
                        console=stderr, transient=False)
    task: dict[str, Any] = {}
    reported: set[int] = set()

    def started(total: int, dashboard: str | None) -> None:
        if dashboard:
            stderr.print(f"Dask dashboard: {dashboard}", highlight=False, soft_wrap=True)
        if total:
            progress.start()
            task["id"] = progress.add_task("sites", total=total, events=0)
            task["events"] = 0

    def finished(result: SiteResult) -> None:
        task["events"] += result.events
        progress.update(task["id"], advance=1, events=task["events"])
        if result.error is not None:
            reported.add(result.row)
            progress.console.print(_failure(result), soft_wrap=True)

    try:
        report = run_batch(manifest, output, scheduler=scheduler, workers=workers,
                           memory_limit=_memory(memory_limit), resume=resume, options=options,
                           on_start=started, on_result=finished)
    finally:
        progress.stop()
    bad_rows = {bad.row for bad in report.bad_rows}
    for r in report.failed:  # those that failed before a task ran (a missing file)
        if r.row not in reported | bad_rows:
            stderr.print(_failure(r), soft_wrap=True)
    for bad in report.bad_rows:
        stderr.print(f"[yellow]skipped[/] {escape(str(bad))}", soft_wrap=True)
    if report.resumed:
        stderr.print(f"{report.resumed} sites taken from the earlier run (--resume)",
                     soft_wrap=True)
    for path in report.files:
        stderr.print(f"wrote {path}", highlight=False, soft_wrap=True)
    if json:
        print_json({"manifest": str(report.manifest), "output": str(report.out_dir),
                    "rows": len(report.results), "computed": report.computed,
                    "resumed": report.resumed, "failed": len(report.failed),
                    "bad_rows": [{"row": b.row, "site": b.site, "problem": b.problem}
                                 for b in report.bad_rows],
                    "events": report.events, "seconds": round(report.seconds, 3),
                    "sites": [_site_json(r) for r in report.results]})
    else:
        stdout.print(_table(report.results))
        rate = report.events / report.seconds if report.seconds > 0 else 0.0
        stderr.print(f"{len(report.results)} rows, {report.events:,} events in "
                     f"{report.seconds:.1f} s ({rate:,.0f} events/s)", soft_wrap=True)
    if report.failed:
        raise typer.Exit(1)


def _failure(r: Any) -> str:
    return f"[red]site {escape(r.site)} (row {r.row}) failed:[/] {escape(r.error or '')}"


def _memory(text: str) -> str | int:
    return text if text == "auto" else parse_size(text)


def _site_json(r: Any) -> dict[str, Any]:
    return {"row": r.row, "site": r.site, "events": r.events, "rejected": r.rejected,
            "consistent": r.consistent, "first_impossible": r.first_impossible,
            "first_impossible_at": r.first_impossible_at, "final": list(r.final),
            "sequences": r.sequences, "answer": r.answer,
            "homotopy_classes": r.homotopy_classes, "winding": r.winding, "error": r.error}


def _table(results: Any) -> Table:
    from beamfilter.live.counts import format_count

    table = Table(title="sites")
    for col in ("row", "site", "events", "rejected", "log", "first impossible", "final",
                "sequences"):
        table.add_column(col, justify="right" if col in ("row", "events", "rejected") else "left")
    for r in results:
        if r.error is not None:
            status = f"[red]error: {escape(r.error)}[/]"
        else:
            status = "consistent" if r.consistent else "[yellow]impossible[/]"
        first = "" if r.first_impossible is None else (
            f"step {r.first_impossible + 1}"
            + (f" ({escape(r.first_impossible_at)})" if r.first_impossible_at else ""))
        table.add_row(str(r.row), escape(r.site), f"{r.events:,}", f"{r.rejected:,}", status,
                      first, " ".join(r.final) or "—", escape(format_count(r.sequences)))
    return table
