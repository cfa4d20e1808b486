"""The ``beamfilter`` command line (typer + rich).

Results go to stdout, diagnostics to stderr; ``--json`` prints exactly one JSON document; ``-``
means standard input. Exit codes: 0 success, 1 bad input, 2 bad usage, 3 an "impossible" answer of
a check. Each command group lives in its own module and registers itself on :data:`app`.

The layer owns the command line and nothing else: a command parses its options, asks the library
(a :class:`~beamfilter.Plan`, the filters, the live service) and formats the answer. It is the top
layer: it may import every other one, and nothing in the library imports it (CONTRIBUTING.md).
"""

from __future__ import annotations

import typer

from beamfilter.cli import (
    advise,
    batch,
    bodies,
    filtering,
    foundation,
    homotopy,
    live,
    smart_home,
)

app = typer.Typer(
    name="beamfilter",
    help="Combinatorial filters for binary detection beams.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # help texts are plain text: "[[x, y], ...]" and "[--json]" must print as written, so rich
    # markup (which would eat them as tags) is off
    rich_markup_mode=None,
)


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        try:
            number = version("beamfilter")
        except PackageNotFoundError:  # run from a source tree that was never installed
            number = "unknown (not installed)"
        typer.echo(f"beamfilter {number}")
        raise typer.Exit()


@app.callback()
def _root(
    show_version: bool = typer.Option(False, "--version", callback=_print_version,
                                      is_eager=True, help="Print the version and exit."),
) -> None:
    """Combinatorial filters for binary detection beams (docs: README.md and docs/)."""


# the order of the commands in --help
for _group in (foundation, filtering, homotopy, bodies, live, batch, advise, smart_home):
    _group.register(app)


def main() -> None:
    """Console-script entry point."""
    app()
