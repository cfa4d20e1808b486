"""The paper's first two methods (Props. 5.1–5.3, Sec. 6.1–6.2), in the basis of
docs/homotopy-basis.md.

Both apply to *sufficient DDD* collections: every beam directed, every label on exactly one beam,
no beam crossing or ending on another (so each beam is a single interval and each observation
names one crossing), and no region enclosing an obstacle. A *perfect* collection (Prop. 5.1) is the
special case of one beam per obstacle, each joining its obstacle to the outer wall (or running to
infinity), which leaves a single region.

The beam basis (Prop. 5.3). Delete a spanning tree of ``G`` (one beam per region but one, found
by breadth-first search from the root region ``r1``): the remaining beams leave one simply
connected region. Of those, the beams with a free end are not needed either (their loops are
trivial); the rest is the paper's minimally sufficient collection, the :class:`Forest`, whose
beams form trees, each attached to the wall by one outer beam. Each forest beam ``b`` has a loop:
from the root's sample point along the tree's sample paths to the region on ``b``'s right, across
``b`` (positively), and back along the tree from the region on its left. That loop crosses no other
forest beam, and its class in the docs/homotopy-basis.md basis, computed from geometry with the
rays, is the image of the generator ``b``. A sensor word maps to the product of the images of its
forest letters, the other letters deleted.

The basepoint. For a loop from ``x_0`` the answer is exactly the class of the body's path
(:func:`beamfilter.topology.basis.true_class` of it), not a conjugate: the image product is
conjugated by the class of the fixed path from ``x_0`` to the root's sample point (inside ``x_0``'s
region to its sample point, then back along the tree). Without a basepoint, ``x_0`` is the root
region's sample point. For an open path from ``x_0`` to ``x_1`` (``end``), the answer is the class
of the path closed by the straight segment from ``x_1`` back to ``x_0`` (docs/homotopy-basis.md).

Winding numbers (Sec. 6.1–6.2) need no group arithmetic: one integer counter per beam (the
number of positive minus negative crossings), then each forest beam's count is added to the
winding number of every obstacle its loop encloses, with the loop's orientation as sign. For a
perfect collection every loop encloses exactly one obstacle, so the counters are the winding
numbers, up to each beam's orientation.

Examples
--------
>>> from beamfilter.io.geojson import load_environment
>>> from beamfilter.geometry.decomposition import decompose
>>> from beamfilter.graph.region_graph import region_graph
>>> from beamfilter.words import Alphabet, parse_word
>>> from beamfilter.topology.basis import HomotopyBasis
>>> env = load_environment("examples/perfect.geojson")
>>> g = region_graph(decompose(env))
>>> is_perfect(g)
True
>>> basis = HomotopyBasis.of(env)
>>> {label: str(w) for label, w in beam_loop_words(g, basis).items()}
{'a': 'o1', 'b': 'o2', 'c': 'o3'}
>>> word = parse_word("a b a' b'", Alphabet.of(env))
>>> print(perfect_class(g, word, basis))
o1 o2 o1^-1 o2^-1
>>> winding_counters(g, word)
{'o1': 0, 'o2': 0, 'o3': 0}
"""

from __future__ import annotations

import weakref
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from shapely.geometry import Point

from beamfilter.environment import Environment, Point2
from beamfilter.errors import MethodError, NoLoopError, NotALoopError, UnknownNameError
from beamfilter.filters.region_filter import encode_word
from beamfilter.geometry.decomposition import Decomposition, Interval, decompose
from beamfilter.geometry.sample_paths import sample_connector, walk_path
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.observation import Observation
from beamfilter.topology.basis import HomotopyBasis, crossing_word, winding_around
from beamfilter.topology.freegroup import FreeWord
from beamfilter.topology.general import edge_words, forward_regions

__all__ = [
    "Forest",
    "WindingCounter",
    "beam_counts",
    "beam_loop_paths",
    "beam_loop_words",
    "ddd_problem",
    "edge_words",
    "forest_class",
    "is_perfect",
    "is_sufficient_ddd",
    "perfect_class",
    "perfect_problem",
    "sufficient_forest",
    "winding_counters",
    "winding_table",
]


# --------------------------------------------------------------------------------------------
# Which collections the methods apply to


