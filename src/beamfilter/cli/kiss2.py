"""``beamfilter reduce --machine FILE.kiss2``: reduce a KISS2 machine (helper of ``reduce``).

Text output: one summary line and, per reduced state, the original states it stands for.
``--format kiss2`` prints (or writes with ``-o``) the reduced machine; ``--format json`` prints
exactly one document. See docs/bodies.md, "KISS2".
"""

from __future__ import annotations

import json as _json
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from beamfilter.cli.common import print_json, stderr, stdout
from beamfilter.filters.reduction.mealy import MealyReduction, reduce_mealy
from beamfilter.io.kiss2 import dump_kiss2, load_kiss2

__all__ = ["reduce_machine"]

MACHINE_FORMATS = ("kiss2", "json")


def summary(path: str, before_rows: int, r: MealyReduction) -> str:
    """One line: states before and after, and whether the result is proven minimal."""
    proof = "proven minimal" if r.minimal else f"not proven minimal (lower bound {r.lower_bound})"
    return (f"{path}: states before: {r.states_before} ({before_rows} transitions), after: "
            f"{r.states_after} ({len(r.machine.rows)} transitions; {proof}, {r.method})")


def _stands_for(r: MealyReduction, names: tuple[str, ...]) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {name: [] for name in r.machine.states}
    for s, cs in enumerate(r.relation):
        for c in sorted(cs):
            out[r.machine.states[c]].append(names[s])
    return out


def reduce_machine(path: str, env: str | None, format: str | None, output: Path | None,
                   method: str, time_limit: float) -> None:
    """The ``--machine`` branch of ``reduce``."""
    if env is not None:
        raise typer.BadParameter("give an environment or --machine, not both",
                                 param_hint="--machine")
    if format is not None and format not in MACHINE_FORMATS:
        raise typer.BadParameter("with --machine, --format must be kiss2 or json",
                                 param_hint="--format")
    if output is not None and format is None:
        format = "json" if output.suffix.lower() == ".json" else "kiss2"
    m = load_kiss2(path)
    r = reduce_mealy(m, method, time_limit=time_limit)  # type: ignore[arg-type]
    stands = _stands_for(r, m.states)
    if format == "json":
        doc: dict[str, Any] = {
            "states_before": r.states_before, "states_after": r.states_after,
            "minimal": r.minimal, "method": r.method, "lower_bound": r.lower_bound,
            "stands_for": stands, "kiss2": dump_kiss2(r.machine),
        }
        if output is None:
            print_json(doc)
            return
        text = _json.dumps(doc, indent=1) + "\n"
    elif format == "kiss2":
        text = dump_kiss2(r.machine)
        if output is None:
            stdout.out(text, end="")
            stderr.print(summary(path, len(m.rows), r), highlight=False)
            return
    else:
        stdout.print(summary(path, len(m.rows), r))
        table = Table(title=f"reduced machine: {r.states_after} states, reset "
                            f"{r.machine.states[r.machine.initial]}")
        table.add_column("state")
        table.add_column("stands for")
        for name, members in stands.items():
            table.add_row(name, ", ".join(members))
        stdout.print(table)
        return
    output.write_text(text)
    stderr.print(summary(path, len(m.rows), r), highlight=False)
    stderr.print(f"wrote {output}", highlight=False)
