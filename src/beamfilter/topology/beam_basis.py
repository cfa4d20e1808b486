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
>>> import beamfilter as bf
>>> from beamfilter.words import Alphabet, parse_word
>>> from beamfilter.topology.basis import HomotopyBasis
>>> from beamfilter.topology.beam_collections import is_perfect
>>> from beamfilter.topology.beam_winding import winding_counters
>>> plan = bf.examples.plan("perfect")
>>> env, g = plan.environment, plan.graph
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

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

from beamfilter.caching import cached_on
from beamfilter.environment import Point2
from beamfilter.errors import MethodError, NoLoopError, NotALoopError
from beamfilter.filters.tables import encode_word
from beamfilter.geometry.region_paths import sample_connector
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.graph.sample_paths import walk_path
from beamfilter.observation import Observation
from beamfilter.topology.basis import HomotopyBasis, crossing_word
from beamfilter.topology.beam_collections import (
    ddd_problem,
    end_contacts,
    intervals_by_label,
    perfect_problem,
)
from beamfilter.topology.freegroup import FreeWord
from beamfilter.topology.general import edge_words, forward_regions

__all__ = [
    "Forest",
    "beam_loop_paths",
    "beam_loop_words",
    "edge_words",
    "forest_class",
    "perfect_class",
    "sufficient_forest",
]


# --------------------------------------------------------------------------------------------
# The forest


@dataclass(frozen=True, kw_only=True)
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
    edges
        ``(source, target, interval)`` of every edge of ``G``, to walk the tree back up.
    """

    root: int
    tree_edges: tuple[int, ...]
    tree: tuple[str, ...]
    beams: tuple[str, ...]
    dangling: tuple[str, ...]
    edges: tuple[tuple[int, int, str], ...] = field(default=(), repr=False, compare=False)

    def path_to(self, region: int) -> list[int]:
        """Edge indices of the tree path from the root to ``region``."""
        out: list[int] = []
        u = region
        while u != self.root:
            k = self.tree_edges[u]
            out.append(k)
            u = self.edges[k][0]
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
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("sufficient_tree").graph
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
        if end_contacts(env, b.p) and end_contacts(env, b.q):
            beams.append(b.label)
        else:
            dangling.append(b.label)
    edges = tuple((e.source, e.target, e.interval) for e in graph.edges)
    return Forest(root=root, tree_edges=tuple(parent_edge), tree=tree, beams=tuple(beams),
                  dangling=tuple(dangling), edges=edges)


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
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("perfect").graph
    >>> loops = beam_loop_paths(g)
    >>> sorted(loops), loops["a"][0] == loops["a"][-1] == g.decomposition.regions[0].sample
    (['a', 'b', 'c'], True)
    """
    if forest is None:
        forest = sufficient_forest(graph)
    index = _edge_index(graph)
    by_label = intervals_by_label(graph)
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


def _tables(graph: RegionGraph, basis: HomotopyBasis, forest: Forest) -> _Tables:
    return cached_on(graph, _build_tables, basis, forest)


def _build_tables(graph: RegionGraph, basis: HomotopyBasis, forest: Forest) -> _Tables:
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
    return _Tables(loops, tuple(to_region), images)


def beam_loop_words(graph: RegionGraph, basis: HomotopyBasis,
                    forest: Forest | None = None) -> dict[str, FreeWord]:
    """The standard-basis word (docs/homotopy-basis.md) of each forest beam's loop: the letter
    conversion.

    ``substitute(beam_word, beam_loop_words(...))`` maps a word in the beam basis (forest labels
    as generators) to the basis of docs/homotopy-basis.md; labels outside the forest go to the
    identity.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.topology.basis import HomotopyBasis
    >>> plan = bf.examples.plan("perfect")
    >>> env, g = plan.environment, plan.graph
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
    >>> import beamfilter as bf
    >>> from beamfilter.words import Alphabet, parse_word
    >>> from beamfilter.topology.basis import HomotopyBasis
    >>> plan = bf.examples.plan("perfect")
    >>> env, g = plan.environment, plan.graph
    >>> word = parse_word("a a c'", Alphabet.of(env))
    >>> print(perfect_class(g, word, HomotopyBasis.of(env)))
    o1 o1 o3^-1
    """
    problem = perfect_problem(graph)
    if problem is not None:
        raise MethodError("perfect", f"not a perfect collection: {problem}")
    return forest_class(graph, word, _forest(graph), basis, basepoint, end)