def _graph_of(source: Environment | Decomposition | RegionGraph) -> RegionGraph:
    if isinstance(source, RegionGraph):
        return source
    if isinstance(source, Decomposition):
        return region_graph(source)
    if isinstance(source, Environment):
        return region_graph(decompose(source))
    raise TypeError(f"expected an Environment, Decomposition or RegionGraph, not {source!r}")


def _intervals_by_label(g: RegionGraph) -> dict[str, list[Interval]]:
    out: dict[str, list[Interval]] = {}
    for iv in g.decomposition.intervals:
        out.setdefault(iv.label, []).append(iv)
    return out


def ddd_problem(source: Environment | Decomposition | RegionGraph) -> str | None:
    """Why the beams are not a sufficient DDD collection, or ``None`` when they are.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> ddd_problem(load_environment("examples/fig7.geojson"))
    "beam 'b' is undirected"
    >>> print(ddd_problem(load_environment("examples/sufficient_tree.geojson")))
    None
    """
    g = _graph_of(source)
    problem = _beams_problem(g)
    if problem is not None:
        return problem
    for r in g.decomposition.regions:
        if r.encloses:
            return (f"region {r.id} encloses obstacle(s) {', '.join(r.encloses)}, so the "
                    "collection is not sufficient")
    return None


def _beams_problem(g: RegionGraph) -> str | None:
    """Why the beams are not disjoint, distinguishable and directed, or ``None``."""
    env = g.decomposition.environment
    by_label = _intervals_by_label(g)
    for b in env.beams:
        if not b.directed:
            return f"beam {b.id!r} is undirected"
    seen: dict[str, str] = {}
    for b in env.beams:
        if b.label in seen:
            return f"beams {seen[b.label]!r} and {b.id!r} share the label {b.label!r}"
        seen[b.label] = b.id
    for b in env.beams:
        pieces = by_label.get(b.label, [])
        if len(pieces) != 1:
            return (f"beam {b.id!r} is cut into {len(pieces)} intervals by other beams "
                    "(the beams are not disjoint)")
    return None


def is_sufficient_ddd(source: Environment | Decomposition | RegionGraph) -> bool:
    """Whether the beams are a sufficient collection of DDD beams (Props. 5.2–5.3 apply).

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> is_sufficient_ddd(load_environment("examples/sufficient_tree.geojson"))
    True
    >>> is_sufficient_ddd(load_environment("examples/insufficient.geojson"))
    False
    """
    return ddd_problem(source) is None


def _end_contacts(env: Environment, point: Point2) -> list[str]:
    """What a beam end touches: obstacle ids and ``"wall"`` (the virtual one when unbounded)."""
    pt = Point(point)
    tol = 4 * env.tolerance
    out = [o.id for o in env.obstacles if o.shape.exterior.distance(pt) <= tol]
    if env.wall.exterior.distance(pt) <= tol:
        out.append("wall")
    return out


def perfect_problem(source: Environment | Decomposition | RegionGraph) -> str | None:
    """Why the beams are not a perfect collection (Prop. 5.1), or ``None`` when they are.

    Perfect: DDD beams, exactly one per obstacle, each joining its obstacle to the outer wall (or
    a ray to infinity).

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> print(perfect_problem(load_environment("examples/perfect.geojson")))
    None
    >>> perfect_problem(load_environment("examples/sufficient_tree.geojson"))
    "beam 'b' joins o1 and o2, not an obstacle and the wall"
    """
    g = _graph_of(source)
    problem = _beams_problem(g)
    if problem is not None:
        return problem
    env = g.decomposition.environment
    owner: dict[str, str] = {}
    for b in env.beams:
        ends = [_end_contacts(env, b.p), _end_contacts(env, b.q)]
        kinds = sorted(("wall" in e, tuple(x for x in e if x != "wall")) for e in ends)
        if not (len(kinds[0][1]) == 1 and not kinds[0][0] and kinds[1] == (True, ())):
            what = " and ".join(" ".join(e) if e else "nothing" for e in ends)
            return f"beam {b.id!r} joins {what}, not an obstacle and the wall"
        oid = kinds[0][1][0]
        if oid in owner:
            return f"obstacle {oid!r} has two beams, {owner[oid]!r} and {b.id!r}"
        owner[oid] = b.id
    for o in env.obstacles:
        if o.id not in owner:
            return f"obstacle {o.id!r} has no beam to the wall"
    if len(g.decomposition.regions) != 1:  # pragma: no cover - implied by the checks above
        return f"the beams leave {len(g.decomposition.regions)} regions, not one"
    return ddd_problem(g)  # sufficiency, implied too


