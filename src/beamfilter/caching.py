"""The one cache for values derived from an object: kept on the object, as long as it lives.

A class caches what it derives itself with :func:`functools.cached_property`
(:attr:`RegionGraph.matrices <beamfilter.graph.region_graph.RegionGraph.matrices>`, a
decomposition's spatial index). A higher layer that derives something from an object of a lower
layer -- the filters' transition tables from a region graph, sample paths from a decomposition,
the simulator's playfield -- cannot add a property to that class without the lower layer
importing the higher one; it calls :func:`cached_on` instead.

The value is stored in the object's ``__dict__``, where :func:`~functools.cached_property` keeps
its values too. So it lives exactly as long as the object (and may refer back to it, which would
keep both alive for ever in a :class:`weakref.WeakKeyDictionary`), it is never handed to another
object that reuses a freed object's ``id()``, and the object's ``==`` and ``hash`` do not see it.
Like a cached property's value it travels with the object when the object is copied or pickled.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any, TypeVar

__all__ = ["cached_on"]

T = TypeVar("T")

_SLOT = "_beamfilter_cached"


def cached_on(owner: object, build: Callable[..., T], *args: Hashable) -> T:
    """``build(owner, *args)``, computed once per ``owner``, ``build`` and ``args``.

    ``owner`` must have a ``__dict__`` (frozen dataclasses do; classes with ``__slots__`` only do
    not). Two threads asking at once may both build; either result is kept.

    Examples
    --------
    >>> class Graph:
    ...     pass
    >>> calls = []
    >>> def degree_table(graph, scale):
    ...     calls.append(scale)
    ...     return [scale]
    >>> g = Graph()
    >>> cached_on(g, degree_table, 2) is cached_on(g, degree_table, 2)
    True
    >>> cached_on(g, degree_table, 3), cached_on(Graph(), degree_table, 2), calls
    ([3], [2], [2, 3, 2])
    """
    store: dict[tuple[Any, ...], Any] = vars(owner).setdefault(_SLOT, {})
    key = (build, *args)
    try:
        return store[key]
    except KeyError:
        value = store[key] = build(owner, *args)
        return value
