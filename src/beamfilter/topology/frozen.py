"""Immutable, hashable dicts for the values inside frozen results (winding vectors, invariants).

:class:`FrozenDict` subclasses ``dict`` rather than implementing ``Mapping`` on purpose: results
stay JSON-serialisable as they are, print like dicts and compare equal to plain dicts, while
every mutating method refuses and the hash is that of the items.

Examples
--------
>>> v = FrozenDict({"o1": 2, "o2": 0})
>>> v == {"o1": 2, "o2": 0}, hash(v) == hash(FrozenDict(o1=2, o2=0))
(True, True)
>>> v["o1"] = 3
Traceback (most recent call last):
...
TypeError: FrozenDict is immutable
>>> import json; json.dumps(v)
'{"o1": 2, "o2": 0}'
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NoReturn, TypeVar

__all__ = ["FrozenDict", "freeze"]

K = TypeVar("K")
V = TypeVar("V")


class FrozenDict(dict[K, V]):
    """A dict that cannot change after it is made; hashable when its values are."""

    __slots__ = ()

    def _refuse(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise TypeError(f"{type(self).__name__} is immutable")

    __setitem__ = __delitem__ = __ior__ = _refuse
    clear = pop = popitem = setdefault = update = _refuse

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(self.items()))

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and copy would otherwise fill an empty instance item by item
        return (type(self), (dict(self),))


def freeze(value: Any) -> Any:
    """``value`` with every dict inside it a :class:`FrozenDict` and every list a tuple."""
    if isinstance(value, Mapping):
        return FrozenDict({k: freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    return value
