"""The error classes: all in beamfilter.errors, each a BeamfilterError and the builtin it means,
with structured fields and messages that say what and where."""

from __future__ import annotations

import ast
import builtins
import inspect
from pathlib import Path

import pytest

import beamfilter
import beamfilter.errors as errors
from beamfilter.errors import (
    BeamfilterError,
    ManifestError,
    MethodError,
    NotALoopError,
    TooLargeError,
    UnknownNameError,
)

SRC = Path(beamfilter.__file__).parent
BUILTIN_ERRORS = {
    obj for obj in vars(builtins).values()
    if isinstance(obj, type) and issubclass(obj, Exception) and obj is not Exception
}


def _classes() -> list[type[BaseException]]:
    return [obj for _, obj in inspect.getmembers(errors, inspect.isclass)
            if obj.__module__ == errors.__name__ and issubclass(obj, BaseException)]


def test_every_error_class_is_a_beamfilter_error_and_a_builtin() -> None:
    classes = _classes()
    assert len(classes) > 30
    for cls in classes:
        assert issubclass(cls, BeamfilterError), cls
        if cls is BeamfilterError or cls.__name__.startswith("_"):  # bases, never raised
            continue
        assert any(base in BUILTIN_ERRORS for base in cls.__mro__), f"{cls.__name__}: no builtin"


def test_all_lists_every_public_class() -> None:
    public = {cls.__name__ for cls in _classes() if not cls.__name__.startswith("_")}
    assert set(errors.__all__) == public


def test_the_errors_page_lists_every_class(request: pytest.FixtureRequest) -> None:
    page = (request.config.rootpath / "docs" / "errors.md").read_text(encoding="utf-8")
    rows = {line.split("`")[1] for line in page.splitlines() if line.startswith("| `")}
    assert rows == set(errors.__all__)


def _defined_errors(path: Path) -> list[str]:
    """Public classes in ``path`` named ``...Error`` or deriving from a beamfilter error."""
    names = set(errors.__all__) | {"BeamfilterError"}
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.ClassDef) or node.name.startswith("_"):
            continue
        bases = {b.id if isinstance(b, ast.Name) else b.attr if isinstance(b, ast.Attribute)
                 else "" for b in node.bases}
        if node.name.endswith("Error") or bases & names:
            found.append(f"{path.name}:{node.lineno}: {node.name}")
    return found


def test_no_module_but_errors_defines_an_error_class() -> None:
    found = [hit for p in sorted(SRC.rglob("*.py")) if p != SRC / "errors.py"
             for hit in _defined_errors(p)]
    assert found == []


def test_the_scan_finds_an_error_class(tmp_path: Path) -> None:
    # the scan above must be able to fail: a module with error classes of its own
    bad = tmp_path / "bad.py"
    bad.write_text("import beamfilter.errors\n"
                   "from beamfilter.errors import ParseError\n"
                   "class LogError(ValueError): ...\n"
                   "class Bad(ParseError): ...\n"
                   "class Worse(beamfilter.errors.BeamfilterError): ...\n"
                   "class _Private(ParseError): ...\n"
                   "class Fine: ...\n")
    assert [h.split(": ")[-1] for h in _defined_errors(bad)] == ["LogError", "Bad", "Worse"]


def test_too_large_error_fields_and_message() -> None:
    exc = TooLargeError("the initial state", 1200, 1000)
    assert isinstance(exc, ValueError)
    assert (exc.what, exc.count, exc.cap, exc.unit) == ("the initial state", 1200, 1000,
                                                        "configurations")
    assert str(exc) == "the initial state: 1200 configurations, more than the cap of 1000"
    unknown = TooLargeError("question 'parity'", None, 5, unit="reachable information states",
                            hint="raise the limit")
    assert str(unknown) == ("question 'parity': more than 5 reachable information states; "
                            "raise the limit")
    code = TooLargeError("40 labelled bodies in 3 regions", 3**40, 2**63 - 1,
                         unit="assignments", limit="a 64-bit code holds (2^63)")
    assert str(code) == (f"40 labelled bodies in 3 regions: {3**40} assignments, more than a "
                         "64-bit code holds (2^63)")
    assert code.limit == "a 64-bit code holds (2^63)"


def test_method_error_unknown_and_not_applicable() -> None:
    unknown = MethodError("fastest", known=("auto", "perfect", "forest", "general"))
    assert str(unknown) == ("unknown method 'fastest'; choose auto, perfect, forest or general")
    assert unknown.problem is None and unknown.known[0] == "auto"
    why = MethodError("forest", "some beams are undirected")
    assert str(why) == "method 'forest' does not apply: some beams are undirected"
    assert why.method == "forest" and isinstance(why, ValueError)


def test_not_a_loop_error() -> None:
    loop = NotALoopError("r1", ["r2"])
    assert str(loop) == "the word's walk from r1 ends in r2: it is not a loop; give the end point"
    open_path = NotALoopError("r1", ["r2"], end_point=(1.0, 2.0), end_region="r3")
    assert str(open_path) == "the word's walk ends in r2, but the end point (1.0, 2.0) is in r3"
    assert (open_path.start, open_path.ends, open_path.end_region) == ("r1", ("r2",), "r3")


