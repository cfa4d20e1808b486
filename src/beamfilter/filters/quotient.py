"""The quotient of a question filter by classes of its states: how every reduced machine is made.

Hopcroft's blocks (a partition) and the classes of a closed cover (which may overlap) both become
a machine the same way: a class outputs what its members output and moves on each observation to
a class that holds every member's successor. :meth:`QuestionFilter.quotient
<beamfilter.filters.automaton.QuestionFilter.quotient>` is :func:`quotient_fields` checked and
built; the checks are what make a wrong cover fail loudly rather than give a wrong machine.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from beamfilter.errors import InvalidFilterError

if TYPE_CHECKING:
    from beamfilter.filters.automaton import QuestionFilter

__all__ = ["quotient_fields"]


def _state(value: object, n: int) -> int:
    if (type(value) is not int and not isinstance(value, int)) or isinstance(value, bool):
        raise InvalidFilterError("classes", f"state {value!r} is not an integer")
    if not 0 <= int(value) < n:
        raise InvalidFilterError("classes", f"state {value} is out of range 0..{n - 1}")
    return int(value)


def quotient_fields(
    f: QuestionFilter,
    classes: Sequence[Iterable[int]],
    successors: Mapping[tuple[int, str], int] | None,
    initial: int | None,
) -> dict[str, Any]:
    """The constructor arguments of the quotient of ``f`` (see ``QuestionFilter.quotient``).

    Raises
    ------
    InvalidFilterError
        When the members of a class disagree on their output, a successor is missing or does
        not hold a member's successor, a state is in two classes without ``successors``, or
        ``initial`` is ambiguous.
    """
    members = [list(dict.fromkeys(_state(s, f.n_states) for s in c))
               for c in classes]
    n = len(members)
    home: dict[int, int] = {}
    for i, ms in enumerate(members):
        if not ms:
            raise InvalidFilterError("classes", f"class {i} is empty")
        for s in ms:
            if successors is None and home.setdefault(s, i) != i:
                raise InvalidFilterError(
                    "classes", f"state {s} is in classes {home[s]} and {i}; give successors")
            home.setdefault(s, i)
        out = f.outputs[ms[0]]
        for s in ms[1:]:
            if f.outputs[s] != out:
                raise InvalidFilterError(
                    "classes", f"class {i} holds states {ms[0]} and {s} with different "
                    f"outputs {out!r} and {f.outputs[s]!r}")
    if initial is None:
        holding = [i for i, ms in enumerate(members) if f.initial in ms]
        if len(holding) != 1:
            raise InvalidFilterError(
                "initial", f"the initial state {f.initial} is in classes {holding}")
        initial = holding[0]
    transitions: dict[tuple[int, str], int] = {}
    for i, ms in enumerate(members):
        for y in f.alphabet:
            targets = [t for s in ms if (t := f.successors(s).get(y)) is not None]
            if not targets:
                continue
            if successors is None:
                lost = [t for t in targets if t not in home]
                if lost:
                    raise InvalidFilterError("classes", f"state {lost[0]} is in no class")
                d = home[targets[0]]
            else:
                given = successors.get((i, y))
                if given is None or not 0 <= given < n:
                    raise InvalidFilterError(
                        "successors", f"class {i} needs a successor on {y!r}, got {given!r}")
                d = given
            held = set(members[d])
            for t in targets:
                if t not in held:
                    raise InvalidFilterError(
                        "successors", f"class {i} moves to class {d} on {y!r}, which "
                        f"does not hold state {t}")
            transitions[(i, y)] = d
    labels = None
    if f.state_labels is not None:
        labels = tuple(f.state_labels[ms[0]] + (f" (+{len(ms) - 1})" if len(ms) > 1 else "")
                       for ms in members)
    return {"initial": initial, "alphabet": f.alphabet, "transitions": transitions,
            "outputs": tuple(f.outputs[ms[0]] for ms in members), "state_labels": labels}
