"""Commands of the single-body region filter: ``filter``, ``sequences``, ``landmarks``, and the
``plot --word W --steps | --sample-path`` pictures (docs/filters.md).

Every command answers in the regions of its :class:`~beamfilter.plan.Plan`: for a plan with paired
beams those of the paired environment (docs/environments.md, "Paired beams"), with a note on stderr
saying so.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NoReturn

import typer
from rich.console import Console
from rich.table import Table

from beamfilter.cli.common import (
    ENV,
    EXIT_IMPOSSIBLE,
    handles_errors,
    initial_options,
    load,
    print_json,
    print_notes,
    read_text_arg,
    stderr,
    stdout,
)
from beamfilter.environment import Point2
from beamfilter.filters.region_filter import FilterRun
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.io.logs import FORMATS
from beamfilter.plan import Plan, Query
from beamfilter.words import format_word

__all__ = ["demo", "draw_sample_path", "draw_steps", "register"]

WORD = typer.Argument(None, metavar="WORD",
                      help="The sensor word, e.g. \"a b' c\" ('-' reads standard input).")
LOG = typer.Option(None, "--log", help="Read the word from an event log (JSON Lines, CSV or "
                                       "word text; '-' for standard input).")
LOG_FORMAT = typer.Option("auto", "--format", help="Log format: auto, jsonl, csv or word.")
INITIAL = typer.Option(None, "--initial", help="Possible start regions, e.g. r1,r2.")
START = typer.Option(None, "--start", metavar="X,Y",
                     help="Start point X,Y (the body starts in its region).")
BOUNCE = typer.Option(False, "--bounce", help="Bounce tolerance: an observation may also mean "
                                              "the body backed out of the beam.")
JSON = typer.Option(False, "--json", help="Print one JSON document.")


def register(app: typer.Typer) -> None:
    app.command("filter")(filter_cmd)
    app.command()(sequences)
    app.command()(landmarks)


# --------------------------------------------------------------------------------------------
# Shared options


@contextlib.contextmanager
def _unlimited_digits() -> Iterator[None]:
    """Counts can have far more digits than Python's default int→str limit (4300)."""
    old = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    try:
        yield
    finally:
        sys.set_int_max_str_digits(old)


def _query(env: str, word: str | None, log: Path | None, fmt: str, initial: str | None,
           start: str | None, bounce: bool) -> Query:
    """Load ENV and read the word, as the options shared by ``filter`` and ``sequences`` say."""
    if fmt not in FORMATS:
        raise typer.BadParameter(f"must be one of {', '.join(FORMATS)}", param_hint="--format")
    if (word is None) == (log is None):
        raise typer.BadParameter("give exactly one of WORD or --log FILE")
    regions, point = initial_options(initial, start)
    plan = load(env)
    raw = (plan.raw_word_from_log(sys.stdin if str(log) == "-" else log, fmt)
           if log is not None else plan.raw_word(read_text_arg(word or "")))
    return plan.query(raw, initial=regions, start=point, bounce=bounce)


def _impossible(q: Query, index: int, last: Any) -> NoReturn:
    """Name the first impossible observation (counted from 1, as the table's steps are) on stderr
    and end with exit code 3; ``index`` is the 0-based index of the JSON's ``failed_at``."""
    raw = ("" if not q.plan.paired
           else f" (observation {q.raw_index(index) + 1} of the raw word)")
    stderr.print(f"[bold red]impossible:[/] observation {index + 1}{raw} ({q.word[index]}) is "
                 f"impossible from every possible region {last}", highlight=False, soft_wrap=True)
    raise typer.Exit(EXIT_IMPOSSIBLE)


# --------------------------------------------------------------------------------------------
# filter


