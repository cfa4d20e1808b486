"""Commands for several bodies: ``bodies`` (filter a word) and ``reduce`` (a question's filter).

``beamfilter bodies ENV WORD --bodies N [--labelled] --initial SPEC [--question Q] [--json]``
``beamfilter reduce ENV --bodies N --initial SPEC --question Q [--exact|--heuristic]
[--format json|dot|verilog|png|kiss2] [-o FILE]``
``beamfilter reduce --machine FILE.kiss2 [--exact|--heuristic] [--format kiss2|json] [-o FILE]``

See ``docs/bodies.md`` for the JSON shapes and the choices made.
"""

from __future__ import annotations

import json as _json
import math
from collections.abc import Hashable
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from beamfilter.cli.common import (
    ENV,
    EXIT_IMPOSSIBLE,
    handles_errors,
    load,
    print_json,
    print_notes,
    read_text_arg,
    stderr,
    stdout,
)
from beamfilter.filters.automaton import QuestionFilter, format_output
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.bodies_state import BodiesRun
from beamfilter.filters.questions import (
    DEFAULT_MAX_STATES,
    explore_question,
    parse_question,
)
from beamfilter.filters.reduction import Reduction, hopcroft_minimize, reduce_filter
from beamfilter.plan import Plan

BODIES = typer.Option(..., "--bodies", "-n", min=1, help="Number of bodies.")
LABELLED = typer.Option(False, "--labelled",
                        help="Track which body is where (assignments), not just counts.")
INITIAL_HELP = ("Initial state: one region per body 'r1,r1', alternatives 'r1,r1;r2,r2', 'any', "
                "or 'together' (all in one region, any region).")
QUESTION_HELP = "Question: together, count:rK, parity or occupied."
FORMATS = ("json", "dot", "verilog", "png", "kiss2")
_SUFFIXES = {".json": "json", ".dot": "dot", ".gv": "dot", ".v": "verilog", ".png": "png",
             ".svg": "png", ".kiss2": "kiss2", ".kiss": "kiss2"}
_SHOW = 20  # configurations printed per state in text output


def register(app: typer.Typer) -> None:
    app.command("bodies")(bodies_cmd)
    app.command("reduce")(reduce_cmd)


def answer_json(value: Hashable) -> Any:
    """An answer (set) as plain JSON: frozensets become sorted lists, tuples lists."""
    if isinstance(value, frozenset):
        items = [answer_json(v) for v in value]
        return sorted(items, key=lambda v: _json.dumps(v, sort_keys=True))
    if isinstance(value, tuple):
        return [answer_json(v) for v in value]
    return value


