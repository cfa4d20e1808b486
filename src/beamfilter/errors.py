"""Errors raised by beamfilter.

One base class, :class:`BeamfilterError`, with narrow subclasses that carry structured fields so
that callers (and the CLI) can say exactly what and where. Each also subclasses the builtin it
refines, so ``except ValueError`` keeps working for code that does not know beamfilter.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "BeamfilterError",
    "InconsistentWordError",
    "InvalidEnvironmentError",
    "Kiss2Error",
    "LocationError",
    "ParseError",
]


class BeamfilterError(Exception):
    """Base class of every error beamfilter raises on purpose."""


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


class LocationError(BeamfilterError, ValueError):
    """A point could not be located in a region (on a beam, inside an obstacle, outside W)."""

    def __init__(self, point: tuple[float, float], problem: str) -> None:
        self.point = point
        self.problem = problem
        super().__init__(f"point ({point[0]:g}, {point[1]:g}) {problem}")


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
