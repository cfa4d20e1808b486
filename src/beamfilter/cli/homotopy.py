"""Commands on paths up to homotopy: ``homotopy`` and ``winding`` (docs/homotopy.md).

``beamfilter homotopy ENV WORD --basepoint X,Y [--end X,Y] [--method M]
(--count | --check "o1 o2^-1" | --check-path FILE | --list N) [--json]`` answers questions
about the set of homotopy classes of the paths that produced the word; ``beamfilter winding ENV
WORD --basepoint X,Y [--end X,Y] [--order d] [--json]`` lists the possible winding vectors (and
with ``--order 2`` or more the higher invariants). ``beamfilter plot ENV --class C --basepoint
X,Y -o FILE`` draws a loop of class ``C`` (:func:`draw_class`). See docs/homotopy.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.console import Console

from beamfilter.cli.common import (
    ENV,
    EXIT_IMPOSSIBLE,
    handles_errors,
    load,
    parse_point,
    print_json,
    print_notes,
    read_polyline,
    read_text_arg,
    stderr,
    stdout,
)
from beamfilter.environment import Point2
from beamfilter.errors import BeamfilterError, InconsistentWordError
from beamfilter.plan import Plan

WORD = typer.Argument(..., metavar="WORD",
                      help="Sensor word, e.g. \"a b' c\" ('-' for standard input).")
METHOD_HELP = "auto, perfect, forest or general (auto: the fastest that applies)."

#: Classes listed in the JSON of --count, --check and --check-path (--list N sets its own).
JSON_LIMIT = 100


def register(app: typer.Typer) -> None:
    app.command()(homotopy)
    app.command()(winding)


class _Impossible(BeamfilterError):
    """Raised inside a command to end with exit code 3."""


def _out(text: str) -> None:
    """One result line on stdout, never wrapped (class words can be long)."""
    stdout.print(text, soft_wrap=True, markup=False)


def _word_text(word: str) -> str:
    return read_text_arg(word).strip()


def _note_sufficiency(result: Any) -> None:
    """Explain on stderr what an insufficient environment leaves open."""
    if result.sufficient:
        return
    where = "; ".join(f"{r} encloses {', '.join(o)}" for r, o in result.enclosing.items())
    if result.undetermined:
        stderr.print(
            f"note: the environment is not sufficient ({where}). The body may have been in "
            f"{', '.join(result.visited)}, so it may have circled "
            f"{', '.join(result.undetermined)} unseen: the classes listed are those of the "
            "sample-path loops (each possible, but not all possible classes), and only the "
            "letters of the other obstacles are determined.", highlight=False)
    else:
        stderr.print(f"note: the environment is not sufficient ({where}), but no path "
                     "producing this word visits those regions: the classes are exact.",
                     highlight=False)


@handles_errors
def homotopy(
    env: str = ENV,
    word: str = WORD,
    basepoint: str | None = typer.Option(
        None, metavar="X,Y", help="Start (and end) point X,Y of the loop; without it, classes "
                                  "are grouped by start and end region."),
    end: str | None = typer.Option(None, metavar="X,Y",
                                   help="End point X,Y of an open path (closed by the "
                                        "straight segment back to the basepoint)."),
    method: str = typer.Option("auto", help=METHOD_HELP),
    count: bool = typer.Option(False, "--count", help="Print the number of classes."),
    check: str | None = typer.Option(None, help="Is this class possible? (\"o1 o2^-1\", \"1\")"),
    check_path: Path | None = typer.Option(None, "--check-path",
                                           help="Is the class of this polyline (JSON "
                                                "[[x, y], ...]) possible?"),
    list_: int | None = typer.Option(None, "--list", min=0,
                                     help="List the first N classes in shortlex order."),
    plot: Path | None = typer.Option(None, help="Also draw a representative path of the "
                                                "first listed (or checked) class."),
    json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """The possible homotopy classes of the paths that produced WORD (docs/homotopy.md)."""
    from beamfilter.topology.homotopy import homotopy_classes, homotopy_classes_by_regions

    modes = sum([count, check is not None, check_path is not None, list_ is not None])
    if modes > 1:
        raise typer.BadParameter("give only one of --count, --check, --check-path, --list")
    if basepoint is None and (check is not None or check_path is not None or end is not None):
        raise typer.BadParameter("--check, --check-path and --end need --basepoint X,Y")
    plan = load(env)
    text = _word_text(word)
    q = plan.query(text)
    print_notes(plan, q.pairing)
    if basepoint is None:
        groups = homotopy_classes_by_regions(plan.graph, q.word)
        _print_groups(plan, groups, list_, json)
        return
    x0 = parse_point(basepoint, "--basepoint")
    x1 = parse_point(end, "--end") if end is not None else None
    try:
        result = homotopy_classes(plan.graph, q.word, x0, end=x1, method=method)
    except InconsistentWordError as exc:
        stderr.print(f"[bold red]impossible:[/] {exc}", highlight=False)
        if json:
            print_json({"possible": False, "reason": str(exc), "count": 0, "classes": []})
        raise typer.Exit(EXIT_IMPOSSIBLE) from None
    if not json:
        _note_sufficiency(result)
    if check is not None or check_path is not None:
        if check_path is not None:
            polyline = read_polyline(check_path)
            klass = result.classes.path_class(polyline)
        else:
            from beamfilter.topology.freegroup import FreeWord

            klass = FreeWord.parse(check or "")
        answer = result.check(klass)
        if plot is not None and answer == "possible":
            _draw_representative(plan, result, [klass], plot, text)
        if json:
            doc = result.to_json(JSON_LIMIT)
            doc["check"] = {"class": klass.to_json(), "answer": answer}
            print_json(doc)
        else:
            _out(answer)
        if answer == "impossible":
            raise typer.Exit(EXIT_IMPOSSIBLE)
        return
    limit = list_ if list_ is not None else JSON_LIMIT
    if plot is not None and result.count():
        _draw_representative(plan, result, list(result.classes.enumerate(max(1, limit or 1))),
                             plot, text)
    if json:
        print_json(result.to_json(limit))
        return
    if list_ is None:
        _out(str(result.count()))
        return
    for w in result.classes.enumerate(list_):
        _out(str(w))
    shown = min(list_, result.count())
    if shown < result.count():
        stderr.print(f"({shown} of {result.count()} classes shown)")


def _print_groups(plan: Plan, groups: dict[tuple[str, str], Any], list_: int | None,
                  json: bool) -> None:
    from beamfilter.topology.basis import HomotopyBasis

    limit = list_ if list_ is not None else JSON_LIMIT
    if json:
        basis = HomotopyBasis.of(plan.graph)
        print_json({
            "sufficient": plan.decomposition.sufficient,
            "basis": basis.to_json(),
            "count": sum(r.count() for r in groups.values()),
            "groups": [{"start": s, "end": t, "count": r.count(),
                        "classes": r.classes.to_json(limit),
                        "determined": r.determined,
                        "undetermined": list(r.undetermined)}
                       for (s, t), r in groups.items()],
        })
        return
    _out("classes by start and end region (paths closed between their sample points):")
    for (s, t), r in groups.items():
        shown = [str(w) for w in r.classes.enumerate(list_ if list_ is not None else 5)]
        more = ", …" if len(shown) < r.count() else ""
        _out(f"  {s} -> {t}: {r.count()} class(es): {', '.join(shown)}{more}")
    if not plan.decomposition.sufficient:
        stderr.print("note: the environment is not sufficient; see --json for the "
                     "undetermined obstacles of each group", highlight=False)


#: Loops drawn in one picture (each its own colour; more would not read).
PICTURE_LOOPS = 6


def _draw_representative(plan: Plan, result: Any, classes: list[Any], output: Path,
                         word: str | None = None) -> None:
    """Representative paths of up to six classes, each with its colour, arrows and legend."""
    shown = classes[:PICTURE_LOOPS]
    loops = [(str(w), result.representative_path(w)) for w in shown]
    what = f"class {shown[0]}" if len(shown) == 1 else f"{len(shown)} possible classes"
    if word is not None:
        letters = word.split()
        what += (f" of the word {word!r}" if len(letters) <= 8
                 else f" of the {len(letters)}-letter word '{' '.join(letters[:6])} …'")
    _save_loops(plan, loops, result.basepoint or x0_of(loops), what, output)
    stderr.print(f"wrote {output}")


def x0_of(loops: list[tuple[str, Any]]) -> Point2:
    """The start of the first loop (where a result without a basepoint starts)."""
    return (float(loops[0][1][0][0]), float(loops[0][1][0][1]))


def _save_loops(plan: Plan, loops: list[tuple[str, Any]], basepoint: Point2, what: str,
                output: Path) -> None:
    """The loops on the plan with the imaginary rays of the homotopy basis (docs/homotopy-basis.md)
    dashed and labelled by their obstacles."""
    from beamfilter.plotting import plot_loops, save_figure
    from beamfilter.topology.basis import HomotopyBasis

    basis = HomotopyBasis.of(plan.graph)
    ax = plot_loops(plan.decomposition, loops, anchors=basis.anchors, basepoint=basepoint,
                    title=f"{plan.title}: {what}, at the basepoint "
                          f"({basepoint[0]:g}, {basepoint[1]:g})")
    save_figure(ax, str(output))


@handles_errors
def winding(
    env: str = ENV,
    word: str = WORD,
    basepoint: str = typer.Option(..., metavar="X,Y", help="Start (and end) point X,Y of the "
                                                         "loop."),
    end: str | None = typer.Option(None, metavar="X,Y", help="End point X,Y of an open path."),
    order: int = typer.Option(1, min=1, help="Also the Magnus invariants up to this degree "
                                             "(2: order-2 winding numbers c_ij)."),
    method: str = typer.Option("auto", help=METHOD_HELP),
    json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """The possible winding vectors of the loops that produced WORD (docs/homotopy.md)."""
    from beamfilter.topology.homotopy import winding_vectors

    plan = load(env)
    x0 = parse_point(basepoint, "--basepoint")
    x1 = parse_point(end, "--end") if end is not None else None
    q = plan.query(_word_text(word))
    print_notes(plan, q.pairing)
    try:
        result = winding_vectors(plan.graph, q.word, x0, end=x1, method=method, order=order)
    except InconsistentWordError as exc:
        stderr.print(f"[bold red]impossible:[/] {exc}", highlight=False)
        if json:
            print_json({"possible": False, "reason": str(exc), "vectors": []})
        raise typer.Exit(EXIT_IMPOSSIBLE) from None
    if json:
        print_json(result.to_json())
        return
    if result.undetermined:
        stderr.print(f"note: the winding numbers around {', '.join(result.undetermined)} are "
                     "not determined (a region the body may have visited encloses them); the "
                     "others are exact.", highlight=False)
    gens = result.generators
    # one line per possibility: stays readable (and greppable) however many obstacles there are
    if order < 2:
        _out(f"{len(result.vectors)} possible winding vector(s):")
        for v in result.vectors:
            _out("  " + " ".join(f"{g}={v[g]}" for g in gens))
        return
    assert result.invariants is not None
    extra = " and Magnus coefficients" if order >= 3 else ""
    _out(f"{len(result.invariants)} possible combination(s) of winding numbers and order-2 "
         f"winding numbers c(i j){extra}:")
    for inv in result.invariants:
        parts = [" ".join(f"{g}={inv['winding'][g]}" for g in gens)]
        if inv["order2"]:
            parts.append(" ".join(f"c({p})={c}" for p, c in inv["order2"].items()))
        if order >= 3:
            rest = {m: c for m, c in inv["magnus"].items() if len(m.split()) >= 3}
            parts.append(" ".join(f"μ({m})={c}" for m, c in rest.items()) or "μ(degree 3+)=0")
        _out("  " + " | ".join(parts))


def draw_class(plan: Plan, klass: str, basepoint: Point2, output: Path) -> None:
    """Draw a loop at ``basepoint`` of homotopy class ``klass`` (``beamfilter plot --class``).

    The loop is built from the class alone (no sensor word): see
    :func:`beamfilter.topology.loops.class_loop`. The imaginary rays are drawn dashed.
    """
    from beamfilter.topology.freegroup import FreeWord
    from beamfilter.topology.loops import class_loop

    w = FreeWord.parse(klass)
    loop = class_loop(plan.graph, w, basepoint)
    _save_loops(plan, [(str(w), loop)], basepoint, f"a loop of class {w}", output)


def demo(console: Console, outdir: Path) -> None:
    """The homotopy section of ``make demo``: the paper's Fig. 19 and an ambiguous fixture."""
    from beamfilter import examples
    from beamfilter.topology.homotopy import homotopy_classes, invariants

    console.rule("Paths up to homotopy and winding numbers (docs/homotopy.md)")
    perfect = examples.plan("perfect")
    fig19 = "a b a' b'"
    r = homotopy_classes(perfect.graph, fig19, (0.5, 0.5))
    inv = invariants(perfect.graph, fig19, (0.5, 0.5), order=2)[0]
    console.print(f"perfect.geojson, word [bold]{fig19}[/] (the paper's Fig. 19), method "
                  f"{r.method}: class [bold]{next(iter(r.classes))}[/], winding "
                  f"{inv['winding']}, order-2 c(o1 o2) = {inv['order2']['o1 o2']}")
    amb = examples.plan("ambiguous")
    word = " ".join(["a"] * 24)
    r = homotopy_classes(amb.graph, word, (13, 7))
    assert r.walks is not None
    console.print(f"ambiguous.geojson, word a^24: {r.walks.walk_count():,} walks of G, "
                  f"{r.count():,} distinct classes, held by a {r.classes.states}-state "
                  f"automaton; shortest: {r.classes.shortest()}")
    out = outdir / "homotopy_ambiguous.png"
    classes = list(r.classes.enumerate(4))[1:4]
    _draw_representative(amb, r, classes, out, word)
    ins = examples.plan("insufficient")
    r = homotopy_classes(ins.graph, "b' b", (1, 4))
    console.print(f"insufficient.geojson, word b' b from (1, 4): sufficient={r.sufficient}, "
                  f"undetermined obstacles {list(r.undetermined)}; classes through sample "
                  f"paths {[str(w) for w in r.classes]}, determined part "
                  f"{[str(w) for w in r.determined_classes]}")
    loop_out = outdir / "homotopy_class_fig1.png"
    draw_class(examples.plan("fig1"), "o1 o2^-1", (1, 1), loop_out)
    console.print(f"pictures: {out}, {loop_out}")
