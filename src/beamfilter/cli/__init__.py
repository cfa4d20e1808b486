"""The ``beamfilter`` command line (typer + rich).

Results go to stdout, diagnostics to stderr; ``--json`` prints exactly one JSON document; ``-``
means standard input. Exit codes: 0 success, 1 bad input, 2 bad usage, 3 an "impossible" answer of
a check. Each command group lives in its own module and registers itself on :data:`app`.
"""

from __future__ import annotations

import typer

from beamfilter.cli import foundation

app = typer.Typer(
    name="beamfilter",
    help="Combinatorial filters for binary detection beams.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)

_GROUPS = [foundation]
for _extra in ("filtering", "homotopy", "bodies", "live", "smart_home"):
    try:
        _GROUPS.append(__import__(f"beamfilter.cli.{_extra}", fromlist=["register"]))
    except ModuleNotFoundError as exc:  # a command group not built yet
        if exc.name != f"beamfilter.cli.{_extra}":
            raise
for _group in _GROUPS:
    _group.register(app)


def main() -> None:
    """Console-script entry point."""
    app()