def is_perfect(source: Environment | Decomposition | RegionGraph) -> bool:
    """Whether the beams are a perfect collection (Prop. 5.1).

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> is_perfect(load_environment("examples/perfect.geojson"))
    True
    >>> is_perfect(load_environment("examples/sufficient_tree.geojson"))
    False
    """
    return perfect_problem(source) is None


# --------------------------------------------------------------------------------------------
# The forest


@dataclass(frozen=True)
class Forest:
    """A minimally sufficient collection of beams (Prop. 5.3) and the spanning tree deleted.

    Attributes
    ----------
    root
        Index of the root region; its sample point is the base of every beam loop.
    tree_edges
        Per region, the index into ``graph.edges`` of the tree edge from its parent (``-1`` for
        the root): the spanning tree of ``G`` whose beams are deleted from words.
    tree
        Labels of the tree's beams.
    beams
        Labels of the forest beams, in file order: the letters kept, each mapped to its loop.
    dangling
        Labels outside the tree with a free end: deleted too, since their loops are trivial.
    """

    root: int
    tree_edges: tuple[int, ...]
    tree: tuple[str, ...]
    beams: tuple[str, ...]
    dangling: tuple[str, ...]
    _edges: tuple[tuple[int, int, str], ...] = field(default=(), repr=False, compare=False)

    def path_to(self, region: int) -> list[int]:
        """Edge indices of the tree path from the root to ``region``."""
        out: list[int] = []
        u = region
        while u != self.root:
            k = self.tree_edges[u]
            out.append(k)
            u = self._edges[k][0]
        return out[::-1]


def sufficient_forest(graph: RegionGraph) -> Forest:
    """The minimally sufficient forest of a sufficient DDD collection (Props. 5.2–5.3).

    The spanning tree is a breadth-first search of ``G`` from ``r1``, following edges in the
    order of ``graph.edges``, so the forest is a deterministic function of the environment.

    Raises
    ------
    MethodError
        If the beams are not a sufficient DDD collection.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/sufficient_tree.geojson")))
    >>> f = sufficient_forest(g)
    >>> f.tree, f.beams, f.dangling
    (('a', 'f', 'g'), ('b', 'c', 'd', 'e'), ())
    """
    problem = ddd_problem(graph)
    if problem is not None:
        raise MethodError("forest", f"not a sufficient DDD collection: {problem}")
    return _forest(graph)


def _forest(graph: RegionGraph) -> Forest:
    n = graph.n_regions
    parent_edge = [-1] * n
    seen = [False] * n
    root = 0
    seen[root] = True
    queue = deque([root])
    out_edges: dict[int, list[int]] = {}
    for k, e in enumerate(graph.edges):
        out_edges.setdefault(e.source, []).append(k)
    tree_labels: set[str] = set()
    while queue:
        u = queue.popleft()
        for k in out_edges.get(u, []):
            v = graph.edges[k].target
            if not seen[v]:
                seen[v] = True
                parent_edge[v] = k
                tree_labels.add(graph.edges[k].observation.label)
                queue.append(v)
    env = graph.decomposition.environment
    tree = tuple(b.label for b in env.beams if b.label in tree_labels)
    beams, dangling = [], []
    for b in env.beams:
        if b.label in tree_labels:
            continue
        if _end_contacts(env, b.p) and _end_contacts(env, b.q):
            beams.append(b.label)
        else:
            dangling.append(b.label)
    edges = tuple((e.source, e.target, e.interval) for e in graph.edges)
    return Forest(root, tuple(parent_edge), tree, tuple(beams), tuple(dangling), edges)


# --------------------------------------------------------------------------------------------
# Loops and their words


def _edge_index(graph: RegionGraph) -> dict[tuple[str, bool], int]:
    return {(e.interval, e.forward): k for k, e in enumerate(graph.edges)}


