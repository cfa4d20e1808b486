"""Homotopy classes and winding numbers of the paths that produced a sensor word
(docs/homotopy-basis.md and docs/homotopy.md).

The front door of the topology layer. :func:`homotopy_classes` returns a :class:`HomotopyResult`:
the set of possible classes of loops at a basepoint (or of open paths closed back to it), in the
basis of docs/homotopy-basis.md, together with what the environment lets the word determine. Three
methods, all giving the same answer in the same basis wherever they apply:

``"perfect"``
    Prop. 5.1 — a perfect collection (one directed beam per obstacle, joining it to the outer
    wall, nothing else): rename every letter. Constant work per observation.
``"forest"``
    Props. 5.2–5.3 — a sufficient collection of disjoint, distinguishable, directed beams, reduced
    to a minimally sufficient spanning forest: letters outside the forest are deleted and each
    forest beam's letter becomes the standard-basis word of its loop.
``"general"``
    Sec. 5.3 — any beams: sample paths per edge of ``G`` and the minimal automaton of the reduced
    words of all walks (:mod:`beamfilter.topology.general`,
    :class:`~beamfilter.topology.homotopy_set.HomotopySet`).

``"auto"`` takes the first that applies, in that order (they are also fastest in that order).

Sufficiency
-----------
If a region encloses obstacles (it is not simply connected around them), a body can circle those
obstacles inside that region without crossing a beam, so the word cannot determine how often it
did. The result then says which regions enclose which obstacles and which of them the body may
have visited (``undetermined`` lists the obstacles enclosed by a visited region; when it is empty
the answer is exact even in an insufficient environment). In that case:

- ``classes`` holds the classes of the sample-path loops of the walks (every one of them is a
  possible class, but the possible classes are infinitely many: any of them with silent loops
  around undetermined obstacles inserted while the body was in an enclosing region);
- ``determined_classes`` holds the exact set of the classes' images with the undetermined
  generators deleted (the image in the free group on the other obstacles), and the winding
  numbers and Magnus invariants are reported over the determined generators only — those are
  exact.

Examples
--------
>>> from beamfilter.io.geojson import load_environment
>>> from beamfilter.geometry.decomposition import decompose
>>> from beamfilter.graph.region_graph import region_graph
>>> g = region_graph(decompose(load_environment("examples/fig3b.geojson")))
>>> r = homotopy_classes(g, "b b", (0.75, 1.5))
>>> r.method, r.sufficient, r.count()
('general', True, 1)
>>> [str(w) for w in r.classes]
['1']
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from beamfilter.environment import Point2
from beamfilter.errors import HomotopySetError, MethodError
from beamfilter.filters.region_filter import encode_word
from beamfilter.topology.basis import HomotopyBasis, crossing_word
from beamfilter.topology.freegroup import FreeWord, abelianize, substitute
from beamfilter.topology.general import (
    closing_path,
    determined_walks,
    forward_regions,
    general_walks,
    region_walks,
    split_generators,
)
from beamfilter.topology.homotopy_set import HomotopySet, PathContext, WalkLayers
from beamfilter.topology.winding import (
    invariant_set,
    vectors_as_dicts,
    winding_vector_set,
    word_invariants,
)

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = [
    "METHODS",
    "HomotopyResult",
    "WindingResult",
    "choose_method",
    "class_loop",
    "homotopy_classes",
    "homotopy_classes_by_regions",
    "invariants",
    "winding_vectors",
]

Method = Literal["auto", "perfect", "forest", "general"]
#: The methods, in the order ``"auto"`` tries them.
METHODS: tuple[str, ...] = ("perfect", "forest", "general")


# --------------------------------------------------------------------------------------------
# Which method


def _beam_basis() -> Any:
    """The perfect / forest module, or ``None`` when it is not available."""
    try:
        from beamfilter.topology import beam_basis
    except ImportError:  # pragma: no cover - only while the module is being built
        return None
    return beam_basis


def _why_not(graph: RegionGraph, method: str) -> str | None:
    """Why ``method`` does not apply to ``graph`` (``None`` when it does)."""
    if method == "general":
        return None
    if method not in METHODS:
        raise MethodError(method, known=("auto", *METHODS))
    bb = _beam_basis()
    if bb is None:  # pragma: no cover
        return "the beam-basis methods are not available"
    problem: str | None = (bb.perfect_problem(graph) if method == "perfect"
                           else bb.ddd_problem(graph))
    return problem


def choose_method(graph: RegionGraph, method: str = "auto") -> str:
    """The method that will run: ``method`` itself if it applies, or the best one for ``"auto"``.

    Raises
    ------
    MethodError
        For an unknown method, or a method that does not apply (naming why).

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> choose_method(region_graph(decompose(load_environment("examples/fig1.geojson"))))
    'general'
    """
    if method == "auto":
        for m in METHODS:
            if _why_not(graph, m) is None:
                return m
        return "general"  # pragma: no cover - general always applies
    why = _why_not(graph, method)
    if why is not None:
        raise MethodError(method, why)
    return method


# --------------------------------------------------------------------------------------------
# Results


@dataclass(frozen=True, eq=False)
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
    """

    classes: HomotopySet
    determined_classes: HomotopySet
    method: str
    basis: HomotopyBasis
    sufficient: bool
    enclosing: dict[str, tuple[str, ...]]
    visited: dict[str, tuple[str, ...]]
    undetermined: tuple[str, ...]
    basepoint: Point2 | None
    end: Point2 | None = None
    closing: tuple[Point2, ...] = ()
    walks: WalkLayers | None = field(default=None, repr=False)
    _graph: Any = field(default=None, repr=False)
    _word: Any = field(default=None, repr=False)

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
        >>> from beamfilter.io.geojson import load_environment
        >>> from beamfilter.geometry.decomposition import decompose
        >>> from beamfilter.graph.region_graph import region_graph
        >>> g = region_graph(decompose(load_environment("examples/insufficient.geojson")))
        >>> r = homotopy_classes(g, "", (7, 4))     # in the region around o2
        >>> r.check("1"), r.check("o2 o2"), r.check("o1")
        ('possible', 'undetermined', 'impossible')

        Raises
        ------
        beamfilter.errors.HomotopySetError
            If the class uses a generator that is not in the basis (a typo, not a class).
        """
        w = _as_word(klass)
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
        walks, ctx = general_walks(self._graph, self._word, self.basepoint,  # type: ignore[arg-type]
                                   end=self.end, basis=self.basis)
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


@dataclass(frozen=True)
class WindingResult:
    """The possible winding vectors (and higher invariants) of a sensor word's loops.

    ``vectors`` are over the ``generators`` the word determines (all of them when
    ``undetermined`` is empty), each a dict in basis order.
    """

    vectors: list[dict[str, int]]
    generators: tuple[str, ...]
    undetermined: tuple[str, ...]
    method: str
    sufficient: bool
    invariants: list[dict[str, Any]] | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"vectors": self.vectors, "method": self.method,
                               "sufficient": self.sufficient}
        if self.undetermined:
            out["undetermined"] = list(self.undetermined)
        if self.invariants is not None:
            out["invariants"] = self.invariants
        return out


# --------------------------------------------------------------------------------------------
# The front door


def _as_word(item: object) -> FreeWord:
    if isinstance(item, FreeWord):
        return item
    if isinstance(item, str):
        return FreeWord.parse(item)
    return FreeWord.from_json(list(item))  # type: ignore[call-overload]


def _enclosing(graph: RegionGraph) -> dict[str, tuple[str, ...]]:
    return {r.id: tuple(r.encloses) for r in graph.decomposition.regions if r.encloses}


def _point(p: Sequence[float] | None) -> Point2 | None:
    return None if p is None else (float(p[0]), float(p[1]))


def _setup(graph: RegionGraph, basepoint: Sequence[float], end: Sequence[float] | None,
           method: str, basis: HomotopyBasis | None,
           ) -> tuple[HomotopyBasis, str, Point2, Point2 | None]:
    """What each front-door function starts from: the basis, the method that runs, x_0, x_1."""
    b = basis if basis is not None else HomotopyBasis.of(graph)
    chosen = choose_method(graph, method)
    return b, chosen, (float(basepoint[0]), float(basepoint[1])), _point(end)


def homotopy_classes(graph: RegionGraph, word: Any, basepoint: Sequence[float], *,
                     end: Sequence[float] | None = None, method: str = "auto",
                     basis: HomotopyBasis | None = None) -> HomotopyResult:
    """The possible homotopy classes of the paths at ``basepoint`` that produced ``word``.

    Parameters
    ----------
    graph
        The region graph ``G``.
    word
        The sensor word: text (docs/filters.md), observations, tokens or codes.
    basepoint
        ``x_0``: the loop's start and end point (the open path's start point).
    end
        ``x_1`` for an open path from ``x_0`` to ``x_1``, closed by the straight segment back
        to ``x_0`` (or, if that segment leaves the free space, by a fixed path through the
        regions: :func:`beamfilter.topology.general.closing_path`).
    method
        ``"auto"``, ``"perfect"``, ``"forest"`` or ``"general"`` (see the module docstring).
    basis
        The basis (default: the environment's, docs/homotopy-basis.md).

    Returns
    -------
    HomotopyResult

    Raises
    ------
    InconsistentWordError
        If no path from ``x_0`` (to ``x_1``) produces the word, with the first impossible index.
    MethodError
        If ``method`` does not apply to the environment.
    LocationError
        If a point is on a beam, inside an obstacle or outside ``W``.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/perfect.geojson")))
    >>> r = homotopy_classes(g, "a b a' b'", (0.5, 0.5))   # the paper's Fig. 19
    >>> r.method, [str(w) for w in r.classes]
    ('perfect', ['o1 o2 o1^-1 o2^-1'])
    """
    b, chosen, x0, x1 = _setup(graph, basepoint, end, method, basis)
    enclosing = _enclosing(graph)
    sufficient = graph.decomposition.sufficient
    if chosen == "general":
        walks, ctx = general_walks(graph, word, x0, end=x1, basis=b)
        return _result_from_walks(graph, walks, ctx, "general", b, sufficient, enclosing,
                                  x0, x1)
    klass, closing = _beam_basis_class(graph, word, x0, x1, chosen, b)
    ctx = PathContext(graph, b, x0, x1 if x1 is not None else x0, closing)
    s = HomotopySet.of_words([klass], b.generators, context=ctx)
    return HomotopyResult(s, s, chosen, b, sufficient, enclosing, {}, (), x0, x1, closing,
                          None, graph, word)


def _result_from_walks(graph: RegionGraph, walks: WalkLayers, ctx: PathContext, method: str,
                       basis: HomotopyBasis, sufficient: bool,
                       enclosing: dict[str, tuple[str, ...]], x0: Point2 | None,
                       x1: Point2 | None) -> HomotopyResult:
    classes = HomotopySet.build(walks, ctx)
    projected, undetermined = determined_walks(graph, walks)
    visited_ids = {graph.region_ids[r] for r in walks.visited_regions()}
    visited = {r: o for r, o in enclosing.items() if r in visited_ids}
    determined = classes if not undetermined else HomotopySet.build(projected)
    return HomotopyResult(classes, determined, method, basis, sufficient, enclosing, visited,
                          undetermined, x0, x1, ctx.closing, walks, graph, None)


def _beam_basis_class(graph: RegionGraph, word: Any, x0: Point2, x1: Point2 | None,
                      method: str, basis: HomotopyBasis) -> tuple[FreeWord, tuple[Point2, ...]]:
    """The class by the perfect or forest method, and the closing path used."""
    bb = _beam_basis()
    d = graph.decomposition
    codes = encode_word(graph, word)
    end = x0 if x1 is None else x1
    # the same consistency errors as the general method (the beam methods only walk forward)
    forward_regions(graph, codes, d.locate(*x0).index, d.locate(*end).index)
    obs = [graph.alphabet[int(c)] for c in codes]
    closing = closing_path(graph, x0, end)
    stop: Point2 | None = None
    if len(closing) == 2:
        stop = end  # closed by the straight segment, as the beam methods do themselves
    elif closing:
        # closed through the regions instead: that path's own crossings complete the loop's word
        from beamfilter.simulate import polyline_crossings

        obs += [c.observation for c in polyline_crossings(d, closing)]
    if method == "perfect":
        klass = bb.perfect_class(graph, obs, basis, x0, stop)
    else:
        klass = bb.forest_class(graph, obs, bb.sufficient_forest(graph), basis, x0, stop)
    return klass, closing


def homotopy_classes_by_regions(graph: RegionGraph, word: Any, *,
                                starts: Iterable[int | str] | None = None,
                                basis: HomotopyBasis | None = None,
                                ) -> dict[tuple[str, str], HomotopyResult]:
    """Classes for unknown end points, grouped by (start region id, end region id).

    Each group's paths run between the two regions' sample points and are closed by the fixed
    path between them (:func:`beamfilter.topology.general.closing_path`), so classes can be
    compared within a group (the paper's last remark of Sec. 5.3). Always the general method.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/fig7.geojson")))
    >>> sorted(homotopy_classes_by_regions(g, "a"))
    [('r1', 'r2'), ('r3', 'r4')]
    """
    b = basis if basis is not None else HomotopyBasis.of(graph)
    enclosing = _enclosing(graph)
    sufficient = graph.decomposition.sufficient
    ids = graph.region_ids
    out: dict[tuple[str, str], HomotopyResult] = {}
    for (s, t), (walks, ctx) in region_walks(graph, word, starts=starts, basis=b).items():
        out[(ids[s], ids[t])] = _result_from_walks(graph, walks, ctx, "general", b, sufficient,
                                                   enclosing, ctx.start, ctx.end)
    return out


def winding_vectors(graph: RegionGraph, word: Any, basepoint: Sequence[float], *,
                    end: Sequence[float] | None = None, method: str = "auto",
                    order: int = 1, basis: HomotopyBasis | None = None) -> WindingResult:
    """The possible winding vectors of the loops at ``basepoint`` that produced ``word``.

    The perfect and forest methods count per beam with constant work per observation (paper
    Sec. 6.1–6.2); the general method runs a dynamic programme over ``H`` with exact sets of
    vectors, without going through the classes. With ``order >= 2`` the result also carries
    :func:`invariants`. Vectors are over the determined generators only.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/perfect.geojson")))
    >>> winding_vectors(g, "a b a b'", (0.5, 0.5)).vectors
    [{'o1': 2, 'o2': 0, 'o3': 0}]
    """
    b, chosen, x0, x1 = _setup(graph, basepoint, end, method, basis)
    sufficient = graph.decomposition.sufficient
    if chosen == "general":
        walks, _ = general_walks(graph, word, x0, end=x1, basis=b)
        gens, undetermined = split_generators(graph, walks)
        vecs = vectors_as_dicts(winding_vector_set(walks, gens), gens)
        inv = invariant_set(walks, order, gens) if order >= 2 else None
        return WindingResult(vecs, gens, undetermined, chosen, sufficient, inv)
    vec = _beam_basis_winding(graph, word, x0, x1, chosen, b)
    inv = invariants(graph, word, x0, end=x1, method=chosen, order=order, basis=b) \
        if order >= 2 else None
    return WindingResult([vec], b.generators, (), chosen, sufficient, inv)


def _beam_basis_winding(graph: RegionGraph, word: Any, x0: Point2, x1: Point2 | None,
                        method: str, basis: HomotopyBasis) -> dict[str, int]:
    """Per-beam counters for a loop (Sec. 6.1–6.2); an open path goes through its class."""
    if x1 is not None and x1 != x0:
        klass, _ = _beam_basis_class(graph, word, x0, x1, method, basis)
        return abelianize(klass, basis.generators)
    bb = _beam_basis()
    d = graph.decomposition
    codes = encode_word(graph, word)
    r0 = d.locate(*x0).index
    forward_regions(graph, codes, r0, r0)
    counts = bb.winding_counters(graph, [graph.alphabet[int(c)] for c in codes])
    return {g: int(counts[g]) for g in basis.generators}


def invariants(graph: RegionGraph, word: Any, basepoint: Sequence[float], *,
               end: Sequence[float] | None = None, method: str = "auto", order: int = 2,
               basis: HomotopyBasis | None = None) -> list[dict[str, Any]]:
    """The distinct possible winding and order-``order`` Magnus invariants (docs/homotopy.md).

    Each entry is ``{"winding": {g: n}, "order2": {"gi gj": c_ij}}`` (``order2`` for
    ``order >= 2``, keys for ``i < j`` in basis order; with ``order >= 3`` also ``"magnus"``:
    every nonzero coefficient up to that degree, keyed by monomial). Over the determined
    generators only. The general method runs a dynamic programme over ``H`` with exact sets of
    truncated series (the Magnus map is a homomorphism, so it can run on unreduced walks).

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/perfect.geojson")))
    >>> invariants(g, "a b a' b'", (0.5, 0.5), order=2)   # the paper's Fig. 19
    [{'winding': {'o1': 0, 'o2': 0, 'o3': 0}, 'order2': {'o1 o2': 1, 'o1 o3': 0, 'o2 o3': 0}}]
    """
    b, chosen, x0, x1 = _setup(graph, basepoint, end, method, basis)
    if chosen == "general":
        walks, _ = general_walks(graph, word, x0, end=x1, basis=b)
        gens, _ = split_generators(graph, walks)
        return invariant_set(walks, order, gens)
    klass, _ = _beam_basis_class(graph, word, x0, x1, chosen, b)
    return [word_invariants(klass, b.generators, order)]


# --------------------------------------------------------------------------------------------
# A loop of a given class, for pictures


def class_loop(graph: RegionGraph, klass: FreeWord | str | Sequence[str],
               basepoint: Sequence[float], basis: HomotopyBasis | None = None,
               ) -> tuple[Point2, ...]:
    """A loop at ``basepoint`` in the free space whose class is ``klass`` (no sensor word needed).

    ``X`` is open, so the loop keeps a clearance ``c`` from every obstacle and the wall: the
    free space is shrunk by ``c`` and then cut along thin strips around the imaginary rays into
    pieces. Inside a piece any path has the empty crossing word, and stepping across a ray
    between two pieces reads one letter. For each generator, a shortest closed sequence of
    crossings from the basepoint's piece that reads exactly that generator is searched (breadth
    first, over pieces and reduced words); its loop is drawn through the pieces (shortest paths
    inside each), and the loop of a word is the concatenation of its letters' loops (reversed for
    an inverse letter). ``c`` starts at the sample paths' clearance
    (:data:`beamfilter.geometry.sample_paths.TOP_CLEARANCE` times the environment's diameter, and
    at most half the basepoint's distance to the boundary of ``X``) and is halved, down to the
    simulator's :data:`beamfilter.simulate.CLEARANCE` tolerances, while shrinking would close a
    passage between obstacles (the shrunk space must have one hole per obstacle) or no loop is
    found. The result is checked: it lies in ``X`` and its crossing word is ``klass``.

    Raises
    ------
    HomotopySetError
        If no such loop is found within the search limits (draw the class from a sensor word
        instead: :meth:`HomotopyResult.representative_path`), or the basepoint lies on a ray.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.topology.basis import crossing_word
    >>> from shapely.geometry import LineString
    >>> g = region_graph(decompose(load_environment("examples/fig1.geojson")))
    >>> loop = class_loop(g, "o1 o2^-1", (1, 1))
    >>> loop[0] == loop[-1] == (1.0, 1.0), str(crossing_word(HomotopyBasis.of(g), loop))
    (True, 'o1 o2^-1')
    >>> env = g.decomposition.environment
    >>> round(env.free_space.boundary.distance(LineString(loop)), 2)   # 1% of the diameter
    0.16
    """
    from shapely.geometry import LineString, Point

    from beamfilter.errors import PathError
    from beamfilter.geometry.sample_paths import TOP_CLEARANCE
    from beamfilter.simulate import CLEARANCE, polyline_crossings

    b = basis if basis is not None else HomotopyBasis.of(graph)
    w = _as_word(klass)
    x0 = (float(basepoint[0]), float(basepoint[1]))
    d = graph.decomposition
    d.locate(*x0)
    env = d.environment
    room = float(env.free_space.boundary.distance(Point(x0)))
    clearance = min(TOP_CLEARANCE * env.diameter, room / 2)
    lowest = min(CLEARANCE * env.tolerance, clearance)
    fallback: tuple[Point2, ...] | None = None
    while clearance >= lowest:
        cut = _CutSpace.shrunk(d, b, clearance, x0)
        if cut is not None:
            home = cut.piece_of(x0)
            try:
                loop = cut.off_beams(cut.loop(home, x0, w))
            except _NoLoopFound:
                pass
            else:
                if crossing_word(b, loop) != w or (  # pragma: no cover - guards the construction
                        len(loop) > 1 and not env.free_space.contains(LineString(loop))):
                    raise HomotopySetError(f"could not draw a loop of class {w}")
                try:
                    polyline_crossings(d, loop)
                except PathError:
                    # the loop touches a beam end or runs too close along a beam, so it reads
                    # no clear sensor word: another clearance draws it elsewhere
                    fallback = fallback or loop
                else:
                    return loop
        clearance /= 2
    if fallback is not None:  # a loop of the class in X all the same
        return fallback
    raise HomotopySetError(
        f"found no loop of class {w} from the basepoint within the search limits (the free "
        "space cut along the imaginary rays is too intricate here, or its passages too narrow)")


class _NoLoopFound(Exception):
    """The search of :meth:`_CutSpace.generator_loop` gave up (try a smaller clearance)."""


class _CutSpace:
    """The free space shrunk by a clearance and cut along thin strips around the imaginary rays."""

    #: Search limits of :meth:`generator_loop`: longest intermediate word, states visited.
    MAX_WORD = 12
    MAX_STATES = 200_000

    @classmethod
    def shrunk(cls, d: Any, basis: HomotopyBasis, clearance: float,
               x0: Point2) -> _CutSpace | None:
        """The cut space at ``clearance``, or ``None`` if shrinking the free space by it changes
        its topology around ``x0`` (closes a passage between obstacles or to the wall)."""
        import shapely
        from shapely.geometry import Point

        env = d.environment
        here = Point(x0)
        parts = [p for p in shapely.get_parts(env.free_space.buffer(-clearance))
                 if p.contains(here)]
        # holes of the shrunk space are grown obstacles, each holding at least one obstacle: as
        # many holes as obstacles means none merged, so loops there are loops of X, class for class
        if len(parts) != 1 or len(parts[0].interiors) != len(env.obstacles):
            return None
        return cls(d, basis, parts[0])

    def __init__(self, d: Any, basis: HomotopyBasis, free: Any) -> None:
        import shapely
        from shapely.geometry import LineString

        from beamfilter.simulate import CLEARANCE

        env = d.environment
        self.d = d
        self.basis = basis
        top = env.wall.bounds[3] + env.diameter
        self.width = max(50 * env.tolerance, 2e-4 * env.diameter)
        self.beam_clearance = CLEARANCE * env.tolerance
        self.vertices = shapely.points(d.vertices)
        self.rays = {g: LineString([basis.anchors[g], (basis.anchors[g][0], top)])
                     for g in basis.generators}
        strips = [r.buffer(self.width, cap_style="flat") for r in self.rays.values()]
        cut = free.difference(shapely.union_all(strips)) if strips else free
        self.pieces = [p for p in shapely.get_parts(cut) if p.area > 0]
        self.tree = shapely.STRtree(self.pieces)
        self.free = free
        self._triangulations: dict[int, Any] = {}
        self._crossings: list[tuple[int, int, int, Point2, Point2]] | None = None

    def piece_of(self, p: Point2) -> int:
        from shapely.geometry import Point

        hits = self.tree.query(Point(p), predicate="within")
        if len(hits) == 0:
            raise HomotopySetError(f"the point ({p[0]:g}, {p[1]:g}) lies on an imaginary ray; "
                                   "move it a little")
        return int(hits[0])

    def crossings(self) -> list[tuple[int, int, int, Point2, Point2]]:
        """``(from piece, to piece, letter, from point, to point)`` for every crossing site.

        Letters are ``2j`` (generator ``j``, read crossing westwards) and ``2j + 1``; several
        heights per ray piece, since the pieces beside a ray change where other rays start.
        """
        if self._crossings is not None:
            return self._crossings
        import shapely

        anchor_ys = sorted(a[1] for a in self.basis.anchors.values())
        out: list[tuple[int, int, int, Point2, Point2]] = []
        for j, g in enumerate(self.basis.generators):
            ray = self.rays[g]
            ax = ray.coords[0][0]
            for part in shapely.get_parts(ray.intersection(self.free)):
                ys = sorted(c[1] for c in part.coords)
                lo, hi = ys[0], ys[-1]
                cuts = [lo] + [y for y in anchor_ys if lo < y < hi] + [hi]
                # the first site just above where the ray enters the space keeps small loops
                # small; the others are alternatives, used when a beam is in the way
                spans = [(lo, hi, (0.02, 0.05, 0.1))] + [
                    (u, v, (0.5, 0.4, 0.6)) for u, v in itertools.pairwise(cuts)]
                for u, v, fractions in spans:
                    for f in fractions:
                        site = self._site(ax, u + f * (v - u))
                        if site is not None:
                            east, west, pe, pw = site
                            out.append((pe, pw, 2 * j, east, west))
                            out.append((pw, pe, 2 * j + 1, west, east))
                            break
        self._crossings = out
        return out

    def _site(self, ax: float, y: float) -> tuple[Point2, Point2, int, int] | None:
        """The two ends of a crossing of the ray at ``x = ax`` at height ``y`` and their pieces,
        or ``None`` if that crossing would leave the space or come near a beam."""
        import shapely
        from shapely.geometry import LineString, Point

        from beamfilter.errors import PathError
        from beamfilter.simulate import polyline_crossings

        east, west = (ax + 3 * self.width, y), (ax - 3 * self.width, y)
        pe = self.tree.query(Point(east), predicate="within")
        pw = self.tree.query(Point(west), predicate="within")
        if not (len(pe) and len(pw)):
            return None
        seg = LineString([west, east])
        if not self.free.contains(seg):
            return None
        # crossing a beam on the way is fine (the sensor word does not matter here), but not
        # near a beam end or crossing point, along a beam or at a grazing angle
        if len(self.vertices) and bool(shapely.dwithin(self.vertices, seg,
                                                       self.beam_clearance).any()):
            return None
        try:
            polyline_crossings(self.d, [west, east])
        except PathError:
            return None
        return east, west, int(pe[0]), int(pw[0])

    def off_beams(self, loop: Sequence[Point2]) -> tuple[Point2, ...]:
        """``loop`` with every vertex that lies on a beam (within twice the environment's
        tolerance) moved a little off it, inside the shrunk space: shortest paths bend at corners
        of the pieces, and a beam through such a corner would put a vertex on it, where a path
        reads no clear sensor word (the simulator refuses it)."""
        import math

        import shapely

        tree = self.d.interval_tree
        margin = 2 * self.d.environment.tolerance

        def near_beam(p: Point2) -> bool:
            return bool(len(tree.query(shapely.Point(p), predicate="dwithin", distance=margin)))

        out = list(loop)
        for k in range(1, len(out) - 1):
            if not near_beam(out[k]):
                continue
            a, (vx, vy), b = out[k - 1], out[k], out[k + 1]
            for r in (2 * margin, 4 * margin, 8 * margin, 16 * margin):
                moved = [(vx + r * math.cos(t), vy + r * math.sin(t))
                         for t in (i * math.pi / 8 for i in range(16))]
                fits = [q for q in moved if not near_beam(q)
                        and self.free.covers(shapely.LineString([a, q, b]))]
                if fits:
                    out[k] = fits[0]
                    break
        return tuple(out)

    def path(self, piece: int, a: Point2, b: Point2) -> list[Point2]:
        """A shortest path from ``a`` to ``b`` inside one piece."""
        from shapely.geometry import LineString

        from beamfilter.geometry.sample_paths import TriangulatedPolygon

        polygon = self.pieces[piece]
        if polygon.covers(LineString([a, b])):
            return [a, b]
        if piece not in self._triangulations:
            self._triangulations[piece] = TriangulatedPolygon(polygon)
        for candidate in self._triangulations[piece].paths(a, b):
            if polygon.covers(LineString(candidate)):
                return list(candidate)
        raise _NoLoopFound(f"no path inside a piece from {a} to {b}")  # pragma: no cover

    def loop(self, home: int, x0: Point2, word: FreeWord) -> tuple[Point2, ...]:
        """The loop of ``word`` at ``x0``: its letters' loops end to end."""
        loops: dict[str, list[Point2]] = {}
        out: list[Point2] = [x0]
        for g, e in word.letters:
            if g not in loops:
                loops[g] = self.generator_loop(home, x0, g)
            piece = loops[g] if e > 0 else loops[g][::-1]
            out.extend(piece[1:])
        return tuple(out)

    def generator_loop(self, home: int, x0: Point2, generator: str) -> list[Point2]:
        """A loop from ``x0`` (in piece ``home``) whose crossing word is ``generator``."""
        from collections import deque

        target = (2 * self.basis.generators.index(generator),)
        by_piece: dict[int, list[int]] = {}
        sites = self.crossings()
        for k, site in enumerate(sites):
            by_piece.setdefault(site[0], []).append(k)
        start: tuple[int, tuple[int, ...]] = (home, ())
        back: dict[tuple[int, tuple[int, ...]], tuple[Any, int] | None] = {start: None}
        queue = deque([start])
        goal = (home, target)
        while queue and goal not in back and len(back) < self.MAX_STATES:
            piece, word = queue.popleft()
            for k in by_piece.get(piece, ()):
                _, nxt, letter, _, _ = sites[k]
                red = word[:-1] if word and word[-1] == letter ^ 1 else (*word, letter)
                state = (nxt, red)
                if len(red) <= self.MAX_WORD and state not in back:
                    back[state] = ((piece, word), k)
                    queue.append(state)
        if goal not in back:
            raise _NoLoopFound(generator)
        used: list[int] = []
        state = goal
        while back[state] is not None:
            prev, k = back[state]  # type: ignore[misc]
            used.append(k)
            state = prev
        used.reverse()
        out: list[Point2] = [x0]
        here = home
        for k in used:
            _, nxt, _, a, bpt = sites[k]
            out.extend(self.path(here, out[-1], a)[1:])
            out.append(bpt)
            here = nxt
        out.extend(self.path(here, out[-1], x0)[1:])
        return out