def test_unknown_name_error_is_a_readable_key_error() -> None:
    exc = UnknownNameError("region", "r9", "r1..r5")
    assert isinstance(exc, KeyError)
    assert str(exc) == "unknown region 'r9' (regions are r1..r5)"
    assert exc.args[0] == str(exc)  # what `except KeyError as e: e.args[0]` callers print
    listed = UnknownNameError("beam", "z", ["a", "b"])
    assert str(listed) == "unknown beam 'z' (known: a, b)"
    assert (listed.what, listed.name) == ("beam", "z")


def test_problem_errors_keep_problem_and_where() -> None:
    exc = ManifestError("is empty (no header)", where="manifest 'sites.csv'")
    assert str(exc) == "manifest 'sites.csv': is empty (no header)"
    assert (exc.problem, exc.where) == ("is empty (no header)", "manifest 'sites.csv'")
    assert str(ManifestError("no 'site'")) == "no 'site'"


@pytest.mark.parametrize("name", ["BeamfilterError", "InconsistentWordError",
                                  "InvalidEnvironmentError", "LocationError", "MethodError",
                                  "ParseError", "TooLargeError"])
def test_public_api_exports_the_errors_of_public_functions(name: str) -> None:
    assert getattr(beamfilter, name) is getattr(errors, name)


# --------------------------------------------------------------------------------------------
# Public functions that used to raise a bare ValueError / KeyError


def test_unknown_names_are_unknown_name_errors() -> None:
    env = beamfilter.examples.plan("fig7").environment
    with pytest.raises(UnknownNameError, match="unknown beam 'zz' \\(known: ") as info:
        env.beam("zz")
    assert isinstance(info.value, KeyError) and info.value.name == "zz"
    with pytest.raises(UnknownNameError, match="unknown obstacle 'o9'"):
        env.obstacle("o9")
    with pytest.raises(UnknownNameError, match="unknown beam label 'q'"):
        env.is_directed("q")


def test_advise_refuses_a_bad_goal_or_budget_by_name() -> None:
    from beamfilter.advise import advise

    plan = beamfilter.examples.plan("insufficient")
    with pytest.raises(errors.AdviseError, match="goal: 'fastest' is not one of") as info:
        advise(plan, "fastest")
    assert info.value.where == "goal" and isinstance(info.value, ValueError)
    with pytest.raises(errors.AdviseError, match="budget: goal 'tight' needs one"):
        advise(plan, "tight")
    with pytest.raises(errors.AdviseError, match="budget: must be at least 0, got -1"):
        advise(plan, "tight", budget=-1)


def test_free_group_generators_and_loops_through_anchors() -> None:
    from beamfilter.topology.basis import winding_around
    from beamfilter.topology.freegroup import FreeWord, abelianize
    from beamfilter.topology.magnus import magnus_coefficients

    with pytest.raises(errors.FreeGroupError, match="repeat a name"):
        abelianize(FreeWord.parse("a"), ["a", "a"])
    with pytest.raises(errors.FreeGroupError, match="generator 'a b'"):
        FreeWord.generator("a b")
    with pytest.raises(errors.WindingError, match="degree must be >= 0"):
        magnus_coefficients(FreeWord.parse("a"), ["a"], -1)
    square = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)]
    assert winding_around({"o": (1.0, 1.0)}, square) == {"o": 1}
    with pytest.raises(errors.PathError, match="passes through the anchor of 'o'"):
        winding_around({"o": (2.0, 1.0)}, square)


def test_an_edge_detector_refuses_a_negative_hold() -> None:
    from beamfilter.io.sources.edges import EdgeDetector

    with pytest.raises(errors.SourceError, match="hold time must be >= 0 seconds, got -1"):
        EdgeDetector(hold=-1)


def test_machines_methods_logs_and_labels_raise_the_project_errors() -> None:
    """Bare ValueErrors of public functions that became named classes with their fields."""
    import io

    from beamfilter import examples
    from beamfilter.errors import (
        FilterError,
        InvalidFilterError,
        UnknownFormatError,
    )
    from beamfilter.filters.bodies import BodiesFilter
    from beamfilter.filters.mealy import MealyMachine, Row
    from beamfilter.filters.questions import question_filter
    from beamfilter.filters.reduction import reduce_filter
    from beamfilter.io.logs import read_events

    with pytest.raises(InvalidFilterError, match="initial: state 2 is out of range") as bad:
        MealyMachine(1, 1, ("s0", "s1"), 2, ())
    assert bad.value.where == "initial"
    with pytest.raises(InvalidFilterError, match="names a state out of range"):
        MealyMachine(1, 1, ("s0",), 0, (Row("1", 0, 3, "1"),))
    with pytest.raises(InvalidFilterError, match="does not match 1 inputs"):
        MealyMachine(1, 1, ("s0",), 0, (Row("11", 0, 0, "1"),))
    f = question_filter(BodiesFilter(examples.plan("fig11").graph, 2), "r1,r1", "together")
    with pytest.raises(MethodError, match="unknown method 'best'") as method:
        reduce_filter(f, "best")  # type: ignore[arg-type]
    assert method.value.known == ("auto", "exact", "heuristic")
    with pytest.raises(FilterError, match="non-negative") as limit:
        reduce_filter(f, "exact", time_limit=-1)
    assert limit.value.where == "time_limit"
    with pytest.raises(UnknownFormatError, match="unknown log format 'xml'") as fmt:
        list(read_events(io.StringIO("a\n"), "xml"))
    assert fmt.value.where == "format"