def beam_loop_paths(graph: RegionGraph,
                    forest: Forest | None = None) -> dict[str, tuple[Point2, ...]]:
    """The loop of each forest beam, as a polyline from and to the root's sample point.

    It runs along the tree's sample paths to the region on the beam's right, crosses the beam
    positively, and returns along the tree: it crosses no other forest beam (the paper's Fig. 17).

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/perfect.geojson")))
    >>> loops = beam_loop_paths(g)
    >>> sorted(loops), loops["a"][0] == loops["a"][-1] == g.decomposition.regions[0].sample
    (['a', 'b', 'c'], True)
    """
    if forest is None:
        forest = sufficient_forest(graph)
    index = _edge_index(graph)
    by_label = _intervals_by_label(graph)
    out = {}
    for label in forest.beams:
        iv = by_label[label][0]
        there = forest.path_to(iv.right)
        back = [index[(graph.edges[k].interval, not graph.edges[k].forward)]
                for k in reversed(forest.path_to(iv.left))]
        out[label] = walk_path(graph, [*there, index[(iv.id, True)], *back])
    return out


@dataclass(frozen=True, eq=False)
class _Tables:
    """Everything forest_class needs for one (graph, basis, forest), computed once."""

    loops: dict[str, FreeWord]
    to_region: tuple[FreeWord, ...]  # P(u): class of the tree path root sample -> u sample
    images: dict[int, FreeWord]  # observation code -> image (forest letters only)


_TABLES: weakref.WeakKeyDictionary[RegionGraph, dict[Any, _Tables]] = weakref.WeakKeyDictionary()


def _tables(graph: RegionGraph, basis: HomotopyBasis, forest: Forest) -> _Tables:
    per_graph = _TABLES.setdefault(graph, {})
    key = (basis, forest)
    got = per_graph.get(key)
    if got is not None:
        return got
    loops = {label: crossing_word(basis, path)
             for label, path in beam_loop_paths(graph, forest).items()}
    to_region = []
    for u in range(graph.n_regions):
        path = walk_path(graph, forest.path_to(u))
        to_region.append(crossing_word(basis, path) if path else FreeWord.identity())
    images = {}
    for obs, code in graph.code.items():
        if obs.label in loops:
            images[code] = loops[obs.label].inverse() if obs.negative else loops[obs.label]
    got = _Tables(loops, tuple(to_region), images)
    per_graph[key] = got
    return got


def beam_loop_words(graph: RegionGraph, basis: HomotopyBasis,
                    forest: Forest | None = None) -> dict[str, FreeWord]:
    """The standard-basis word (docs/homotopy-basis.md) of each forest beam's loop: the letter
    conversion.

    ``substitute(beam_word, beam_loop_words(...))`` maps a word in the beam basis (forest labels
    as generators) to the basis of docs/homotopy-basis.md; labels outside the forest go to the
    identity.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.topology.basis import HomotopyBasis
    >>> env = load_environment("examples/perfect.geojson")
    >>> g = region_graph(decompose(env))
    >>> {k: str(v) for k, v in beam_loop_words(g, HomotopyBasis.of(env)).items()}
    {'a': 'o1', 'b': 'o2', 'c': 'o3'}
    """
    if forest is None:
        forest = sufficient_forest(graph)
    return dict(_tables(graph, basis, forest).loops)


# --------------------------------------------------------------------------------------------
# Classes


