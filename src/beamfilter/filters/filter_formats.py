"""How a question filter and its outputs are written: JSON, Graphviz ``dot`` and short text.

The JSON form (docs/filters.md) carries outputs that are ``None``, booleans, integers, finite
floats, strings, and tuples and frozensets of those, and :data:`IMPOSSIBLE`, the output of the
dead state that completes a partial machine, which lives here because every form must carry it.
:class:`~beamfilter.filters.automaton.QuestionFilter`'s ``to_dict``, ``to_json``, ``from_json``
and ``to_dot`` are these functions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Hashable, Mapping
from typing import TYPE_CHECKING, Any, Final

from beamfilter.errors import InvalidFilterError

if TYPE_CHECKING:
    from beamfilter.filters.automaton import QuestionFilter

__all__ = ["IMPOSSIBLE", "filter_fields_from_json", "filter_to_dict", "filter_to_dot",
           "format_output"]

_JSON_FORMAT: Final = "beamfilter.question-filter"
_JSON_VERSION: Final = 1


class _Impossible:
    """Type of :data:`IMPOSSIBLE`; a singleton so that it survives pickling and copying."""

    _instance: _Impossible | None = None

    def __new__(cls) -> _Impossible:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "IMPOSSIBLE"

    def __reduce__(self) -> str:
        return "IMPOSSIBLE"


IMPOSSIBLE: Final = _Impossible()
"""Output of the dead state that completes a partial machine (see ``hopcroft_minimize``)."""


def filter_to_dict(f: QuestionFilter) -> dict[str, Any]:
    """The JSON-ready dictionary of ``f`` (:meth:`QuestionFilter.to_json` writes it).

    Raises
    ------
    InvalidFilterError
        If an output has a type JSON cannot carry.
    """
    doc: dict[str, Any] = {
        "format": _JSON_FORMAT,
        "version": _JSON_VERSION,
        "initial": f.initial,
        "alphabet": list(f.alphabet),
        "outputs": [_encode_value(v, f"outputs[{i}]") for i, v in enumerate(f.outputs)],
        "transitions": [[s, y, t] for (s, y), t in f.transitions.items()],
    }
    if f.state_labels is not None:
        doc["state_labels"] = list(f.state_labels)
    return doc


def filter_fields_from_json(doc: str | bytes | Mapping[str, Any]) -> dict[str, Any]:
    """The constructor arguments of a filter written by :func:`filter_to_dict` (or its text).

    Raises
    ------
    InvalidFilterError
        On malformed JSON or a missing or malformed key (the constructor checks the rest).
    """
    if isinstance(doc, str | bytes):
        try:
            doc = json.loads(doc)
        except json.JSONDecodeError as exc:
            raise InvalidFilterError("json", f"not valid JSON: {exc}") from None
    if not isinstance(doc, Mapping):
        raise InvalidFilterError("json", f"expected an object, got {type(doc).__name__}")
    if "format" in doc and doc["format"] != _JSON_FORMAT:
        raise InvalidFilterError("format", f"{doc['format']!r} is not {_JSON_FORMAT!r}")
    if "version" in doc and doc["version"] != _JSON_VERSION:
        raise InvalidFilterError("version", f"unsupported version {doc['version']!r}")
    for key in ("initial", "alphabet", "transitions", "outputs"):
        if key not in doc:
            raise InvalidFilterError(key, "missing")
    transitions: dict[tuple[int, str], int] = {}
    raw = doc["transitions"]
    if not isinstance(raw, list):
        raise InvalidFilterError("transitions", "expected a list of [state, symbol, target]")
    for i, item in enumerate(raw):
        if not isinstance(item, list) or len(item) != 3:
            raise InvalidFilterError(
                f"transitions[{i}]", f"{item!r} is not a [state, symbol, target] triple"
            )
        s, y, t = item
        if (s, y) in transitions:
            raise InvalidFilterError(f"transitions[{i}]", f"duplicate key ({s!r}, {y!r})")
        transitions[(s, y)] = t
    if not isinstance(doc["outputs"], list):
        raise InvalidFilterError("outputs", "expected a list")
    if not isinstance(doc["alphabet"], list):
        raise InvalidFilterError("alphabet", "expected a list")
    labels = doc.get("state_labels")
    return dict(
        initial=doc["initial"],
        alphabet=tuple(doc["alphabet"]),
        transitions=transitions,
        outputs=tuple(
            _decode_value(v, f"outputs[{i}]") for i, v in enumerate(doc["outputs"])
        ),
        state_labels=tuple(labels) if labels is not None else None,
    )


def filter_to_dot(f: QuestionFilter, name: str) -> str:
    """Graphviz ``dot`` text of ``f`` (:meth:`QuestionFilter.to_dot`)."""
    lines = [
        f"digraph {_dot_id(name)} {{",
        "  rankdir=LR;",
        "  node [shape=circle];",
        '  "__start" [shape=point, label=""];',
        f'  "__start" -> "{f.initial}";',
    ]
    for s in range(f.n_states):
        text = f"{f.label(s)}\n{format_output(f.outputs[s])}"
        lines.append(f'  "{s}" [label={_dot_id(text)}];')
    edges: dict[tuple[int, int], list[str]] = {}
    for (s, y), t in f.transitions.items():
        edges.setdefault((s, t), []).append(y)
    for (s, t), ys in edges.items():
        lines.append(f'  "{s}" -> "{t}" [label={_dot_id(", ".join(ys))}];')
    lines.append("}")
    return "\n".join(lines)


def format_output(value: Hashable) -> str:
    """Short human-readable text for an output value (sets in braces, sorted).

    Examples
    --------
    >>> format_output(frozenset({False, True}))
    '{False, True}'
    """
    if isinstance(value, frozenset):
        return "{" + ", ".join(sorted(format_output(v) for v in value)) + "}"
    if isinstance(value, tuple):
        return "(" + ", ".join(format_output(v) for v in value) + ")"
    return str(value)


def _dot_id(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def _encode_value(value: Hashable, where: str) -> Any:
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InvalidFilterError(where, f"{value!r} cannot be written as JSON")
        return value
    if value is IMPOSSIBLE:
        return {"impossible": True}
    if isinstance(value, tuple):
        return {"tuple": [_encode_value(v, where) for v in value]}
    if isinstance(value, frozenset):
        items = [_encode_value(v, where) for v in value]
        items.sort(key=lambda v: json.dumps(v, sort_keys=True))
        return {"frozenset": items}
    raise InvalidFilterError(
        where, f"{value!r} ({type(value).__name__}) cannot be written as JSON"
    )


def _decode_value(value: Any, where: str) -> Hashable:
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, dict) and len(value) == 1:
        ((kind, body),) = value.items()
        if kind == "impossible" and body is True:
            return IMPOSSIBLE
        if kind == "tuple" and isinstance(body, list):
            return tuple(_decode_value(v, where) for v in body)
        if kind == "frozenset" and isinstance(body, list):
            return frozenset(_decode_value(v, where) for v in body)
    raise InvalidFilterError(where, f"cannot read output value {value!r}")
