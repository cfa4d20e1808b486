"""What every command shares: error handling, loading, points, JSON output."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from beamfilter.environment import Environment, Point2
from beamfilter.errors import BeamfilterError
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.io.geojson import load_environment
from beamfilter.words import Alphabet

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


@dataclass(frozen=True, eq=False)
class Loaded:
    """An environment file with its decomposition and region graph, computed once."""

    path: str
    environment: Environment

    @cached_property
    def decomposition(self) -> Decomposition:
        return decompose(self.environment)

    @cached_property
    def graph(self) -> RegionGraph:
        return region_graph(self.decomposition)

    @property
    def alphabet(self) -> Alphabet:
        return Alphabet.of(self.environment)


def load(path: str) -> Loaded:
    if path == "-":
        return Loaded("-", load_environment(sys.stdin.read()))
    if not Path(path).exists():
        raise BeamfilterError(f"environment file {path!r} does not exist")
    return Loaded(path, load_environment(path))


def parse_point(text: str, what: str = "point") -> Point2:
    """``"X,Y"`` → ``(x, y)``, or a usage error (exit 2)."""
    try:
        xs, ys = text.split(",")
        return (float(xs), float(ys))
    except ValueError:
        raise typer.BadParameter(f"{what} must be X,Y (two numbers), got {text!r}") from None


def print_json(obj: Any) -> None:
    """Exactly one JSON document on stdout."""
    sys.stdout.write(json.dumps(obj, indent=1, allow_nan=False) + "\n")


def read_text_arg(value: str) -> str:
    """A word argument: ``-`` reads standard input."""
    return sys.stdin.read() if value == "-" else value