@handles_errors
def filter_cmd(
    env: str = ENV,
    word: str | None = WORD,
    log: Path | None = LOG,
    fmt: str = LOG_FORMAT,
    initial: str | None = INITIAL,
    start: str | None = START,
    bounce: bool = BOUNCE,
    json: bool = JSON,
) -> None:
    """The possible regions after each observation (exit 3 if the word is impossible)."""
    q = _query(env, word, log, fmt, initial, start, bounce)
    run = q.filter()
    print_notes(q.plan, q.pairing)
    if json:
        doc = run.to_json()
        if q.plan.paired:
            doc["paired"] = q.pairing.to_json()
        print_json(doc)
    else:
        stdout.print(_filter_table(run))
    if not run.consistent:
        assert run.failed_at is not None
        _impossible(q, run.failed_at, run.last_state)


def _filter_table(run: FilterRun) -> Table:
    table = Table(title="possible regions")
    for col in ("step", "observation", "#", "possible regions"):
        table.add_column(col, justify="right" if col in ("step", "#") else "left")
    table.add_row("start", "—", str(len(run.states[0])), " ".join(run.states[0].ids))
    for i, state in enumerate(run.states[1:], start=1):
        table.add_row(str(i), str(run.word[i - 1]), str(len(state)), " ".join(state.ids))
    if run.failed_at is not None:
        table.add_row(str(run.failed_at + 1), str(run.word[run.failed_at]), "0", "impossible")
    return table


# --------------------------------------------------------------------------------------------
# sequences


@handles_errors
def sequences(
    env: str = ENV,
    word: str | None = WORD,
    log: Path | None = LOG,
    fmt: str = LOG_FORMAT,
    initial: str | None = INITIAL,
    start: str | None = START,
    bounce: bool = BOUNCE,
    count: bool = typer.Option(False, "--count", help="The exact number of possible sequences."),
    check: str | None = typer.Option(None, "--check", help="Is this sequence of k+1 regions "
                                                           "possible? e.g. r1,r3,r2"),
    list_n: int | None = typer.Option(None, "--list", min=0, help="List up to N sequences."),
    sample: int | None = typer.Option(None, "--sample", min=0,
                                      help="Draw N sequences uniformly at random."),
    seed: int | None = typer.Option(None, "--seed", help="Random seed for --sample."),
    smooth: bool = typer.Option(False, "--smooth",
                                help="Regions possible at each step given the whole word."),
    json: bool = JSON,
) -> None:
    """Possible region sequences: --count, --check, --list N, --sample N or --smooth."""
    actions = [count, check is not None, list_n is not None, sample is not None, smooth]
    if sum(actions) != 1:
        raise typer.BadParameter("give exactly one of --count, --check, --list, --sample, "
                                 "--smooth")
    q = _query(env, word, log, fmt, initial, start, bounce)
    h = q.sequences()
    print_notes(q.plan, q.pairing)
    if check is not None:
        _check(q, h, check, json)
        return
    if not h.consistent:
        assert h.failed_at is not None
        last = h.forward[-1]
        if json:
            print_json({"consistent": False, "failed_at": h.failed_at, "count": 0,
                        "last_state": list(last.ids)})
        else:
            stdout.print("0" if count else "impossible")
        _impossible(q, h.failed_at, last)
    if count:
        n = h.count()
        with _unlimited_digits():
            if json:
                print_json({"consistent": True, "count": n, "digits": len(str(n))})
            else:
                stdout.out(str(n))
    elif list_n is not None or sample is not None:
        if list_n is not None:
            seqs = list(h.enumerate(list_n))
        else:
            assert sample is not None
            seqs = h.sample(sample, seed)
        if json:
            with _unlimited_digits():
                doc: dict[str, Any] = {"consistent": True, "sequences": [list(s) for s in seqs]}
                if list_n is not None:
                    total = h.count()
                    doc.update(count=total, truncated=total > len(seqs))
                print_json(doc)
        else:
            for s in seqs:
                stdout.out(" ".join(s))
            if list_n is not None and len(seqs) == list_n and list_n < h.count():
                stderr.print(f"(first {list_n} of {_short(h.count())} sequences)",
                             soft_wrap=True)
    else:
        _smooth(h, json)


