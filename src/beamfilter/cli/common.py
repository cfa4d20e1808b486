"""What every command shares: error handling, the plan of ENV, points, pairing notes, JSON.

A command module parses its options, asks the library with a :class:`~beamfilter.plan.Plan`
(:func:`load`) and formats the answer; the work itself lives in the library.
"""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from beamfilter.environment import Point2
from beamfilter.errors import BeamfilterError
from beamfilter.filters.paired import PairedWord
from beamfilter.plan import Plan

F = TypeVar("F", bound=Callable[..., Any])

#: Exit code of a check whose answer is "impossible".
EXIT_IMPOSSIBLE = 3

#: The environment argument every command takes first.
ENV = typer.Argument(..., metavar="ENV", help="Environment GeoJSON file ('-' for standard input).")

# soft wrap: a line piped to a file or grep must stay one line, whatever the terminal's width
stderr = Console(stderr=True, soft_wrap=True)
stdout = Console(highlight=False, soft_wrap=True)


def fail(message: str, code: int = 1) -> NoReturn:
    """Print one clear message on stderr and exit with ``code`` (1: bad input)."""
    # the message is data, not markup: "[x, y]" in it must print as it is
    stderr.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def handles_errors(func: F) -> F:
    """Turn beamfilter's and the OS's errors into one stderr line and exit code 1."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except BeamfilterError as exc:
            fail(str(exc))
        except OSError as exc:
            fail(f"{exc.filename or ''}: {exc.strerror or exc}")
        except KeyError as exc:
            fail(str(exc.args[0]) if exc.args else "unknown key")

    return wrapper  # type: ignore[return-value]


def load(env: str) -> Plan:
    """The plan of the ENV argument (a file, or ``-`` for standard input); every command starts
    here, and the plan computes its decomposition and graph once, when first asked."""
    return Plan.load(env)


def initial_options(initial: str | None, start: str | None) -> tuple[str | None, Point2 | None]:
    """The ``--initial r1,r2`` / ``--start X,Y`` options, checked as usage (exit 2: both at once,
    an empty list, a point that is not X,Y); :meth:`~beamfilter.plan.Plan.initial_regions`
    resolves them (an unknown region is bad input, exit 1)."""
    if initial is not None and start is not None:
        raise typer.BadParameter("give at most one of --initial and --start")
    if initial is not None and not any(t.strip() for t in initial.split(",")):
        raise typer.BadParameter("no region given", param_hint="--initial")
    return initial, parse_point(start, "--start") if start is not None else None


def initial_ids(plan: Plan, initial: str | None, start: str | None) -> tuple[str, ...] | None:
    """The same options as region ids (``None``: any region), for the live commands."""
    indices = plan.initial_regions(*initial_options(initial, start))
    return None if indices is None else tuple(plan.region_ids[i] for i in indices)


def pairing_notes(plan: Plan, pairing: PairedWord | None = None) -> list[str]:
    """What pairing did, in words for stderr (observations counted from 1); empty for a plan
    without pairs. The one place that says so, for every command (docs/environments.md)."""
    if not plan.paired:
        return []
    names = ", ".join(f"{'|'.join(p.labels)} → {p.label}" for p in plan.pairs)
    notes = [f"paired beams act as one directed beam ({names}); regions are those of the "
             "paired environment"]
    if pairing is None:
        return notes
    for h in pairing.half_crossings:
        back = "" if h.back is None else f" (back at observation {h.back + 1})"
        notes.append(f"half crossing of {h.label!r} at observation {h.index + 1}{back} "
                     "taken as a bounce")
    if pairing.unfinished is not None:
        notes.append(f"the word ends between paired beams (crossed {pairing.unfinished.label!r}"
                     f" at observation {pairing.unfinished.index + 1}); that half is left out")
    return notes


def print_notes(plan: Plan, pairing: PairedWord | None = None) -> None:
    """:func:`pairing_notes` on stderr."""
    for note in pairing_notes(plan, pairing):
        stderr.print(f"[yellow]note:[/] {escape(note)}", highlight=False, soft_wrap=True)


def parse_point(text: str, what: str = "point") -> Point2:
    """``"X,Y"`` → ``(x, y)``, or a usage error (exit 2)."""
    try:
        xs, ys = text.split(",")
        return (float(xs), float(ys))
    except ValueError:
        raise typer.BadParameter(f"{what} must be X,Y (two numbers), got {text!r}") from None


def read_polyline(path: Path) -> list[Point2]:
    """A JSON polyline file ``[[x, y], ...]`` (or the output of ``simulate --json``, whose
    ``path`` it takes), or a clear error naming the file and the point (exit 1)."""
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise BeamfilterError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from None
    if isinstance(data, dict) and "path" in data:  # the output of `beamfilter simulate --json`
        data = data["path"]
    if not isinstance(data, list):
        raise BeamfilterError(f"{path}: expected a polyline [[x, y], ...]")
    pts: list[Point2] = []
    for k, p in enumerate(data):
        # [x, y, z] or [x] are mistakes, not points to truncate or pad
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise BeamfilterError(f"{path}: point {k + 1} must be [x, y], got {json.dumps(p)}")
        try:
            if any(isinstance(c, bool) for c in p):
                raise TypeError("a boolean is no coordinate")
            x, y = float(p[0]), float(p[1])
        except (TypeError, ValueError):
            raise BeamfilterError(
                f"{path}: point {k + 1} must be [x, y] (two numbers), got {json.dumps(p)}"
            ) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise BeamfilterError(f"{path}: point {k + 1} has a coordinate that is not finite")
        pts.append((x, y))
    if not pts:
        raise BeamfilterError(f"{path}: the polyline has no points")
    return pts


def print_json(obj: Any) -> None:
    """Exactly one JSON document on stdout."""
    sys.stdout.write(json.dumps(obj, indent=1, allow_nan=False) + "\n")


def read_text_arg(value: str) -> str:
    """A word argument: ``-`` reads standard input."""
    return sys.stdin.read() if value == "-" else value
