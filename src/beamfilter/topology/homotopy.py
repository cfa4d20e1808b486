"""Homotopy classes and winding numbers of the paths that produced a sensor word
(docs/homotopy-basis.md and docs/homotopy.md).

The front door of the topology layer. :func:`homotopy_classes` returns a
:class:`~beamfilter.topology.results.HomotopyResult`: the set of possible classes of loops at a
basepoint (or of open paths closed back to it), in the basis of docs/homotopy-basis.md, together
with what the environment lets the word determine. Three methods, all giving the same answer in
the same basis wherever they apply:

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
>>> import beamfilter as bf
>>> g = bf.examples.plan("fig3b").graph
>>> r = homotopy_classes(g, "b b", (0.75, 1.5))
>>> r.method, r.sufficient, r.count()
('general', True, 1)
>>> [str(w) for w in r.classes]
['1']
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, Literal

from beamfilter.environment import Point2
from beamfilter.errors import MethodError
from beamfilter.filters.tables import encode_word
from beamfilter.topology import beam_basis as bb
from beamfilter.topology.basis import HomotopyBasis
from beamfilter.topology.beam_collections import ddd_problem, perfect_problem
from beamfilter.topology.beam_winding import winding_counters
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.frozen import FrozenDict, freeze
from beamfilter.topology.general import (
    closing_path,
    determined_walks,
    forward_regions,
    general_walks,
    region_walks,
    split_generators,
)
from beamfilter.topology.homotopy_set import HomotopySet, PathContext
from beamfilter.topology.results import HomotopyResult, WindingResult
from beamfilter.topology.walks import WalkLayers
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
    "choose_method",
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


def _why_not(graph: RegionGraph, method: str) -> str | None:
    """Why ``method`` does not apply to ``graph`` (``None`` when it does)."""
    if method == "general":
        return None
    if method not in METHODS:
        raise MethodError(method, known=("auto", *METHODS))
    return perfect_problem(graph) if method == "perfect" else ddd_problem(graph)


def choose_method(graph: RegionGraph, method: str = "auto") -> str:
    """The method that will run: ``method`` itself if it applies, or the best one for ``"auto"``.

    Raises
    ------
    MethodError
        For an unknown method, or a method that does not apply (naming why).

    Examples
    --------
    >>> import beamfilter as bf
    >>> choose_method(bf.examples.plan("fig1").graph)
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
# The front door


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
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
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
    ctx = PathContext(graph=graph, basis=b, start=x0, end=x1 if x1 is not None else x0,
                      closing=closing)
    s = HomotopySet.of_words([klass], b.generators, context=ctx)
    return HomotopyResult(classes=s, determined_classes=s, method=chosen, basis=b,
                          sufficient=sufficient, enclosing=enclosing, visited={},
                          undetermined=(), basepoint=x0, end=x1, closing=closing, graph=graph,
                          word=word)


def _result_from_walks(graph: RegionGraph, walks: WalkLayers, ctx: PathContext, method: str,
                       basis: HomotopyBasis, sufficient: bool,
                       enclosing: dict[str, tuple[str, ...]], x0: Point2,
                       x1: Point2 | None) -> HomotopyResult:
    classes = HomotopySet.build(walks, ctx)
    projected, undetermined = determined_walks(graph, walks)
    visited_ids = {graph.region_ids[r] for r in walks.visited_regions()}
    visited = {r: o for r, o in enclosing.items() if r in visited_ids}
    determined = classes if not undetermined else HomotopySet.build(projected)
    return HomotopyResult(classes=classes, determined_classes=determined, method=method,
                          basis=basis, sufficient=sufficient, enclosing=enclosing,
                          visited=visited, undetermined=undetermined, basepoint=x0, end=x1,
                          closing=ctx.closing, walks=walks, graph=graph)


def _beam_basis_class(graph: RegionGraph, word: Any, x0: Point2, x1: Point2 | None,
                      method: str, basis: HomotopyBasis) -> tuple[FreeWord, tuple[Point2, ...]]:
    """The class by the perfect or forest method, and the closing path used."""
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
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig7").graph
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
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
    >>> winding_vectors(g, "a b a b'", (0.5, 0.5)).vectors
    ({'o1': 2, 'o2': 0, 'o3': 0},)
    """
    b, chosen, x0, x1 = _setup(graph, basepoint, end, method, basis)
    sufficient = graph.decomposition.sufficient
    if chosen == "general":
        walks, _ = general_walks(graph, word, x0, end=x1, basis=b)
        gens, undetermined = split_generators(graph, walks)
        vecs = vectors_as_dicts(winding_vector_set(walks, gens), gens)
        inv = invariant_set(walks, order, gens) if order >= 2 else None
        return WindingResult(vectors=freeze(vecs), generators=gens, undetermined=undetermined,
                             method=chosen, sufficient=sufficient,
                             invariants=None if inv is None else freeze(inv))
    vec = _beam_basis_winding(graph, word, x0, x1, chosen, b)
    inv = invariants(graph, word, x0, end=x1, method=chosen, order=order, basis=b) \
        if order >= 2 else None
    return WindingResult(vectors=(FrozenDict(vec),), generators=b.generators, undetermined=(),
                         method=chosen, sufficient=sufficient,
                         invariants=None if inv is None else freeze(inv))


def _beam_basis_winding(graph: RegionGraph, word: Any, x0: Point2, x1: Point2 | None,
                        method: str, basis: HomotopyBasis) -> dict[str, int]:
    """Per-beam counters for a loop (Sec. 6.1–6.2); an open path goes through its class."""
    if x1 is not None and x1 != x0:
        klass, _ = _beam_basis_class(graph, word, x0, x1, method, basis)
        return abelianize(klass, basis.generators)
    d = graph.decomposition
    codes = encode_word(graph, word)
    r0 = d.locate(*x0).index
    forward_regions(graph, codes, r0, r0)
    counts = winding_counters(graph, [graph.alphabet[int(c)] for c in codes])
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
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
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
