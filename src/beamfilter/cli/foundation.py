"""Commands on environments: validate, regions, locate, plot, graph, simulate."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from beamfilter.cli.common import (
    ENV,
    handles_errors,
    load,
    parse_point,
    print_json,
    print_notes,
    read_polyline,
    stderr,
    stdout,
)
from beamfilter.words import format_word


def register(app: typer.Typer) -> None:
    app.command()(validate)
    app.command()(regions)
    app.command()(locate)
    app.command()(plot)
    app.command()(graph)
    app.command("simulate")(simulate_cmd)


@handles_errors
def validate(env: str = ENV) -> None:
    """Check an environment file; exit 1 with the offending feature if it is invalid."""
    plan = load(env)
    d = plan.decomposition
    e = plan.environment
    print_notes(plan)
    stdout.print(f"{env}: valid — {len(e.obstacles)} obstacles, {len(e.beams)} beams, "
                 f"{len(d.regions)} regions, {len(d.intervals)} intervals")


@handles_errors
def regions(env: str = ENV, json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """List the regions and the edges of the region graph G."""
    plan = load(env)
    g = plan.graph
    print_notes(plan)
    if json:
        print_json(g.to_json())
        return
    table = Table(title=f"{len(g.decomposition.regions)} regions")
    for col in ("id", "sample", "area", "simply connected", "encloses"):
        table.add_column(col)
    for r in g.decomposition.regions:
        area = f"{r.area:.4g}" if r.bounded else "unbounded"
        table.add_row(r.id, f"({r.sample[0]:.3g}, {r.sample[1]:.3g})", area,
                      "yes" if r.simply_connected else "no", ", ".join(r.encloses) or "—")
    stdout.print(table)
    edges = Table(title=f"{len(g.edges)} edges of G")
    for col in ("source", "observation", "target", "beam", "interval"):
        edges.add_column(col)
    ids = g.region_ids
    for e in g.edges:
        edges.add_row(ids[e.source], str(e.observation), ids[e.target], e.beam, e.interval)
    stdout.print(edges)


@handles_errors
def locate(env: str = ENV, x: float = typer.Argument(..., metavar="X", help="x coordinate"),
           y: float = typer.Argument(..., metavar="Y", help="y coordinate")) -> None:
    """Print the id of the region containing the point (X, Y)."""
    plan = load(env)
    stdout.print(plan.decomposition.locate(x, y).id)


@handles_errors
def plot(
    env: str = ENV,
    output: Path = typer.Option(..., "-o", "--output", help="Picture file (.png or .svg)."),
    highlight: str = typer.Option("", help="Comma-separated region ids to highlight."),
    path: Path | None = typer.Option(None, help="JSON file with a polyline [[x, y], ...] to "
                                                "draw (start: circle, end: square)."),
    show_graph: bool = typer.Option(False, "--graph", help="Draw the region graph G."),
    word: str | None = typer.Option(None, help="A sensor word (for --steps / --sample-path)."),
    steps: bool = typer.Option(False, "--steps", help="Panels of the possible regions per step."),
    sample_path: bool = typer.Option(False, "--sample-path",
                                     help="Draw one concrete path spelling --word."),
    start: str | None = typer.Option(None, metavar="X,Y", help="Start point X,Y for --word."),
    basepoint: str | None = typer.Option(None, metavar="X,Y",
                                         help="Basepoint X,Y for --class."),
    klass: str | None = typer.Option(None, "--class",
                                     help="Draw a representative loop of this homotopy class."),
) -> None:
    """Draw the environment: obstacles, beams, regions; or G, filter steps, paths, classes."""
    from beamfilter.plotting import plot_environment, plot_graph, save_figure

    if output.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise typer.BadParameter("output must end in .png, .svg or .pdf", param_hint="-o")
    plan = load(env)
    start_pt = parse_point(start, "--start") if start else None
    if steps or sample_path:
        if word is None:
            raise typer.BadParameter("--steps and --sample-path need --word")
        from beamfilter.cli.filtering import draw_sample_path, draw_steps

        if steps:
            draw_steps(plan, word, output, start_pt)
        else:
            draw_sample_path(plan, word, output, start_pt)
    elif klass is not None:
        if basepoint is None:
            raise typer.BadParameter("--class needs --basepoint X,Y")
        from beamfilter.cli.homotopy import draw_class

        draw_class(plan, klass, parse_point(basepoint, "--basepoint"), output)
    else:
        polyline = read_polyline(path) if path is not None else None
        name = plan.title
        print_notes(plan)
        if show_graph:
            ax = plot_graph(plan.graph, title=f"{name}: the region graph G")
        else:
            wanted = [h for h in highlight.split(",") if h]
            for h in wanted:
                plan.region_index(h)
            shown = "regions, obstacles and beams"
            if wanted:
                shown += f", {', '.join(wanted)} highlighted"
            if polyline:
                shown += ", with a path"
            if plan.paired:
                shown += "; " + ", ".join(f"the pair {'|'.join(p.labels)} as one directed beam "
                                          f"{p.label}" for p in plan.pairs)
            ax = plot_environment(plan.decomposition, highlight=wanted, path=polyline,
                                  title=f"{name}: {shown}")
        save_figure(ax, str(output))
    stderr.print(f"wrote {output}")


@handles_errors
def graph(env: str = ENV,
          format: str = typer.Option("dot", "--format", help="dot or json.")) -> None:
    """Export the region graph G as Graphviz DOT or JSON."""
    if format not in ("dot", "json"):
        raise typer.BadParameter("format must be dot or json", param_hint="--format")
    plan = load(env)
    g = plan.graph
    print_notes(plan)
    if format == "json":
        print_json(g.to_json())
    else:
        stdout.out(g.to_dot(), end="")


@handles_errors
def simulate_cmd(
    env: str = ENV,
    steps: int = typer.Option(20, min=0, help="Number of polyline segments."),
    seed: int | None = typer.Option(None, help="Random seed (reproducible paths)."),
    start: str | None = typer.Option(None, metavar="X,Y",
                                     help="Start point X,Y (default: random)."),
    closed: bool = typer.Option(False, help="Return to the start (a loop path)."),
    json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Simulate a body: print its sensor word and true region sequence."""
    plan = load(env)
    start_pt = parse_point(start, "--start") if start else None
    sim = plan.simulate(steps, seed=seed, start=start_pt, closed=closed)
    if plan.paired:
        stderr.print("note: the word is what the beams report (both beams of a pair); the "
                     "regions, one after each observation, are the plan's (those of the paired "
                     "environment)", highlight=False, soft_wrap=True)
    if json:
        print_json(sim.to_json())
        return
    stdout.print(f"word:    {format_word(sim.word) or '(empty)'}")
    stdout.print(f"regions: {' '.join(sim.regions)}")