def _short(n: int) -> str:
    with _unlimited_digits():
        text = str(n)
    return text if len(text) <= 30 else f"{text[:6]}…({len(text)} digits)"


def _check(q: Query, h: PossibleSequences, check: str, json: bool) -> None:
    seq = [t.strip() for t in check.split(",") if t.strip()]
    k = len(q.word)
    if len(seq) != k + 1:
        raise typer.BadParameter(f"a {k}-letter word needs {k + 1} regions (start first), "
                                 f"got {len(seq)}", param_hint="--check")
    brk = h.first_break(seq)
    if brk is None:
        if json:
            print_json({"possible": True, "first_break": None})
        else:
            stdout.out("possible")
        return
    # ``brk`` indexes the sequence (0: its start region), so observation number ``brk`` (counted
    # from 1) is the one that cannot take region brk-1 to region brk
    if brk == 0:
        reason = f"{seq[0]} is not a possible start region"
        where = "start"
    else:
        reason = (f"observation {brk} ({q.word[brk - 1]}) cannot take {seq[brk - 1]} "
                  f"to {seq[brk]}")
        where = f"step {brk}"
    if json:
        print_json({"possible": False, "first_break": brk, "reason": reason})
    else:
        stdout.out(f"impossible: {where}: {reason}")
    raise typer.Exit(EXIT_IMPOSSIBLE)


def _smooth(h: PossibleSequences, json: bool) -> None:
    forward, layers = h.forward, h.layers
    rows: list[dict[str, Any]] = []
    for i in range(len(layers)):
        rows.append({"step": i, "observation": str(h.word[i - 1]) if i else None,
                     "filtered": list(forward[i].ids), "smoothed": list(layers[i].ids)})
    if json:
        print_json({"consistent": True, "steps": rows})
        return
    table = Table(title="possible regions given the whole word")
    for col in ("step", "observation", "filter (so far)", "smoothed (whole word)"):
        table.add_column(col)
    for r in rows:
        table.add_row(str(r["step"]) if r["step"] else "start", r["observation"] or "—",
                      " ".join(r["filtered"]),
                      " ".join(r["smoothed"]))
    stdout.print(table)


# --------------------------------------------------------------------------------------------
# landmarks


@handles_errors
def landmarks(
    points: str = typer.Argument(..., metavar="POINTS",
                                 help="GeoJSON with landmark points (and optionally a "
                                           "boundary and obstacles)."),
    mode: str = typer.Option("pairs", "--mode", help="pairs, front-behind, left-right or south."),
    output: Path | None = typer.Option(None, "-o", "--output",
                                       help="Write the environment here (default: stdout)."),
    undirected: bool = typer.Option(False, "--undirected",
                                    help="South rays without direction (mode south only)."),
) -> None:
    """Generate virtual beams from landmarks (docs/filters.md) and write the environment."""
    from beamfilter.io.geojson import dump_environment
    from beamfilter.landmarks import MODES, landmark_environment

    if mode not in MODES:
        raise typer.BadParameter(f"must be one of {', '.join(MODES)}", param_hint="--mode")
    if undirected and mode != "south":
        raise typer.BadParameter("--undirected only applies to --mode south")
    env = landmark_environment(load(points).environment, mode,  # type: ignore[arg-type]
                               directed=not undirected)
    n_regions = len(Plan(env).decomposition.regions)
    text = dump_environment(env, output)
    if output is None:
        stdout.out(text)
    else:
        stderr.print(f"wrote {output}: {len(env.beams)} beams, {len(env.labels)} labels, "
                     f"{n_regions} regions", soft_wrap=True, highlight=False)


# --------------------------------------------------------------------------------------------
# Pictures, called by `beamfilter plot --word W --steps | --sample-path`