@handles_errors
def bodies_cmd(
    env: str = ENV,
    word: str = typer.Argument(..., metavar="WORD", help="Sensor word ('-' reads standard input)."),
    bodies: int = BODIES,
    labelled: bool = LABELLED,
    initial: str = typer.Option("any", "--initial", help=INITIAL_HELP),
    question: str | None = typer.Option(None, "--question", "-q", help=QUESTION_HELP),
    limit: int = typer.Option(100, min=0, help="Configurations listed per state in --json."),
    json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Filter a sensor word for several bodies: the possible assignments or occupancies.

    Exit 3 when the word is impossible from the initial state (the index of the first
    impossible observation and the last possible state are reported).
    """
    plan = load(env)
    bf = BodiesFilter(plan.graph, bodies, labelled=labelled)
    q = parse_question(question, bf) if question is not None else None
    query = plan.query(read_text_arg(word))
    print_notes(plan, query.pairing)
    run = bf.run(query.word, initial)
    if json:
        doc: dict[str, Any] = {"bodies": bodies, "labelled": labelled,
                               "word": [str(y) for y in run.word], **run.to_json(limit)}
        if q is not None:
            doc["question"] = q.name
            doc["answer"] = answer_json(q(run.last_state)) if run.consistent else None
            doc["answers"] = [answer_json(q(s)) for s in run.states]
        print_json(doc)
    else:
        _print_run(bf, run, q)
    if not run.consistent:
        assert run.failed_at is not None
        # counted from 1 like the table's steps; the JSON's failed_at is the 0-based index
        raw = ("" if not plan.paired
               else f" (observation {query.raw_index(run.failed_at) + 1} of the raw word)")
        stderr.print(f"[bold red]impossible:[/] observation {run.failed_at + 1}{raw} "
                     f"({run.word[run.failed_at]}) cannot be produced from {run.last_state}",
                     highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_IMPOSSIBLE)


def _print_run(bf: BodiesFilter, run: BodiesRun, q: Any) -> None:
    kind = "labelled" if bf.labelled else "unlabelled"
    what = "assignments" if bf.labelled else "occupancies"
    stdout.print(f"{bf.n_bodies} {kind} bodies in {bf.graph.n_regions} regions "
                 f"({bf.product.size} {what} in all)")
    table = Table()
    for col in ("step", "observation", what, "state"):
        table.add_column(col)
    if q is not None:
        table.add_column(q.name)
    labels = ["start", *(str(y) for y in run.word)]
    for i, s in enumerate(run.states):
        row = [str(i) if i else "start", labels[i] if i else "—", str(len(s)), str(s)]
        if q is not None:
            row.append(format_output(q(s)))
        table.add_row(*row)
    stdout.print(table)
    stdout.print(state_legend(bf.labelled, answers=q is not None), markup=False)
    final = run.last_state
    title = ("final state" if run.consistent else "last possible state (at the start)"
             if not run.failed_at else f"last possible state (after observation {run.failed_at})")
    items = final.assignments() if bf.labelled else None
    stdout.print(f"{title}: {len(final)} {what}")
    if items is not None:
        for a in items[:_SHOW]:
            stdout.print("  (" + ", ".join(a) + ")")
    else:
        for o in final.occupancies()[:_SHOW]:
            stdout.print("  " + ", ".join(f"{r}: {c}" for r, c in o.items()))
    if len(final) > _SHOW:
        stdout.print(f"  … {len(final) - _SHOW} more")
    if q is not None and run.consistent:
        stdout.print(f"{q.name}: {format_output(q(final))}")


def state_legend(labelled: bool, *, answers: bool = False) -> str:
    """What the notations of a state in the tables mean (printed under them; docs/bodies.md)."""
    if labelled:
        lines = ["legend: (r1, r2) = body 1 in r1 and body 2 in r2"]
    else:
        lines = ["legend: r1*2 = two bodies in r1; r1+r3 = one body in r1 and one in r3"]
    lines.append("        {…} = the configurations still possible; '… (N in all)' = the first "
                 "six of N")
    if answers:
        lines.append("        {False, True} = the answers these configurations allow")
    return "\n".join(lines)


REDUCTION_LEGEND = (
    "legend: state = its number in the JSON, DOT and Verilog outputs (names, not counts: 0 is "
    "the first);\n"
    "        stands for = an information state merged into this state; (+K) = K more merged "
    "with it;\n"
    "        [N] = N information states in all; output = the answers the state allows;\n"
    "        a column per observation = the next state, · = the observation is impossible there;\n"
    "        r1*2 = two bodies in r1, r1+r3 = one in r1 and one in r3, (r1, r2) = body 1 in r1 "
    "and body 2 in r2")


def _reduce(plan: Plan, bodies: int, labelled: bool, initial: str, question: str,
            method: str, time_limit: float, max_states: int
            ) -> tuple[QuestionFilter, Reduction, int]:
    bf = BodiesFilter(plan.graph, bodies, labelled=labelled)
    ex = explore_question(bf, initial, question, max_states=max_states)
    reduction = reduce_filter(ex.filter, method,  # type: ignore[arg-type]
                              time_limit=time_limit)
    return ex.filter, reduction, hopcroft_minimize(ex.filter).n_states


@handles_errors
def reduce_cmd(
    env: str | None = typer.Argument(
        None, help="Environment GeoJSON file ('-' for standard input); not with --machine."),
    bodies: int | None = typer.Option(None, "--bodies", "-n", min=1, help="Number of bodies."),
    labelled: bool = LABELLED,
    initial: str | None = typer.Option(None, "--initial", help=INITIAL_HELP),
    question: str | None = typer.Option(None, "--question", "-q", help=QUESTION_HELP),
    machine: str | None = typer.Option(
        None, "--machine", "-m",
        help="Reduce this KISS2 machine (incompletely specified Mealy or Moore; '-' for "
             "standard input) instead of a question's filter."),
    exact: bool = typer.Option(False, "--exact", help="Search for the proven minimum (SAT)."),
    heuristic: bool = typer.Option(False, "--heuristic", help="Greedy merging only (fast)."),
    format: str | None = typer.Option(None, "--format",
                                      help="json, dot, verilog, png (needs -o) or kiss2; "
                                           "default from the -o suffix."),
    output: Path | None = typer.Option(None, "-o", "--output", help="Write the result here."),
    time_limit: float = typer.Option(10.0, "--time-limit", min=0,
                                     help="Seconds for the exact search."),
    max_states: int = typer.Option(DEFAULT_MAX_STATES, "--max-states", min=1,
                                   help="Cap on the question filter's states."),
    module: str = typer.Option("question_filter", "--module",
                               help="Verilog module name (--format verilog)."),
    labels: str | None = typer.Option(
        None, "--labels",
        help="Input byte of each observation for --format verilog, as OBS=CHAR pairs "
             "separated by commas (e.g. \"ab=A,ab'=a\"); default: each one-character label "
             "is its own byte and x' is upper case."),
) -> None:
    """Build a question's filter for several bodies and reduce it to the fewest states.

    Prints the states before and after and whether the result is proven minimal; with
    --format json (and no -o) prints exactly {"states_before", "states_after", "minimal",
    "filter"}. With --machine FILE.kiss2, reduces that machine instead (docs/bodies.md, KISS2).
    """
    if exact and heuristic:
        raise typer.BadParameter("give --exact or --heuristic, not both", param_hint="--exact")
    if format is not None and format not in FORMATS:
        raise typer.BadParameter(f"format must be one of {', '.join(FORMATS)}",
                                 param_hint="--format")
    if format is None and output is not None:
        format = _SUFFIXES.get(output.suffix.lower())
        if format is None:
            raise typer.BadParameter(
                "cannot tell the format from the file name; give --format", param_hint="-o")
    if format == "png" and output is None:
        raise typer.BadParameter("--format png needs -o FILE", param_hint="--format")
    method = "exact" if exact else "heuristic" if heuristic else "auto"
    if machine is not None:
        from beamfilter.cli.kiss2 import reduce_machine

        reduce_machine(machine, env, format, output, method, time_limit)
        return
    if env is None:
        raise typer.BadParameter("give an environment file, or --machine FILE.kiss2",
                                 param_hint="ENV")
    for value, name in ((bodies, "--bodies"), (initial, "--initial"), (question, "--question")):
        if value is None:
            raise typer.BadParameter(f"missing option {name} (needed with an environment)",
                                     param_hint=name)
    assert bodies is not None and initial is not None and question is not None
    plan = load(env)
    print_notes(plan)
    original, r, hop = _reduce(plan, bodies, labelled, initial, question, method,
                               time_limit, max_states)
    doc = {"states_before": r.states_before, "states_after": r.states_after,
           "minimal": r.minimal, "filter": r.filter.to_dict()}
    if format == "json" and output is None:
        print_json(doc)
        return
    if format is None:
        _print_reduction(original, r, hop, stdout)
        return
    if format == "json":
        text = _json.dumps(doc, indent=1) + "\n"
    elif format == "dot":
        text = r.filter.to_dot()
        text = text if text.endswith("\n") else text + "\n"
    elif format == "verilog":
        text = verilog_text(r.filter, module, _byte_map(labels))
    elif format == "kiss2":
        from beamfilter.filters.mealy import mealy_from_filter
        from beamfilter.io.kiss2 import dump_kiss2

        text = dump_kiss2(mealy_from_filter(r.filter))
    else:
        assert output is not None
        draw_filter(r.filter, output,
                    title=f"{plan.title}: the question {question!r} for {bodies} bodies, "
                          f"reduced to {r.states_after} states")
        text = None
    if output is None:
        stdout.out(text or "", end="")
        return
    if text is not None:
        output.write_text(text)
    _print_summary(r, hop, stdout)
    stderr.print(f"wrote {output}")


def verilog_text(f: QuestionFilter, module: str,
                 labels: dict[str, str] | None = None) -> str:
    """The Verilog of a filter, through :mod:`beamfilter.filters.export`."""
    from beamfilter.filters.export import to_verilog

    return str(to_verilog(f, module_name=module, labels=labels))


def _byte_map(text: str | None) -> dict[str, str] | None:
    """``"ab=A,ab'=a"`` → ``{"ab": "A", "ab'": "a"}`` (``--labels``)."""
    if text is None:
        return None
    out: dict[str, str] = {}
    for k, item in enumerate(t.strip() for t in text.split(",")):
        obs, sep, char = item.rpartition("=")
        if not sep or not obs or len(char) != 1:
            raise typer.BadParameter(f"item {k + 1} ({item!r}) must be OBS=CHAR with one character",
                                     param_hint="--labels")
        out[obs] = char
    return out


def _print_summary(r: Reduction, hop: int, console: Console) -> None:
    proof = "proven minimal" if r.minimal else f"not proven minimal (lower bound {r.lower_bound})"
    console.print(f"states before: {r.states_before}, after: {r.states_after} ({proof}, "
                  f"{r.method}); plain minimisation with a dead state: {hop}")


def _print_reduction(original: QuestionFilter, r: Reduction, hop: int, console: Console) -> None:
    _print_summary(r, hop, console)
    f = r.filter
    table = Table(title=f"reduced filter: {f.n_states} states, initial {f.initial}")
    table.add_column("state")
    table.add_column("stands for")
    table.add_column("output")
    for y in f.alphabet:
        table.add_column(y)
    for s in range(f.n_states):
        members = sum(1 for cs in r.relation if s in cs)
        succ = f.successors(s)
        table.add_row(str(s), f"{f.label(s)} [{members}]" if f.state_labels else str(members),
                      format_output(f.outputs[s]),
                      *(str(succ[y]) if y in succ else "·" for y in f.alphabet))
    console.print(table)
    console.print(REDUCTION_LEGEND, markup=False, highlight=False)


def draw_filter(f: QuestionFilter, path: Path, *, title: str | None = None) -> None:
    """A picture of a filter: states on a circle with their outputs, labelled arrows."""
    import networkx as nx
    from matplotlib.figure import Figure

    g = nx.MultiDiGraph()
    g.add_nodes_from(range(f.n_states))
    merged: dict[tuple[int, int], list[str]] = {}
    for (s, y), t in f.transitions.items():
        merged.setdefault((s, t), []).append(y)
    size = max(4.0, 1.6 * math.sqrt(f.n_states) + 2)
    # a Figure of its own (no pyplot): nothing global changes, whatever backend the user has
    fig = Figure(figsize=(size, size))
    ax = fig.subplots()
    pos = nx.circular_layout(g) if f.n_states > 1 else {0: (0.0, 0.0)}
    labels = {s: f"{s}\n{format_output(f.outputs[s])}" for s in range(f.n_states)}
    colors = ["#f4a259" if s == f.initial else "#eef3f8" for s in range(f.n_states)]
    nx.draw_networkx_nodes(g, pos, ax=ax, node_color=colors, edgecolors="#2d6a4f",
                           node_size=1800)
    nx.draw_networkx_labels(g, pos, labels=labels, ax=ax, font_size=8)
    for (s, t), ys in merged.items():
        g.add_edge(s, t, label=", ".join(ys))
    straight = [(s, t) for (s, t) in merged if s != t]
    loops = [(s, t) for (s, t) in merged if s == t]
    nx.draw_networkx_edges(g, pos, edgelist=straight, ax=ax, arrows=True, node_size=1800,
                           connectionstyle="arc3,rad=0.15", edge_color="#2d6a4f")
    if loops:
        nx.draw_networkx_edges(g, pos, edgelist=loops, ax=ax, arrows=True, node_size=1800,
                               edge_color="#2d6a4f")
    edge_labels = {(s, t): ", ".join(ys) for (s, t), ys in merged.items()}
    nx.draw_networkx_edge_labels(g, pos, edge_labels=edge_labels, ax=ax, font_size=7,
                                 connectionstyle="arc3,rad=0.15")
    ax.set_title(title or f"{f.n_states} states (initial highlighted)")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax.legend(handles=[
        Patch(facecolor="#f4a259", edgecolor="#2d6a4f", label="initial state"),
        Patch(facecolor="#eef3f8", edgecolor="#2d6a4f", label="state: number, output below"),
        Line2D([], [], color="#2d6a4f", marker=">", label="transition, labelled by observations"),
    ], loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=3, fontsize=8, frameon=False)
    ax.axis("off")
    fig.savefig(str(path), dpi=130, bbox_inches="tight")


def demo(console: Console, outdir: Path) -> None:
    """Fig. 11: two bodies in a ring of three rooms, "together?" reduced to 4 states."""
    from beamfilter import examples

    plan = examples.plan("fig11")
    g = plan.graph
    lab = BodiesFilter(g, 2, labelled=True)
    occ = BodiesFilter(g, 2)
    console.print(f"examples/fig11.geojson: {g.n_regions} rooms in a ring, beams "
                  f"{', '.join(str(o) for o in g.alphabet)}; two bodies: "
                  f"{len(lab.any())} assignments, {len(occ.any())} occupancies (Fig. 12)")
    word = "b a c c b"
    run = occ.run(word, "r1,r1")
    together = parse_question("together", occ)
    steps = ", ".join(f"{s} {format_output(together(s))}" for s in run.states)
    console.print(f"word [bold]{word}[/] from r1,r1: {steps}")
    original, r, hop = _reduce(plan, 2, False, "r1,r1", "together", "auto", 10.0,
                               DEFAULT_MAX_STATES)
    _print_reduction(original, r, hop, console)
    from beamfilter.simulate_bodies import simulate_bodies

    sim = simulate_bodies(plan.decomposition, 2, steps=12, seed=6, start_regions=["r1", "r1"])
    outputs = r.filter.run([str(y) for y in sim.word])
    agree = all(out == frozenset({a[0] == a[1]})
                for out, a in zip(outputs, sim.assignments, strict=True))
    console.print(f"two simulated bodies: word [bold]{' '.join(str(y) for y in sim.word)}[/]; "
                  f"the 4-state filter says together at "
                  f"{sum(o == frozenset({True}) for o in outputs)} of {len(outputs)} steps, "
                  f"{'matching' if agree else 'NOT matching'} the truth at every step")
    picture = outdir / "fig11_together_filter.png"
    draw_filter(r.filter, picture,
                title="fig11.geojson (Fig. 11(b)): are the two bodies together?")
    console.print(f"picture: {picture}")
    text = verilog_text(r.filter, "fig11_together")
    verilog = outdir / "fig11_together.v"
    verilog.write_text(text)
    console.print(f"Verilog for a CPLD: {verilog} ({len(text.splitlines())} lines)")
