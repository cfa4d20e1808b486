"""What both phases of the exact search need of a SAT solver from python-sat."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

__all__ = ["Timeout", "check_time", "fast_adder"]


class Timeout(Exception):
    """The deadline passed before the search finished."""


def check_time(deadline: float | None) -> None:
    """Raise :class:`Timeout` once ``time.monotonic()`` has reached ``deadline``."""
    if deadline is not None and time.monotonic() >= deadline:
        raise Timeout


def fast_adder(solver: Any) -> Callable[[list[list[int]]], None]:
    """Glucose's own clause adder mapped over a list, without python-sat's per-clause wrapper.

    The wrapper costs about as much as the solver's own work per clause; the module-level
    function it calls takes the same arguments. Falls back to ``add_clause``.
    """
    handle = getattr(getattr(solver, "solver", None), "glucose", None)
    try:
        import pysolvers  # type: ignore[import-not-found]  # python-sat's C extension

        raw = pysolvers.glucose41_add_cl
    except (ImportError, AttributeError):
        handle = None
    if handle is None:
        def add_each(clauses: list[list[int]]) -> None:
            deque(map(solver.add_clause, clauses), maxlen=0)

        return add_each

    def add_raw(clauses: list[list[int]]) -> None:
        deque(map(raw, [handle] * len(clauses), clauses), maxlen=0)  # a loop in C

    return add_raw
