"""``make demo``: the main job on the shipped examples (:mod:`beamfilter.examples`), one section
per capability.

Run as ``python -m beamfilter.demo [OUTDIR]`` (default ``out/demo``). Each command group contributes
a section through its ``demo(console, outdir)`` function.
"""

from __future__ import annotations

import sys
from pathlib import Path

from rich.console import Console
from rich.rule import Rule

from beamfilter import examples
from beamfilter.cli import advise, bodies, filtering, homotopy, live
from beamfilter.plotting import plot_environment, save_figure
from beamfilter.simulate import simulate
from beamfilter.words import format_word

SECTIONS = {"filtering": filtering.demo, "homotopy": homotopy.demo, "bodies": bodies.demo,
            "live": live.demo, "advise": advise.demo}


def foundation(console: Console, outdir: Path) -> None:
    """Decompose fig1, simulate a body, print its word and true regions, draw the plan."""
    plan = examples.plan("fig1")
    env, d, g = plan.environment, plan.decomposition, plan.graph
    console.print(f"examples/fig1.geojson: {len(env.obstacles)} obstacles, {len(env.beams)} beams "
                  f"→ {len(d.regions)} regions, {len(d.intervals)} intervals, "
                  f"{len(g.edges)} edges of G")
    sim = simulate(d, 12, seed=7)
    console.print(f"simulated body, sensor word:  [bold]{format_word(sim.word)}[/]")
    console.print(f"true region sequence:         {' '.join(sim.regions)}")
    picture = outdir / "fig1.png"
    save_figure(plot_environment(d, path=sim.path, truth=[sim.regions[-1]],
                                 title=f"fig1.geojson: a simulated body's path, word "
                                       f"{format_word(sim.word)}; its final region hatched"),
                str(picture))
    console.print(f"picture: {picture}")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    outdir = Path(args[0]) if args else Path("out/demo")
    outdir.mkdir(parents=True, exist_ok=True)
    console = Console(highlight=False)
    console.print(Rule("beamfilter demo: environments, regions, the region graph G"))
    foundation(console, outdir)
    for name, section in SECTIONS.items():
        console.print(Rule(f"beamfilter demo: {name}"))
        section(console, outdir)
    console.print(Rule())
    console.print(f"pictures and files written to {outdir}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
