"""The results of the topology front door: :class:`HomotopyResult` and :class:`WindingResult`.

Both are frozen, keyword-only values (:mod:`beamfilter.topology.homotopy` builds them); the
dicts inside them are :class:`~beamfilter.topology.frozen.FrozenDict`, so a
:class:`WindingResult` hashes and compares by value.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from beamfilter.environment import Point2
from beamfilter.errors import HomotopySetError
from beamfilter.topology.basis import HomotopyBasis
from beamfilter.topology.freegroup import FreeWord, abelianize, as_free_word, substitute
from beamfilter.topology.frozen import FrozenDict, freeze
from beamfilter.topology.general import general_walks
from beamfilter.topology.homotopy_set import HomotopySet
from beamfilter.topology.walks import WalkLayers
from beamfilter.topology.winding import vectors_as_dicts, winding_vector_set

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph
    from beamfilter.observation import Observation

    #: A sensor word as the front door takes it: text, observations, tokens or codes.
    WordInput = str | Iterable[Observation | int | str]

__all__ = ["HomotopyResult", "WindingResult"]


@dataclass(frozen=True, eq=False, kw_only=True)
class HomotopyResult:
    """The possible homotopy classes of a sensor word's paths, and what is determined.

    Attributes
    ----------
    classes
        The classes (see the module docstring for what they are when ``determined`` is false).
    determined_classes
        The exact set of classes with the ``undetermined`` generators deleted; the same as
        ``classes`` when everything is determined.
    method
        ``"perfect"``, ``"forest"`` or ``"general"``.
    basis
        The docs/homotopy-basis.md basis the words are written in.
    sufficient
        Whether no region of the environment encloses an obstacle.
    enclosing
        Region id → the obstacles it encloses, for every such region.
    visited
        The part of ``enclosing`` about regions the body may have been in.
    undetermined
        The obstacles enclosed by a region the body may have been in, in basis order.
    basepoint, end
        ``x_0`` and ``x_1`` (``end`` is ``None`` for a loop).
    closing
        The fixed path from ``end`` back to ``basepoint`` (``()`` for a loop).
    walks
        The layered graph ``H`` the classes were built from (general method), else ``None``.
    graph, word
        The region graph and the sensor word asked about (to draw representatives of classes
        found without walks).
    """

    classes: HomotopySet
    determined_classes: HomotopySet
    method: str
    basis: HomotopyBasis
    sufficient: bool
    enclosing: Mapping[str, tuple[str, ...]]
    visited: Mapping[str, tuple[str, ...]]
    undetermined: tuple[str, ...]
    basepoint: Point2
    end: Point2 | None = None
    closing: tuple[Point2, ...] = ()
    walks: WalkLayers | None = field(default=None, repr=False)
    graph: RegionGraph = field(repr=False)
    word: WordInput | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "enclosing", FrozenDict(self.enclosing))
        object.__setattr__(self, "visited", FrozenDict(self.visited))

    @property
    def determined(self) -> bool:
        """Whether the word determines the classes exactly (no undetermined obstacle)."""
        return not self.undetermined

    @property
    def determined_generators(self) -> tuple[str, ...]:
        """The generators whose letters the word determines, in basis order."""
        return tuple(g for g in self.basis.generators if g not in self.undetermined)

    def count(self) -> int:
        """Number of classes in :attr:`classes`."""
        return self.classes.count()

    def __contains__(self, klass: object) -> bool:
        return klass in self.classes

    def check(self, klass: FreeWord | str | Sequence[str]) -> Literal[
            "possible", "impossible", "undetermined"]:
        """Whether a claimed class is possible.

        ``"possible"`` if it is in :attr:`classes` (a possible class); ``"impossible"`` if its
        image with the undetermined generators deleted is not in :attr:`determined_classes`
        (then no path producing the word has that class); ``"undetermined"`` otherwise (it
        differs from every sample-path class only by loops the word cannot see).

        Examples
        --------
        >>> import beamfilter as bf
        >>> from beamfilter.topology.homotopy import homotopy_classes
        >>> g = bf.examples.plan("insufficient").graph
        >>> r = homotopy_classes(g, "", (7, 4))     # in the region around o2
        >>> r.check("1"), r.check("o2 o2"), r.check("o1")
        ('possible', 'undetermined', 'impossible')

        Raises
        ------
        beamfilter.errors.HomotopySetError
            If the class uses a generator that is not in the basis (a typo, not a class).
        """
        w = as_free_word(klass)
        unknown = sorted(w.generators.difference(self.basis.generators))
        if unknown:
            raise HomotopySetError(
                f"the class {w} uses {', '.join(repr(g) for g in unknown)}, not a generator of "
                f"the basis ({' '.join(self.basis.generators) or 'none'})")
        if w in self.classes:
            return "possible"
        keep = self.determined_generators
        image = substitute(w, {g: FreeWord.generator(g) for g in keep})
        if self.undetermined and image in self.determined_classes:
            return "undetermined"
        return "impossible"

    def check_path(self, polyline: Sequence[Point2]) -> Literal[
            "possible", "impossible", "undetermined"]:
        """:meth:`check` for the class of a path from the basepoint (closed if open)."""
        return self.check(self.classes.path_class(polyline))

    def representative_path(self, klass: FreeWord | str | Sequence[str]) -> tuple[Point2, ...]:
        """A polyline from the basepoint along one walk of class ``klass`` (Fig. 22b).

        Raises
        ------
        beamfilter.errors.HomotopySetError
            If ``klass`` is not in :attr:`classes`.
        """
        if self.walks is not None:
            return self.classes.representative_path(klass)
        walks, ctx = general_walks(self.graph, self.word, self.basepoint, end=self.end,
                                   basis=self.basis)
        return HomotopySet.build(walks, ctx).representative_path(klass)

    def winding_vectors(self) -> list[dict[str, int]]:
        """The distinct possible winding vectors over the determined generators."""
        gens = self.determined_generators
        if self.walks is not None:
            return vectors_as_dicts(winding_vector_set(self.walks, gens), gens)
        return vectors_as_dicts(sorted({tuple(abelianize(w, gens).values())
                                        for w in self.classes}), gens)

    def to_json(self, limit: int | None = None) -> dict[str, Any]:
        """The CLI's JSON: sufficiency, basis, count and (up to ``limit``) classes."""
        out: dict[str, Any] = {
            "sufficient": self.sufficient,
            "basis": self.basis.to_json(),
            "count": self.count(),
            "classes": self.classes.to_json(limit),
            "method": self.method,
            "determined": self.determined,
        }
        if not self.sufficient:
            out["enclosing"] = {r: list(o) for r, o in self.enclosing.items()}
            out["undetermined"] = list(self.undetermined)
        if self.undetermined:
            out["determined_count"] = self.determined_classes.count()
            out["determined_classes"] = self.determined_classes.to_json(limit)
        return out


@dataclass(frozen=True, kw_only=True)
class WindingResult:
    """The possible winding vectors (and higher invariants) of a sensor word's loops.

    ``vectors`` are over the ``generators`` the word determines (all of them when
    ``undetermined`` is empty), each a dict in basis order; ``invariants`` are those of
    :func:`invariants` (for ``order >= 2``). Both are made immutable (tuples of
    :class:`~beamfilter.topology.frozen.FrozenDict`), so a result is a hashable value.
    """

    vectors: tuple[FrozenDict[str, int], ...]
    generators: tuple[str, ...]
    undetermined: tuple[str, ...]
    method: str
    sufficient: bool
    invariants: tuple[FrozenDict[str, Any], ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "vectors", freeze(self.vectors))
        if self.invariants is not None:
            object.__setattr__(self, "invariants", freeze(self.invariants))

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"vectors": self.vectors, "method": self.method,
                               "sufficient": self.sufficient}
        if self.undetermined:
            out["undetermined"] = list(self.undetermined)
        if self.invariants is not None:
            out["invariants"] = self.invariants
        return out
