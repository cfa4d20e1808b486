"""Errors raised by beamfilter: every error class of the package lives here.

One base class, :class:`BeamfilterError`, with narrow subclasses that carry structured fields so
that callers (and the CLI) can say exactly what and where. Each also subclasses the builtin it
refines, so ``except ValueError`` (``KeyError``, ``RuntimeError``) keeps working for code that
does not know beamfilter. Messages are for people: they count positions from 1 and show the bad
value; the fields keep 0-based indices.

Most classes take ``problem`` (what is wrong, in words) and an optional ``where`` (the file,
field, option or object at fault), kept as attributes of those names. The others name their own
fields (``index``, ``token``, ``feature_id``, ``what``/``count``/``cap`` ...).

Examples
--------
>>> try:
...     raise TooLargeError("every configuration of 4 bodies in 3 regions", 81, 10)
... except ValueError as exc:
...     print(exc)
...     print(exc.what, exc.count, exc.cap)
every configuration of 4 bodies in 3 regions: 81 configurations, more than the cap of 10
every configuration of 4 bodies in 3 regions 81 10
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = [
    "AdviseError",
    "BatchSetupError",
    "BeamfilterError",
    "BodiesSpecError",
    "BodiesValueError",
    "DashboardError",
    "DeviceMapError",
    "DialectError",
    "EmulatorError",
    "ExampleError",
    "FilterError",
    "FreeGroupError",
    "GoalImpossibleError",
    "HomotopySetError",
    "InconsistentWordError",
    "InvalidEnvironmentError",
    "InvalidFilterError",
    "Kiss2Error",
    "LocationError",
    "ManifestError",
    "MethodError",
    "NoLoopError",
    "NotALoopError",
    "PairingError",
    "ParseError",
    "PathError",
    "PictureError",
    "PlanError",
    "PublishError",
    "QuestionError",
    "ReadingError",
    "ReductionError",
    "SamplePathError",
    "SourceError",
    "StateFileError",
    "TooLargeError",
    "TrackerError",
    "UnknownFormatError",
    "UnknownNameError",
    "VerilogExportError",
    "WindingError",
]


class BeamfilterError(Exception):
    """Base class of every error beamfilter raises on purpose."""


class _Problem(BeamfilterError):
    """An error said in words: ``problem``, and ``where`` (what is at fault) when known."""

    def __init__(self, problem: str, *, where: str | None = None) -> None:
        self.problem = problem
        self.where = where
        super().__init__(f"{where}: {problem}" if where else problem)


# --------------------------------------------------------------------------------------------
# Plans and the shipped examples


class PlanError(_Problem, ValueError):
    """A request a plan cannot answer as asked: both start regions and a start point, no start
    region at all, an unknown log format (an unknown region is an :class:`UnknownNameError`)."""


class ExampleError(_Problem, LookupError):
    """A name that is not one of the shipped examples."""


# --------------------------------------------------------------------------------------------
# Inputs: environments, words, logs, machine files


class InvalidEnvironmentError(BeamfilterError, ValueError):
    """An environment file or object breaks the model (docs/environments.md).

    Parameters
    ----------
    feature_id
        The ``id`` of the offending feature, or ``None`` when the problem is not tied to one.
    problem
        What is wrong, in words.
    """

    def __init__(self, feature_id: str | None, problem: str) -> None:
        self.feature_id = feature_id
        self.problem = problem
        where = f"feature {feature_id!r}: " if feature_id is not None else ""
        super().__init__(f"{where}{problem}")


class UnknownNameError(BeamfilterError, KeyError):
    """A name (beam label, beam id, obstacle id, region id) that the object does not have.

    ``what`` says what kind of name (``"beam"``, ``"region"`` ...), ``name`` is the one asked for
    and ``known`` describes the names there are (``"r1..r5"``, or a list), when given.
    """

    def __init__(self, what: str, name: str, known: str | Sequence[str] | None = None) -> None:
        self.what = what
        self.name = name
        self.known = known
        if known is None:
            hint = ""
        elif isinstance(known, str):
            hint = f" ({what}s are {known})"
        else:
            hint = f" (known: {', '.join(known) or 'none'})"
        # KeyError's own str() is the repr of its argument: keep the message readable
        super().__init__(f"unknown {what} {name!r}{hint}")

    def __str__(self) -> str:
        return str(self.args[0])


class ParseError(BeamfilterError, ValueError):
    """A sensor word, event log or other text input could not be read.

    ``index`` is the 0-based position of the bad token (or line, for logs) and ``token`` the text
    found there. The message is for people and counts positions from 1.
    """

    def __init__(self, index: int, token: str, problem: str, *, source: str | None = None) -> None:
        self.index = index
        self.token = token
        self.problem = problem
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}position {index + 1}: {token!r}: {problem}")


class PairingError(ParseError):
    """A raw word that paired beams cannot have produced (a half crossing, or a crossing of
    another beam while the body is between the two members of a pair)."""


class Kiss2Error(BeamfilterError, ValueError):
    """A KISS2 machine file could not be read.

    ``line`` is the 1-based line number (``None`` for a problem of the whole file), ``text`` that
    line and ``problem`` what is wrong.
    """

    def __init__(self, line: int | None, text: str, problem: str, *,
                 source: str | None = None) -> None:
        self.line = line
        self.text = text
        self.problem = problem
        self.source = source
        where = f"{source}: " if source else ""
        at = f"line {line}: {text.strip()!r}: " if line is not None else ""
        super().__init__(f"{where}{at}{problem}")


class LocationError(BeamfilterError, ValueError):
    """A point could not be located in a region (on a beam, inside an obstacle, outside W)."""

    def __init__(self, point: tuple[float, float], problem: str) -> None:
        self.point = point
        self.problem = problem
        super().__init__(f"point ({point[0]:g}, {point[1]:g}) {problem}")


class PathError(_Problem, ValueError):
    """A polyline that leaves ``X``, touches a beam crossing point or runs along a beam, or a loop
    through a point it must wind around (an obstacle's anchor)."""


class PictureError(_Problem, ValueError):
    """A picture that cannot be drawn as asked (a label with no place inside the figure)."""


class UnknownFormatError(_Problem, ValueError):
    """A file format name that is not one of those known (a log format)."""


class SamplePathError(_Problem, RuntimeError):
    """No sample path could be built (two points joined only through a passage narrower than the
    environment's tolerance, or a point too close to a beam or wall)."""


# --------------------------------------------------------------------------------------------
# Answers that do not exist, and answers too big to compute


class InconsistentWordError(BeamfilterError, ValueError):
    """A sensor word cannot be produced by any path from the initial state.

    ``index`` is the first observation (0-based) after which nothing is possible, and
    ``last_state`` the last non-empty information state, before that observation. The message is
    for people and counts observations from 1.
    """

    def __init__(self, index: int, observation: Any, last_state: Any) -> None:
        self.index = index
        self.observation = observation
        self.last_state = last_state
        super().__init__(
            f"observation {index + 1} ({observation}) is impossible from every possible state "
            f"{last_state}"
        )


class NoLoopError(InconsistentWordError):
    """The word can be produced from the start region, but never ending in the end region.

    ``index`` is the length of the word, ``last_state`` the regions the body may end in and
    ``end_region`` the region it had to end in.
    """

    def __init__(self, length: int, end_region: str, possible: Sequence[str]) -> None:
        self.index = length
        self.observation = None
        self.last_state = tuple(possible)
        self.end_region = end_region
        where = ", ".join(possible) or "none"
        Exception.__init__(self, (
            f"no path producing this word ends in region {end_region} (the end point's region): "
            f"after all {length} observations the body can only be in {where}"))


class TooLargeError(BeamfilterError, ValueError):
    """Something would grow beyond a limit: a product, a set of configurations, a filter.

    Parameters
    ----------
    what
        What was being built, in words (``"the initial state"``, ``"question 'parity' for ..."``).
    count
        How many ``unit`` it has, or ``None`` when the work stopped at the cap without counting.
    cap
        The limit it went beyond.
    unit
        What is counted (``"configurations"``, ``"reachable information states"`` ...).
    limit
        The limit in words, when it is not a plain cap (``"a 64-bit code holds (2^63)"``).
    hint
        What to change, when there is advice to give.
    """

    def __init__(self, what: str, count: int | None, cap: int, *,
                 unit: str = "configurations", limit: str | None = None,
                 hint: str | None = None) -> None:
        self.what = what
        self.count = count
        self.cap = cap
        self.unit = unit
        self.limit = limit
        self.hint = hint
        if count is None:
            amount = f"more than {limit or cap} {unit}"
        else:
            amount = f"{count} {unit}, more than {limit or f'the cap of {cap}'}"
        super().__init__(f"{what}: {amount}" + (f"; {hint}" if hint else ""))


# --------------------------------------------------------------------------------------------
# Filters, bodies, questions, reductions, export


class FilterError(_Problem, ValueError):
    """A filter was asked something that makes no sense (an empty initial set, a bad code)."""


class InvalidFilterError(BeamfilterError, ValueError):
    """A :class:`~beamfilter.filters.automaton.QuestionFilter` (or its JSON form), or a
    :class:`~beamfilter.filters.mealy.MealyMachine`, breaks the automaton model.

    Parameters
    ----------
    where
        The field or JSON key at fault (``"transitions"``, ``"initial"`` …).
    problem
        What is wrong, naming the offending values.
    """

    def __init__(self, where: str, problem: str) -> None:
        self.where = where
        self.problem = problem
        super().__init__(f"{where}: {problem}")


class BodiesSpecError(BeamfilterError, ValueError):
    """An initial state that cannot be read: names the spec, the alternative and the problem."""

    def __init__(self, spec: object, problem: str) -> None:
        self.spec = spec
        self.problem = problem
        text = spec if isinstance(spec, str) else repr(spec)
        if len(text) > 80:
            text = text[:77] + "..."
        super().__init__(f"initial state {text!r}: {problem}")


class BodiesValueError(_Problem, ValueError):
    """A bad argument to a product: number of bodies, region index, observation."""


class QuestionError(_Problem, ValueError):
    """A question that cannot be read or asked (unknown name, unknown region)."""


class ReductionError(BeamfilterError, ValueError):
    """A claimed reduction does not reproduce the original filter.

    Attributes
    ----------
    problem
        What is wrong.
    word
        A shortest observation sequence, accepted by the original, on which the reduction goes
        wrong (``None`` for purely structural problems such as a malformed mapping).
    """

    def __init__(self, problem: str, word: tuple[Any, ...] | None = None) -> None:
        self.problem = problem
        self.word = word
        where = f" (word: {' '.join(word) or 'empty'})" if word is not None else ""
        super().__init__(f"{problem}{where}")


class VerilogExportError(_Problem, ValueError):
    """The filter or the options cannot be turned into Verilog (bad name, missing byte, ...)."""


# --------------------------------------------------------------------------------------------
# Topology


class MethodError(BeamfilterError, ValueError):
    """A method (of the homotopy basis, or of a reduction) that is unknown, or does not apply
    (it names why).

    ``method`` is the method asked for (``"perfect"``, ``"forest"`` ...); ``problem`` says why it
    does not apply, or is ``None`` for an unknown method, when ``known`` lists the methods there
    are.
    """

    def __init__(self, method: str, problem: str | None = None, *,
                 known: Sequence[str] = ()) -> None:
        self.method = method
        self.problem = problem
        self.known = tuple(known)
        if problem is None:
            super().__init__(f"unknown method {method!r}; choose {', '.join(known[:-1])} or "
                             f"{known[-1]}" if len(known) > 1 else f"unknown method {method!r}")
        else:
            super().__init__(f"method {method!r} does not apply: {problem}")


class NotALoopError(BeamfilterError, ValueError):
    """A sensor word whose walk does not end where it must: back in the basepoint's region when
    asked as a loop, or in the end point's region.

    ``start`` is the basepoint's region id, ``ends`` the regions the walk ends in; for an open
    path, ``end_point`` and ``end_region`` are the given end point and its region.
    """

    def __init__(self, start: str, ends: Sequence[str], *,
                 end_point: tuple[float, float] | None = None,
                 end_region: str | None = None) -> None:
        self.start = start
        self.ends = tuple(ends)
        self.end_point = end_point
        self.end_region = end_region
        there = ", ".join(ends)
        if end_point is None:
            super().__init__(f"the word's walk from {start} ends in {there}: it is not a loop; "
                             "give the end point")
        else:
            super().__init__(f"the word's walk ends in {there}, but the end point {end_point} is "
                             f"in {end_region}")


class FreeGroupError(_Problem, ValueError):
    """Generators a free group cannot use: a bad generator name, a list or order that repeats a
    generator, or an order that lacks one."""


class HomotopySetError(_Problem, ValueError):
    """A homotopy set was asked something it cannot answer (e.g. a class it does not contain)."""


class WindingError(_Problem, ValueError):
    """A winding computation was asked for something it cannot do (e.g. a negative order)."""


# --------------------------------------------------------------------------------------------
# Planning beams (advise)


class AdviseError(_Problem, ValueError):
    """The beam adviser was asked something it cannot do: an unknown goal, or a budget that is
    missing or negative (``where`` names the argument)."""


class GoalImpossibleError(BeamfilterError, ValueError):
    """The goal cannot be met on this plan; ``obstacle`` names the one in the way, if any."""

    def __init__(self, obstacle: str | None, problem: str) -> None:
        self.obstacle = obstacle
        self.problem = problem
        where = f"obstacle {obstacle!r}: " if obstacle is not None else ""
        super().__init__(f"{where}{problem}")


# --------------------------------------------------------------------------------------------
# Event sources and devices


class SourceError(_Problem, ValueError):
    """A source specification that cannot be opened (bad syntax, missing file, bad option)."""


class DeviceMapError(BeamfilterError, ValueError):
    """A device mapping that cannot be used; the message names the device (or file) and key."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(f"{where}: {problem}")
        self.where = where
        self.problem = problem


class ReadingError(_Problem, ValueError):
    """A message on a device's topic that does not say whether the beam is broken."""


# --------------------------------------------------------------------------------------------
# The live service


class TrackerError(_Problem, ValueError):
    """A bad policy or a checkpoint that does not fit the environment."""


class StateFileError(_Problem, ValueError):
    """A state file that cannot be used: not a beamfilter state file, or made for another setup."""


class DashboardError(_Problem, ValueError):
    """The dashboard cannot be served as asked (an address without a token, a bad address)."""


class PublishError(_Problem, ValueError):
    """A ``--publish`` URL that cannot be used, or a broker that does not take the messages."""


class EmulatorError(_Problem, ValueError):
    """The emulator cannot send where it was asked to."""


class DialectError(_Problem, ValueError):
    """The emulator cannot speak a dialect to these devices."""


# --------------------------------------------------------------------------------------------
# Batches


class ManifestError(_Problem, ValueError):
    """A manifest (or one of its rows) that cannot be read.

    ``where`` is the manifest (``"manifest 'sites.csv'"``) for a problem of the whole file, or
    the column at fault for a row; ``problem`` says what is wrong.
    """


class BatchSetupError(_Problem, RuntimeError):
    """Dask is missing, or the scheduler cannot be reached."""