def forest_class(graph: RegionGraph, word: Sequence[Observation], forest: Forest,
                 basis: HomotopyBasis, basepoint: Point2 | None = None,
                 end: Point2 | None = None) -> FreeWord:
    """The homotopy class of the path that produced ``word`` (Prop. 5.3), in the
    docs/homotopy-basis.md basis.

    Letters outside the forest are deleted, each forest letter is replaced by its loop's word
    (inverted for a negative crossing), and the product is conjugated to the basepoint, so the
    result is exactly the class of the body's loop from ``basepoint`` (module docstring).

    Parameters
    ----------
    graph
        The region graph of a sufficient DDD collection.
    word
        The sensor word.
    forest
        From :func:`sufficient_forest`.
    basis
        The docs/homotopy-basis.md basis to answer in.
    basepoint
        Where the path starts (and ends, for a loop); default the root region's sample point.
    end
        Where an open path ends; it is closed by the straight segment back to ``basepoint``.

    Raises
    ------
    beamfilter.errors.InconsistentWordError
        If no path from ``basepoint`` produces the word.
    NotALoopError
        If the word's walk ends in another region than ``basepoint``'s and ``end`` is not given.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment, Obstacle
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.observation import Observation
    >>> from beamfilter.topology.basis import HomotopyBasis
    >>> env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
    ...     obstacles=(Obstacle("o1", ((2, 4), (4, 4), (4, 6), (2, 6))),
    ...                Obstacle("o2", ((6, 4), (8, 4), (8, 6), (6, 6)))),
    ...     beams=(Beam("a", (3, 6), (3, 10), label="a", directed=True),
    ...            Beam("b", (4, 5), (6, 5), label="b", directed=True),
    ...            Beam("c", (7, 4), (7, 0), label="c", directed=True)))
    >>> g = region_graph(decompose(env))
    >>> f = sufficient_forest(g)
    >>> f.tree, f.beams
    (('a',), ('b', 'c'))
    >>> basis = HomotopyBasis.of(env)
    >>> a, b, c = Observation("a"), Observation("b"), Observation("c")
    >>> print(forest_class(g, (a, b), f, basis, basepoint=(5, 8)))   # around o1
    o1
    >>> print(forest_class(g, (a, b, a, c), f, basis, basepoint=(5, 8)))  # then around both
    o1 o1 o2
    """
    d = graph.decomposition
    tables = _tables(graph, basis, forest)
    codes = encode_word(graph, word)
    if basepoint is None:
        x0 = d.regions[forest.root].sample
        r0 = forest.root
    else:
        x0 = (float(basepoint[0]), float(basepoint[1]))
        r0 = d.locate(*x0).index
    x1 = x0 if end is None else (float(end[0]), float(end[1]))
    rk = r0 if end is None else d.locate(*x1).index
    try:
        forward_regions(graph, codes, r0, rk)
    except NoLoopError as exc:  # G is deterministic here: the walk ends in one other region
        if end is None:
            raise NotALoopError(graph.region_ids[r0], exc.last_state) from None
        raise NotALoopError(graph.region_ids[r0], exc.last_state, end_point=x1,
                            end_region=graph.region_ids[rk]) from None
    head = crossing_word(basis, sample_connector(d, r0, x0)) * tables.to_region[r0].inverse()
    tail = (tables.to_region[rk] * crossing_word(basis, sample_connector(d, rk, x1, leaving=True))
            * crossing_word(basis, [x1, x0]))
    images = tables.images
    middle = [images[c] for c in codes.tolist() if c in images]
    return FreeWord.product([head, *middle, tail])


def perfect_class(graph: RegionGraph, word: Sequence[Observation], basis: HomotopyBasis,
                  basepoint: Point2 | None = None, end: Point2 | None = None) -> FreeWord:
    """The class of a loop for a perfect collection (Prop. 5.1): rename letters, in
    docs/homotopy-basis.md basis.

    Each beam letter is replaced by the word of its loop around its obstacle (a conjugate of the
    obstacle's generator, inverted if the beam is oriented clockwise); ``basepoint`` and ``end``
    are as in :func:`forest_class`.

    Raises
    ------
    MethodError
        If the collection is not perfect.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.words import Alphabet, parse_word
    >>> from beamfilter.topology.basis import HomotopyBasis
    >>> env = load_environment("examples/perfect.geojson")
    >>> g = region_graph(decompose(env))
    >>> word = parse_word("a a c'", Alphabet.of(env))
    >>> print(perfect_class(g, word, HomotopyBasis.of(env)))
    o1 o1 o3^-1
    """
    problem = perfect_problem(graph)
    if problem is not None:
        raise MethodError("perfect", f"not a perfect collection: {problem}")
    return forest_class(graph, word, _forest(graph), basis, basepoint, end)


# --------------------------------------------------------------------------------------------
# Winding numbers


def winding_table(graph: RegionGraph,
                  forest: Forest | None = None) -> dict[str, dict[str, int]]:
    """For each forest beam, the winding number of its loop around every obstacle (Sec. 6.2).

    These are the obstacles the loop encloses, with sign ``+1`` when it goes round them
    counterclockwise. Computed by angle sums around the anchors, so no valid basis is needed.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> g = region_graph(decompose(load_environment("examples/sufficient_tree.geojson")))
    >>> table = winding_table(g)
    >>> {b: [o for o, n in row.items() if n] for b, row in table.items()}
    {'b': ['o1', 'o3'], 'c': ['o1', 'o2', 'o3'], 'd': ['o3'], 'e': ['o4']}
    """
    if forest is None:
        forest = sufficient_forest(graph)
    env = graph.decomposition.environment
    anchors = {o.id: o.anchor_point for o in env.obstacles}
    return {label: winding_around(anchors, path)
            for label, path in beam_loop_paths(graph, forest).items()}


