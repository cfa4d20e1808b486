"""``beamfilter advise ENV --goal GOAL``: where to put the beams (docs/advise.md)."""

from __future__ import annotations

import json as jsonlib
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from beamfilter.cli.common import (
    ENV,
    EXIT_IMPOSSIBLE,
    fail,
    handles_errors,
    print_json,
    stderr,
    stdout,
)
from beamfilter.errors import BeamfilterError

GOAL_HELP = ("sufficient (fewest, shortest beams making every region simply connected), perfect "
             "(one directed beam per obstacle to the wall), ddd (own labels, pairs for undirected "
             "beams) or tight (the --budget beams that most cut ambiguity).")


def register(app: typer.Typer) -> None:
    app.command()(advise)


def _read(env: str) -> tuple[Any, Any]:
    """The environment and the GeoJSON it was read from (to write back untouched)."""
    from beamfilter.io.geojson import load_environment

    if env == "-":
        text = sys.stdin.read()
    else:
        if not Path(env).exists():
            raise BeamfilterError(f"environment file {env!r} does not exist")
        text = Path(env).read_text(encoding="utf-8-sig")
    environment = load_environment(text if text.lstrip().startswith("{") else env)
    return environment, jsonlib.loads(text)


@handles_errors
def advise(
    env: str = ENV,
    goal: str = typer.Option(..., "--goal", help=GOAL_HELP),
    budget: int | None = typer.Option(None, "--budget", min=0,
                                      help="tight: how many beams to add."),
    keep: bool = typer.Option(False, "--keep",
                              help="perfect: keep the existing beams (result: sufficient)."),
    walks: int = typer.Option(20, "--walks", min=1, help="tight: simulated walks."),
    steps: int = typer.Option(30, "--steps", min=1, help="tight: segments per walk."),
    seed: int = typer.Option(0, "--seed", help="tight: seed of the walks and candidates."),
    candidates: int = typer.Option(200, "--candidates", min=1,
                                   help="tight: at most this many candidate segments."),
    output: Path | None = typer.Option(None, "-o", "--output",
                                       help="Write the new plan (GeoJSON) here."),
    plot: Path | None = typer.Option(None, "--plot", help="Before/after picture (.png/.svg)."),
    json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Propose beams that meet a goal; print each added beam, its length and why.

    The plan written with -o keeps every input feature and adds the beams with "added": true.
    Exit 3 when the goal cannot be met. Definitions, optimality and limits: docs/advise.md.
    """
    from beamfilter.advise import GOALS, GoalImpossibleError
    from beamfilter.advise import advise as run_advice

    if goal not in GOALS:
        raise typer.BadParameter(f"expected one of {', '.join(GOALS)}, got {goal!r}",
                                 param_hint="--goal")
    if goal == "tight" and budget is None:
        raise typer.BadParameter("--goal tight needs --budget K", param_hint="--budget")
    if goal != "tight" and budget is not None:
        raise typer.BadParameter("--budget applies to --goal tight only", param_hint="--budget")
    if keep and goal != "perfect":
        raise typer.BadParameter("--keep applies to --goal perfect only", param_hint="--keep")
    if plot is not None and plot.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise typer.BadParameter("the picture must end in .png, .svg or .pdf", param_hint="--plot")
    environment, raw = _read(env)
    try:
        with _progress(goal) as tick:
            advice = run_advice(environment, goal, budget=budget, keep=keep, walks=walks,
                                steps=steps, seed=seed, candidates=candidates, progress=tick)
    except GoalImpossibleError as exc:
        fail(f"goal {goal} cannot be met: {exc}", EXIT_IMPOSSIBLE)
    if output is not None:
        text = jsonlib.dumps(advice.to_geojson(raw), indent=1)
        output.write_text(text + "\n", encoding="utf-8")
        stderr.print(f"wrote {output}")
    if plot is not None:
        from beamfilter.advise.picture import plot_advice

        plot_advice(environment, advice, str(plot))
        stderr.print(f"wrote {plot}")
    if json:
        print_json({**advice.to_json(), "output": None if output is None else str(output),
                    "plot": None if plot is None else str(plot)})
    else:
        _print(advice)
    if advice.achieved.startswith("not "):
        raise typer.Exit(EXIT_IMPOSSIBLE)


class _progress:
    """A progress bar on stderr for long runs (only on a terminal), as a ``tick(done, total)``."""

    def __init__(self, goal: str) -> None:
        console = Console(stderr=True)
        self.bar = Progress(TextColumn(f"advise {goal}"), BarColumn(), TaskProgressColumn(),
                            TimeElapsedColumn(), console=console, transient=True,
                            disable=not console.is_terminal)
        self.task = self.bar.add_task(goal, total=None)

    def __enter__(self) -> Any:
        self.bar.start()

        def tick(done: int, total: int) -> None:
            self.bar.update(self.task, completed=done, total=total)

        return tick

    def __exit__(self, *exc: object) -> None:
        self.bar.stop()


def _print(advice: Any) -> None:
    if advice.already_met and not advice.added:
        stdout.print(f"goal {advice.goal}: already met ({advice.achieved}); nothing added")
    else:
        table = Table(title=f"goal {advice.goal}: {len(advice.added)} beam(s) added")
        for col in ("#", "beam", "label", "from", "to", "length", "why"):
            table.add_column(col)
        for k, a in enumerate(advice.added, start=1):
            b = a.beam
            ray = " (ray)" if b.ray else ""
            table.add_row(str(k), b.id, b.label, f"{a.joins[0]} ({b.p[0]:.4g}, {b.p[1]:.4g})",
                          f"{a.joins[1]} ({b.q[0]:.4g}, {b.q[1]:.4g}){ray}",
                          f"{a.length:.4g}", a.reason)
        stdout.print(table)
        stdout.print(f"total length {advice.total_length:.4g}; achieved: {advice.achieved}"
                     + ("" if advice.exact else " (heuristic: see the notes and docs/advise.md)"))
    if advice.removed:
        stdout.print(f"removed: {', '.join(advice.removed)}")
    for bid, label in advice.relabeled.items():
        stdout.print(f"relabel: beam {bid} gets the label {label}")
    if advice.curve:
        curve = Table(title="ambiguity on the simulated walks")
        for col in ("beams added", "mean possible share", "mean possible regions", "regions"):
            curve.add_column(col)
        for row in advice.curve:
            curve.add_row(str(row["beams"]), f"{row['share']:.4f}",
                          f"{row['possible_regions']:.3f}", str(row["regions"]))
        stdout.print(curve)
    for note in advice.notes:
        stdout.print(f"note: {note}")


def demo(console: Console, outdir: Path) -> None:
    """The paper's figures advised: fix the enclosing region, perfect collections, pictures."""
    from beamfilter import examples
    from beamfilter.advise import advise as run_advice
    from beamfilter.advise.picture import plot_advice

    for name, goal in (("insufficient", "sufficient"), ("fig1", "perfect"),
                       ("fig3b", "perfect")):
        env = examples.plan(name).environment
        advice = run_advice(env, goal)
        beams = ", ".join(f"{a.beam.id} {a.joins[0]}→{a.joins[1]} ({a.length:.3g})"
                          for a in advice.added)
        picture = outdir / f"advise_{name}_{goal}.png"
        plot_advice(env, advice, str(picture))
        console.print(f"{name}.geojson --goal {goal}: {beams or 'nothing'} → {advice.achieved}; "
                      f"picture: {picture}")
