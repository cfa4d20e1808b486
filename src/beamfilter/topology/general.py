"""The general method of the paper's Sec. 5.3: homotopy classes through sample paths
(docs/homotopy-basis.md).

Every region has a sample point and every edge of ``G`` a sample path that crosses only its own
interval (:mod:`beamfilter.graph.sample_paths`); the crossing word of each sample path with the
imaginary rays of docs/homotopy-basis.md is the free-group word of the edge. A walk of ``H`` (a walk
of ``G`` from the basepoint's region that spells the sensor word and ends in the end region) is
mapped to

    connector(x_0 → first sample point) · w_{e_1} ⋯ w_{e_k} · connector(last sample → x_1) · closing

where a connector is the crossing word of a path inside one region through its sample point
(:func:`~beamfilter.geometry.region_paths.sample_connector`, also used to draw the paths) and
``closing`` is the crossing word of the fixed path back from ``x_1`` to ``x_0`` (none for a loop).
:class:`~beamfilter.topology.homotopy_set.HomotopySet` turns the walks into the set of distinct
reduced words without listing walks or region sequences.

Why this is the set of classes: when every region the walks pass through is simply connected, any
two paths through the same region sequence and the same intervals are homotopic (the paper's
Prop. 5.2; a path piece inside a region can be slid onto the sample paths), so every path that
produces the word is homotopic to the sample-path loop of its walk.

When a visited region encloses obstacles, a body may also loop around them there without being
seen. Then the set built here holds the classes of the sample-path loops only: each of them is a
possible class, but not every possible class is among them. What stays exact is the image after
deleting the generators of the enclosed obstacles (:func:`determined_walks`): a silent loop inside
a region is a product of conjugates of those generators, so deleting them kills it.

Closing an open path
--------------------
With an end point ``x_1 != x_0`` the classes are those of the loops closed by the straight segment
``x_1 → x_0`` (docs/homotopy-basis.md). If that segment leaves the free space, the loop is closed
instead by the sample-path polyline of a shortest walk of ``G`` from the end region to the start
region (fewest crossings; ties broken by edge order), entered and left through region paths; the
same fixed closing path is used for every walk and for :meth:`HomotopySet.contains_path`, so classes
stay comparable.

Examples
--------
>>> import beamfilter as bf
>>> plan = bf.examples.plan("perfect")
>>> env, g = plan.environment, plan.graph
>>> s = general_classes(g, "", (0.5, 0.5))
>>> [str(w) for w in s]
['1']
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from shapely.geometry import LineString

from beamfilter.caching import cached_on
from beamfilter.environment import Point2
from beamfilter.errors import InconsistentWordError, NoLoopError
from beamfilter.filters.tables import encode_word
from beamfilter.topology.basis import HomotopyBasis, crossing_word
from beamfilter.topology.freegroup import FreeWord
from beamfilter.topology.homotopy_set import HomotopySet, PathContext
from beamfilter.topology.walks import WalkLayers

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = [
    "closing_path",
    "determined_walks",
    "edge_words",
    "enclosed_generators",
    "forward_regions",
    "general_classes",
    "general_classes_by_regions",
    "general_walks",
    "region_walks",
    "split_generators",
]

def edge_words(graph: RegionGraph, basis: HomotopyBasis | None = None) -> tuple[FreeWord, ...]:
    """The crossing word of every edge's sample path with the imaginary rays, per edge of ``G``.

    Cached per graph (and basis). The two edges over one interval get inverse words, since their
    sample paths are the same polyline run both ways.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
    >>> words = edge_words(g)
    >>> [str(w) for w in words]
    ['o1', 'o1^-1', 'o2', 'o2^-1', 'o3', 'o3^-1']
    >>> all(words[2 * k + 1] == words[2 * k].inverse() for k in range(len(words) // 2))
    True
    """
    b = basis if basis is not None else HomotopyBasis.of(graph)
    return cached_on(graph, _edge_words, b)


def _edge_words(graph: RegionGraph, basis: HomotopyBasis) -> tuple[FreeWord, ...]:
    from beamfilter.graph.sample_paths import edge_paths

    return tuple(crossing_word(basis, path) for path in edge_paths(graph))


def _steps_by_code(graph: RegionGraph) -> dict[int, list[tuple[int, int, int]]]:
    out: dict[int, list[tuple[int, int, int]]] = {}
    code = graph.code
    for k, e in enumerate(graph.edges):
        out.setdefault(code[e.observation], []).append((e.source, e.target, k))
    return out


def _forward(graph: RegionGraph, codes: np.ndarray, starts: Iterable[int]) -> list[set[int]]:
    """Forward sets of regions; raises :class:`InconsistentWordError` where they empty."""
    by_code = _steps_by_code(graph)
    here = set(starts)
    layers = [here]
    ids = graph.region_ids
    for i, c in enumerate(codes.tolist()):
        nxt = {v for u, v, _ in by_code.get(c, ()) if u in here}
        if not nxt:
            raise InconsistentWordError(i, str(graph.alphabet[c]),
                                        "{" + ", ".join(ids[r] for r in sorted(here)) + "}")
        layers.append(nxt)
        here = nxt
    return layers


def forward_regions(graph: RegionGraph, codes: np.ndarray, start: int,
                    end: int) -> list[set[int]]:
    """The forward sets of regions from ``start``, checked to reach ``end`` at the last step.

    Raises
    ------
    InconsistentWordError
        At the first observation after which no region is possible.
    NoLoopError
        If ``end`` is not among the regions possible after the whole word.
    """
    forward = _forward(graph, codes, [start])
    if end not in forward[-1]:
        ids = graph.region_ids
        raise NoLoopError(len(codes), ids[end], [ids[r] for r in sorted(forward[-1])])
    return forward


def _candidate_steps(graph: RegionGraph, codes: np.ndarray,
                     forward: list[set[int]]) -> list[list[tuple[int, int, int]]]:
    by_code = _steps_by_code(graph)
    return [[s for s in by_code.get(c, ()) if s[0] in forward[i]]
            for i, c in enumerate(codes.tolist())]


def _path_word(basis: HomotopyBasis, path: Sequence[Point2]) -> FreeWord:
    return crossing_word(basis, path) if len(path) >= 2 else FreeWord.identity()


def closing_path(graph: RegionGraph, start: Point2, end: Point2) -> tuple[Point2, ...]:
    """The fixed path from the end point back to the start point that closes an open path.

    The straight segment ``end → start`` when it stays in the free space, otherwise the
    sample-path polyline of a shortest walk of ``G`` from ``end``'s region to ``start``'s (see the
    module docstring). ``()`` when the two points are equal.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
    >>> closing_path(g, (0.5, 0.5), (1.5, 0.5))
    ((1.5, 0.5), (0.5, 0.5))
    """
    s = (float(start[0]), float(start[1]))
    t = (float(end[0]), float(end[1]))
    if s == t:
        return ()
    d = graph.decomposition
    if d.environment.free_space.covers(LineString([t, s])):
        return (t, s)
    from beamfilter.graph.sample_paths import walk_path

    src, dst = d.locate(*t).index, d.locate(*s).index
    edges = _shortest_walk(graph, src, dst)
    return tuple(walk_path(graph, edges, t, s))


def _shortest_walk(graph: RegionGraph, src: int, dst: int) -> list[int]:
    """Edge indices of a walk of ``G`` with fewest edges from ``src`` to ``dst`` (BFS)."""
    if src == dst:
        return []
    back: dict[int, tuple[int, int]] = {src: (-1, -1)}
    queue = deque([src])
    out_edges: dict[int, list[tuple[int, int]]] = {}
    for k, e in enumerate(graph.edges):
        out_edges.setdefault(e.source, []).append((k, e.target))
    while queue:
        u = queue.popleft()
        for k, v in out_edges.get(u, ()):
            if v not in back:
                back[v] = (u, k)
                if v == dst:
                    path = []
                    while v != src:
                        u2, k2 = back[v]
                        path.append(k2)
                        v = u2
                    return path[::-1]
                queue.append(v)
    # X is connected and every region borders a beam or is the only region, so this is reached
    # only for a disconnected graph, which a valid environment never gives.
    raise InconsistentWordError(0, None, f"region {graph.region_ids[dst]} cannot be reached "
                                f"from {graph.region_ids[src]}")


def enclosed_generators(graph: RegionGraph, regions: Iterable[int]) -> tuple[str, ...]:
    """The obstacles enclosed by any of ``regions``, in basis (file) order."""
    d = graph.decomposition
    enclosed = {o for r in regions for o in d.regions[r].encloses}
    return tuple(o.id for o in d.environment.obstacles if o.id in enclosed)


def general_walks(graph: RegionGraph, word: Any, basepoint: Point2, *,
                  end: Point2 | None = None,
                  basis: HomotopyBasis | None = None) -> tuple[WalkLayers, PathContext]:
    """The layered graph ``H`` of a loop (or open path) at ``basepoint``, with edge words.

    Parameters
    ----------
    graph
        The region graph.
    word
        The sensor word (text, observations, tokens or codes).
    basepoint
        ``x_0``, where the path starts (and, for a loop, ends).
    end
        ``x_1`` for an open path; closed as described in the module docstring.
    basis
        The basis (default: the environment's).

    Returns
    -------
    (WalkLayers, PathContext)

    Raises
    ------
    InconsistentWordError
        If the word cannot be produced from the basepoint's region (with the first impossible
        index), or (:class:`NoLoopError`) no such path ends in the end point's region.
    LocationError
        If a point is on a beam, in an obstacle or outside ``W``.
    """
    from beamfilter.geometry.region_paths import sample_connector

    b = basis if basis is not None else HomotopyBasis.of(graph)
    d = graph.decomposition
    x0 = (float(basepoint[0]), float(basepoint[1]))
    x1 = x0 if end is None else (float(end[0]), float(end[1]))
    r0 = d.locate(*x0).index
    r1 = d.locate(*x1).index
    codes = encode_word(graph, word)
    forward = forward_regions(graph, codes, r0, r1)
    closing = closing_path(graph, x0, x1)
    enter = _path_word(b, sample_connector(d, r0, x0))
    leave = _path_word(b, [*sample_connector(d, r1, x1, leaving=True), *closing[1:]])
    walks = WalkLayers.build(b.generators, edge_words(graph, b),
                             _candidate_steps(graph, codes, forward), {r0: enter}, {r1: leave})
    return walks, PathContext(graph=graph, basis=b, start=x0, end=x1, closing=closing)


def general_classes(graph: RegionGraph, word: Any, basepoint: Point2, *,
                    end: Point2 | None = None,
                    basis: HomotopyBasis | None = None) -> HomotopySet:
    """The classes of the sample-path loops of all walks producing ``word`` (Sec. 5.3).

    Exactly the possible classes when no region the walks visit encloses an obstacle; see the
    module docstring otherwise.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
    >>> # crossing beam a (up from o1's anchor) westwards, between two points west of it
    >>> [str(w) for w in general_classes(g, "a", (0.5, 0.5), end=(1.5, 0.5))]
    ['o1']
    """
    walks, ctx = general_walks(graph, word, basepoint, end=end, basis=basis)
    return HomotopySet.build(walks, ctx)


def split_generators(graph: RegionGraph,
                     walks: WalkLayers) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The generators the word determines and the others, each in basis order.

    Undetermined are the obstacles enclosed by a region some walk visits: a body there may have
    circled them unseen (see the module docstring).

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("insufficient").graph
    >>> walks, _ = general_walks(g, "", (7, 4))     # in the region around o2
    >>> split_generators(g, walks)
    (('o1',), ('o2',))
    """
    undetermined = enclosed_generators(graph, walks.visited_regions())
    return tuple(g for g in walks.generators if g not in undetermined), undetermined


def determined_walks(graph: RegionGraph, walks: WalkLayers) -> tuple[WalkLayers, tuple[str, ...]]:
    """``walks`` with the generators of obstacles enclosed by visited regions deleted.

    Returns
    -------
    (WalkLayers, tuple of str)
        The projected walks, whose set of classes is exact, and the deleted (undetermined)
        generators.
    """
    keep, undetermined = split_generators(graph, walks)
    if not undetermined:
        return walks, ()
    return walks.project(keep), undetermined


def region_walks(graph: RegionGraph, word: Any, *,
                 starts: Iterable[int | str] | None = None,
                 basis: HomotopyBasis | None = None,
                 ) -> dict[tuple[int, int], tuple[WalkLayers, PathContext]]:
    """Per (start region, end region): the walks of a path whose end points are unknown.

    Each group's paths run from the start region's sample point to the end region's and are
    closed by :func:`closing_path` between those sample points, so classes within one group are
    comparable (the paper's last remark of Sec. 5.3).

    Raises
    ------
    InconsistentWordError
        If no start region can produce the word.
    """
    b = basis if basis is not None else HomotopyBasis.of(graph)
    d = graph.decomposition
    codes = encode_word(graph, word)
    if starts is None:
        first = list(range(graph.n_regions))
    else:
        first = [d.index_of(r) if isinstance(r, str) else int(r) for r in starts]
    _forward(graph, codes, first)  # raises for an impossible word
    words = edge_words(graph, b)
    out: dict[tuple[int, int], tuple[WalkLayers, PathContext]] = {}
    for s in first:
        try:
            forward = _forward(graph, codes, [s])
        except InconsistentWordError:
            continue
        steps = _candidate_steps(graph, codes, forward)
        xs = d.regions[s].sample
        for t in sorted(forward[-1]):
            xt = d.regions[t].sample
            closing = closing_path(graph, xs, xt)
            walks = WalkLayers.build(b.generators, words, steps, {s: FreeWord.identity()},
                                     {t: _path_word(b, closing)})
            out[(s, t)] = (walks, PathContext(graph=graph, basis=b, start=xs, end=xt,
                                                   closing=closing))
    return out


def general_classes_by_regions(graph: RegionGraph, word: Any, *,
                               starts: Iterable[int | str] | None = None,
                               basis: HomotopyBasis | None = None,
                               ) -> dict[tuple[str, str], HomotopySet]:
    """The classes grouped by (start region id, end region id), for unknown end points.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig1").graph
    >>> groups = general_classes_by_regions(g, "b")
    >>> all(s.count() >= 1 for s in groups.values())
    True
    """
    ids = graph.region_ids
    return {(ids[s], ids[t]): HomotopySet.build(walks, ctx)
            for (s, t), (walks, ctx) in region_walks(graph, word, starts=starts,
                                                     basis=basis).items()}