def beam_counts(graph: RegionGraph, word: Sequence[Observation]) -> dict[str, int]:
    """One counter per beam label: positive minus negative crossings (Sec. 6.1), ``O(|word|)``.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.words import Alphabet, parse_word
    >>> env = load_environment("examples/perfect.geojson")
    >>> g = region_graph(decompose(env))
    >>> beam_counts(g, parse_word("a a b' a'", Alphabet.of(env)))
    {'a': 1, 'b': -1, 'c': 0}
    """
    codes = encode_word(graph, word).astype(np.int64)
    counts = np.bincount(codes, minlength=len(graph.alphabet))
    out = dict.fromkeys(graph.decomposition.environment.labels, 0)
    for obs, c in graph.code.items():
        out[obs.label] += int(counts[c]) * (-1 if obs.negative else 1)
    return out


def _matrix(graph: RegionGraph, table: dict[str, dict[str, int]]) -> np.ndarray:
    obstacles = [o.id for o in graph.decomposition.environment.obstacles]
    m = np.zeros((len(graph.alphabet), len(obstacles)), dtype=np.int64)
    for obs, c in graph.code.items():
        row = table.get(obs.label)
        if row is not None:
            m[c] = [(-row[o] if obs.negative else row[o]) for o in obstacles]
    return m


def winding_counters(graph: RegionGraph, word: Sequence[Observation],
                     forest: Forest | None = None) -> dict[str, int]:
    """Winding numbers of a loop around every obstacle, from per-beam counters (Sec. 6.1–6.2).

    The word is assumed to be a loop (the region filter checks consistency); the result does not
    depend on the basepoint. Time ``O(|word|)``: a count per observation code, then the forest
    correction of :func:`winding_table`.

    Raises
    ------
    MethodError
        If the collection is not sufficient DDD.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.words import Alphabet, parse_word
    >>> env = load_environment("examples/sufficient_tree.geojson")
    >>> g = region_graph(decompose(env))
    >>> winding_counters(g, parse_word("f e g'", Alphabet.of(env)))  # once around o4
    {'o1': 0, 'o2': 0, 'o3': 0, 'o4': 1}
    """
    counter = WindingCounter(graph, forest)
    counter.update_many(word)
    return counter.winding()


class WindingCounter:
    """The constant-time winding filter of Sec. 6.1–6.2: ``v_{k+1} = φ(v_k, y_{k+1})``.

    Keeps one integer per observation code; :meth:`winding` applies the forest correction.

    Examples
    --------
    >>> from beamfilter.io.geojson import load_environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.observation import Observation
    >>> g = region_graph(decompose(load_environment("examples/perfect.geojson")))
    >>> counter = WindingCounter(g)
    >>> for label in "abb":
    ...     counter.update(Observation(label))
    >>> counter.winding()
    {'o1': 1, 'o2': 2, 'o3': 0}
    """

    def __init__(self, graph: RegionGraph, forest: Forest | None = None) -> None:
        if forest is None:
            forest = sufficient_forest(graph)
        self.graph = graph
        self.forest = forest
        self._matrix = _matrix(graph, winding_table(graph, forest))
        self._code = graph.code
        self._counts = np.zeros(len(graph.alphabet), dtype=np.int64)
        self._obstacles = [o.id for o in graph.decomposition.environment.obstacles]

    def update(self, observation: Observation) -> None:
        """Count one observation (constant time)."""
        c = self._code.get(observation)
        if c is None:
            raise UnknownNameError("observation", str(observation),
                                   [str(o) for o in self.graph.alphabet])
        self._counts[c] += 1

    def update_many(self, word: Sequence[Observation]) -> None:
        """Count a whole word at once (vectorised)."""
        codes = encode_word(self.graph, word).astype(np.int64)
        self._counts += np.bincount(codes, minlength=len(self._counts))

    def winding(self) -> dict[str, int]:
        """The winding number around every obstacle of the loop counted so far."""
        v = self._counts @ self._matrix
        return {o: int(n) for o, n in zip(self._obstacles, v.tolist(), strict=True)}