def draw_steps(plan: Plan, word: str, output: Path, start: Point2 | None) -> None:
    """A grid of panels: the possible regions after each observation (paper Figs. 9, 10)."""
    from beamfilter.plotting import plot_steps, save_figure

    q = plan.query(read_text_arg(word), start=start)
    print_notes(plan, q.pairing)
    run = q.filter()
    states = [list(s.ids) for s in run.states]
    labels = [f"R0 = {{{', '.join(run.states[0].ids)}}}" if len(run.states[0]) <= 4
              else f"R0: all {len(run.states[0])} regions"]
    for i, s in enumerate(run.states[1:], start=1):
        labels.append(f"R{i} = {{{', '.join(s.ids)}}}, crossing {run.word[i - 1]}")
    if run.failed_at is not None:
        states.append([])
        labels.append(f"crossing {run.word[run.failed_at]}: impossible")
    title = f"{plan.title}: possible regions after each crossing of {word.strip()!r}"
    save_figure(plot_steps(plan.decomposition, states, labels, columns=3, title=title),
                str(output))


def draw_sample_path(plan: Plan, word: str, output: Path, start: Point2 | None) -> None:
    """One concrete path through a possible region sequence (the paper's Fig. 22b)."""
    from beamfilter.plotting import plot_environment, save_figure

    q = plan.query(read_text_arg(word))
    print_notes(plan, q.pairing)
    h = q.sequences().check()
    seq, path = h.sample_path(seed=0, start=start)
    shown = " ".join(seq) if len(seq) <= 12 else " ".join(seq[:12]) + " …"
    ax = plot_environment(plan.decomposition, highlight=[seq[0], seq[-1]], path=path,
                          title=f"{plan.title}: a possible path for "
                                f"{word.strip()!r}\nthrough {shown} (first and last region "
                                "filled)")
    save_figure(ax, str(output))


# --------------------------------------------------------------------------------------------
# make demo


def _logged_regions(log: Path) -> list[str | None]:
    """The true region after each event of a simulated robot's log (its "region" field)."""
    import json

    out: list[str | None] = []
    for line in log.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            out.append(json.loads(line).get("region"))
    return out


def demo(console: Console, outdir: Path) -> None:
    """The filter on the example files: a simulated word, the possible regions, the count of
    possible sequences, and the Figs. 9/10 panels written into ``outdir``."""
    from beamfilter import examples
    from beamfilter.plotting import plot_steps, save_figure
    from beamfilter.simulate import simulate

    console.rule("[bold]Region filter (docs/filters.md)")
    plan = examples.plan("fig3b")
    sim = simulate(plan.decomposition, 12, seed=4)
    console.print(f"fig3b: simulated word [bold]{format_word(sim.word)}[/]")
    console.print(f"       true regions   {' '.join(sim.regions)}")
    run = plan.query(sim.word).filter()
    console.print(_filter_table(run))
    h = plan.query(sim.word).sequences()
    console.print(f"possible region sequences: [bold]{h.count()}[/]; true one possible: "
                  f"{h.contains(sim.regions)}")
    long_sim = simulate(plan.decomposition, 400, seed=5)
    n = plan.query(long_sim.word).sequences().count()
    console.print(f"a {len(long_sim.word)}-crossing word: {_short(n)} possible sequences")
    outdir.mkdir(parents=True, exist_ok=True)
    for name in ("fig9", "fig10"):
        robot = examples.plan(name)
        log = examples.path(f"{name}_robot.jsonl")
        fr = robot.query(robot.raw_word_from_log(log)).filter()
        word = fr.word
        states = [list(s.ids) for s in fr.states]
        labels = ["R0: all regions"] + [f"R{i} = {{{', '.join(s)}}}, crossing {word[i - 1]}"
                                        for i, s in enumerate(states[1:], start=1)]
        target = outdir / f"{name}_steps.png"
        truth = [None, *_logged_regions(log)]
        title = (f"{name}.geojson: possible regions after each landmark crossing of the "
                 "robot's log (true region hatched)")
        save_figure(plot_steps(robot.decomposition, states, labels, columns=3, truth=truth,
                               title=title), str(target))
        console.print(f"{name}: {len(word)} landmark crossings, final possible regions "
                      f"{' '.join(fr.final.ids) or '—'} → {target}")
