"""Sets of homotopy classes as minimal automata over the generators (docs/homotopy-basis.md, paper
Sec. 5.3).

The general method maps every walk of the layered graph ``H`` (the walks of ``G`` that spell the
sensor word) to the free-group word of its sample path. There can be exponentially many walks and
exponentially many distinct classes, so a :class:`HomotopySet` never lists either: it holds the
*reduced words* of all those classes as a minimal deterministic automaton, read left to right.

The module is a little over the house's ~500 lines: the construction below and the queries on
the automaton (count, enumerate, membership, a representative walk) share its private state
layout; the walk graph and the word DAG it starts from already have their own modules
(:mod:`beamfilter.topology.walks`, :mod:`beamfilter.topology.word_dag`).

Construction
------------
The input is a :class:`WalkLayers`: the alive states ``(layer, region)`` of ``H`` (those on some
walk from a start state to an end state), the edges between consecutive layers, a free-group word
per edge of ``G`` (the crossing word of its sample path), and a word for entering the walk at each
start region and for leaving it at each end region (basepoint connectors, closing segment).

Benois' theorem says that the reduced forms of a regular set of words are regular; the textbook
construction saturates an NFA with ε-moves over cancelling factors and determinises the product
with the "last letter" automaton. Here the NFA is a finite DAG, and that work can be done exactly
and much more cheaply one layer at a time, from the last layer back to the first:

- ``T_k(t)`` is the single reduced word leaving at end region ``t``;
- ``T_i(v)`` is the union over the edges ``e: v → v'`` of step ``i`` of ``red(w_e · T_{i+1}(v'))``.

Each ``T_i(v)`` is a node of one shared, hash-consed DAG in which every node is a distinct finite
set of reduced words (so a node is a state of the minimal DFA of its language, and equal sets are
equal nodes). Prepending a letter ``x`` to a set ``R`` of reduced words is where free cancellation
happens, and it costs ``O(alphabet)``, not ``O(|R|)``::

    red(x · R) = { x·r : r ∈ R, r does not start with x⁻¹ }  ∪  { r : x⁻¹·r ∈ R }

that is: the ``x⁻¹``-child of ``R``'s node, plus a new ``x``-edge to ``R``'s node without its
``x⁻¹``-child. (The two parts never share a first letter, because ``x⁻¹·r`` reduced means ``r``
does not start with ``x``.) Unions are memoised merges of nodes. The languages are minimised as
they are built, layer by layer, so the automaton never holds more states than the minimal DFAs
of the intermediate sets.

From the DAG: the exact count (paths to accepting nodes, a Python int), membership in
``O(len(word))``, shortlex enumeration (with a per-node bitmask of word lengths), uniform
sampling, and a representative walk per class (greedy descent through the stored ``T_i``).

Examples
--------
Two regions ``0`` and ``1`` joined by two edges observed alike; crossing by edge 0 reads nothing,
by edge 1 (the far side of an obstacle ``o``) reads ``o`` one way and ``o^-1`` back:

>>> from beamfilter.topology.freegroup import FreeWord
>>> from beamfilter.topology.walks import WalkLayers
>>> o, one = FreeWord.parse("o"), FreeWord.identity()
>>> walks = WalkLayers.build(
...     generators=("o",),
...     edge_words=(one, o, one, o.inverse()),          # 0→1 twice, then 1→0 twice
...     steps=[[(0, 1, 0), (0, 1, 1)], [(1, 0, 2), (1, 0, 3)]],
...     starts={0: one}, ends={0: one})
>>> s = HomotopySet.build(walks)
>>> s.count(), [str(w) for w in s.enumerate()]
(3, ['1', 'o', 'o^-1'])
>>> "o" in s, "o o" in s
(True, False)
>>> s.representative_walk("o^-1")
(0, 3)
"""

from __future__ import annotations

import random
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from beamfilter.environment import Point2
from beamfilter.errors import HomotopySetError
from beamfilter.topology.freegroup import FreeWord, as_free_word
from beamfilter.topology.walks import WalkLayers, check_word_generators
from beamfilter.topology.word_dag import EMPTY, WordDag

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph
    from beamfilter.topology.basis import HomotopyBasis

__all__ = ["HomotopySet", "PathContext"]

# --------------------------------------------------------------------------------------------
# The set


@dataclass(frozen=True, eq=False, kw_only=True)
class PathContext:
    """What a :class:`HomotopySet` needs to turn walks into polylines and polylines into classes.

    ``closing`` is the fixed polyline from the end point back to the basepoint (for an open
    path), or ``()`` for a loop.
    """

    graph: RegionGraph
    basis: HomotopyBasis
    start: Point2
    end: Point2
    closing: tuple[Point2, ...] = ()


class HomotopySet:
    """A finite set of homotopy classes (reduced words), held as a minimal automaton.

    Build one with :meth:`build` from a :class:`WalkLayers`, or with :meth:`of_words` from
    explicit classes. Membership accepts a :class:`~beamfilter.topology.freegroup.FreeWord`,
    its text form (``"o1 o2^-1"``, ``"1"``) or its JSON form (``["o1", "o2^-1"]``).

    Examples
    --------
    >>> s = HomotopySet.of_words(["o1 o2", "1", "o2^-1"], generators=("o1", "o2"))
    >>> len(s), [str(w) for w in s]
    (3, ['1', 'o2^-1', 'o1 o2'])
    >>> ["o1", "o2^-1"] in s, FreeWord.parse("o1 o2") in s
    (False, True)
    """

    def __init__(self, generators: Sequence[str], dag: WordDag, root: int,
                 walks: WalkLayers | None = None, nodes: Sequence[Mapping[int, int]] = (),
                 context: PathContext | None = None) -> None:
        self._generators = tuple(generators)
        self._index = {g: i for i, g in enumerate(self._generators)}
        self._dag = dag
        self._root = root
        self._walks = walks
        self._nodes = tuple(nodes)
        self._context = context
        self._counts: dict[int, int] | None = None
        self._lens: dict[int, int] | None = None

    # --- construction -------------------------------------------------------------------

    @classmethod
    def build(cls, walks: WalkLayers, context: PathContext | None = None) -> HomotopySet:
        """The set of reduced words of the walks of ``walks`` (see the module docstring).

        Parameters
        ----------
        walks
            The layered graph with words on its edges.
        context
            Optional geometry, for :meth:`representative_path` and :meth:`contains_path`.

        Returns
        -------
        HomotopySet
            Empty when ``walks`` has no walk.

        Examples
        --------
        >>> a = FreeWord.parse("a")
        >>> w = WalkLayers.build(("a",), (a, a.inverse()), [[(0, 0, 0), (0, 0, 1)]] * 3,
        ...                      {0: FreeWord.identity()}, {0: FreeWord.identity()})
        >>> sorted(str(x) for x in HomotopySet.build(w))
        ['a', 'a a a', 'a^-1', 'a^-1 a^-1 a^-1']
        """
        gens = walks.generators
        dag = WordDag()
        index = {g: i for i, g in enumerate(gens)}
        k = walks.length
        nodes: list[dict[int, int]] = [{} for _ in range(k + 1)]
        if walks.empty:
            return cls(gens, dag, EMPTY, walks, nodes, context)
        for r, w in walks.ends.items():
            nodes[k][r] = dag.word(_letters(w, index))
        edge_letters: dict[int, tuple[int, ...]] = {}
        for i in range(k - 1, -1, -1):
            here: dict[int, int] = {}
            cache: dict[tuple[int, int], int] = {}
            for u, v, e in walks.steps[i]:
                letters = edge_letters.get(e)
                if letters is None:
                    letters = edge_letters[e] = _letters(walks.edge_words[e], index)
                key = (e, nodes[i + 1][v])
                n = cache.get(key)
                if n is None:
                    n = cache[key] = dag.prepend_word(letters, key[1])
                here[u] = dag.union(here.get(u, EMPTY), n)
            nodes[i] = here
        root = EMPTY
        for r, w in walks.starts.items():
            root = dag.union(root, dag.prepend_word(_letters(w, index), nodes[0][r]))
        return cls(gens, dag, root, walks, nodes, context)

    @classmethod
    def of_words(cls, words: Iterable[FreeWord | str | Sequence[str]],
                 generators: Sequence[str], context: PathContext | None = None) -> HomotopySet:
        """The set of the given classes (text, JSON or :class:`FreeWord`).

        ``context`` optionally gives the geometry for :meth:`contains_path` (such a set has no
        walks, so no :meth:`representative_walk`).

        Raises
        ------
        HomotopySetError
            If a word uses a generator that is not in ``generators``.
        """
        gens = tuple(generators)
        index = {g: i for i, g in enumerate(gens)}
        dag = WordDag()
        root = EMPTY
        for item in words:
            w = as_free_word(item)
            check_word_generators(w, gens, f"class {w}")
            root = dag.union(root, dag.word(_letters(w, index)))
        return cls(gens, dag, root, context=context)

    # --- queries ------------------------------------------------------------------------

    @property
    def generators(self) -> tuple[str, ...]:
        """The generators in basis order (the shortlex letter order)."""
        return self._generators

    @property
    def walks(self) -> WalkLayers | None:
        """The layered graph the set was built from, if any."""
        return self._walks

    @property
    def states(self) -> int:
        """Number of states of the minimal automaton (accepting sink included, dead excluded)."""
        return len(self._dag.reachable(self._root)) if self._root != EMPTY else 0

    def _count_table(self) -> dict[int, int]:
        if self._counts is None:
            dag = self._dag
            counts: dict[int, int] = {EMPTY: 0}
            for n in dag.reachable(self._root):
                counts[n] = int(dag.final[n]) + sum(counts[c] for _, c in dag.kids[n])
            self._counts = counts
        return self._counts

    def _length_table(self) -> dict[int, int]:
        if self._lens is None:
            dag = self._dag
            lens: dict[int, int] = {EMPTY: 0}
            for n in dag.reachable(self._root):
                bits = int(dag.final[n])
                for _, c in dag.kids[n]:
                    bits |= lens[c] << 1
                lens[n] = bits
            self._lens = lens
        return self._lens

    def count(self) -> int:
        """The exact number of distinct classes (a Python int, however large)."""
        return self._count_table()[self._root]

    def __len__(self) -> int:
        return self.count()

    def __bool__(self) -> bool:
        return self._root != EMPTY

    def __contains__(self, item: object) -> bool:
        try:
            w = as_free_word(item)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return False
        if not w.generators <= set(self._index):
            return False
        return self._dag.contains(self._root, _letters(w, self._index))

    def contains_path(self, polyline: Sequence[Point2]) -> bool:
        """Whether the class of a path is in the set.

        The path must start at the basepoint; for an open path (end point given when the set
        was built) it must end at the end point, and it is closed with the set's fixed closing
        path. A closed polyline is read as it is.

        Raises
        ------
        HomotopySetError
            If the set was built without geometry, the path does not start at the basepoint, or
            it leaves the free space (the first segment that does is named).
        """
        return self.path_class(polyline) in self

    def path_class(self, polyline: Sequence[Point2]) -> FreeWord:
        """The class this set would give the path (see :meth:`contains_path`)."""
        from beamfilter.topology.basis import crossing_word

        ctx = self._need_context()
        pts = [(float(p[0]), float(p[1])) for p in polyline]
        if not pts:
            raise HomotopySetError("the path has no points")
        tol = _tolerance(ctx)
        if _far(pts[0], ctx.start, tol):
            raise HomotopySetError(f"the path starts at ({pts[0][0]:g}, {pts[0][1]:g}), not at "
                                   f"the basepoint ({ctx.start[0]:g}, {ctx.start[1]:g})")
        if _far(pts[-1], ctx.end, tol):
            raise HomotopySetError(f"the path ends at ({pts[-1][0]:g}, {pts[-1][1]:g}), not at "
                                   f"({ctx.end[0]:g}, {ctx.end[1]:g})")
        _check_in_free_space(ctx, pts)
        full = pts + list(ctx.closing[1:])
        word = crossing_word(ctx.basis, full)
        return word

    def __iter__(self) -> Iterator[FreeWord]:
        return self.enumerate()

    def enumerate(self, limit: int | None = None) -> Iterator[FreeWord]:
        """The classes in shortlex order (shorter first; ``g1 < g1^-1 < g2 < …``), lazily.

        Parameters
        ----------
        limit
            Stop after this many classes (all when ``None``).

        Examples
        --------
        >>> s = HomotopySet.of_words(["b", "a", "a^-1 b", "1"], generators=("a", "b"))
        >>> [str(w) for w in s.enumerate(limit=3)]
        ['1', 'a', 'b']
        """
        if limit is not None and limit <= 0:
            return
        lens = self._length_table()
        dag = self._dag
        gens = self._generators
        bits = lens.get(self._root, 0)
        produced = 0
        length = 0
        while bits >> length:
            if (bits >> length) & 1:
                # depth-first in letter order, only into children with a word of the right length
                stack: list[tuple[int, int, tuple[int, ...]]] = [(self._root, length, ())]
                while stack:
                    n, left, prefix = stack.pop()
                    if left == 0:
                        yield _word_of(prefix, gens)
                        produced += 1
                        if limit is not None and produced >= limit:
                            return
                        continue
                    for x, c in reversed(dag.kids[n]):
                        if (lens[c] >> (left - 1)) & 1:
                            stack.append((c, left - 1, (*prefix, x)))
            length += 1

    def shortest(self) -> FreeWord | None:
        """The first class in shortlex order, or ``None`` for the empty set."""
        return next(self.enumerate(1), None)

    def sample(self, rng: random.Random | int | None = None) -> FreeWord:
        """A class drawn uniformly at random from the set.

        Raises
        ------
        HomotopySetError
            If the set is empty.
        """
        if not self:
            raise HomotopySetError("cannot sample from an empty set of classes")
        r = rng if isinstance(rng, random.Random) else random.Random(rng)
        counts = self._count_table()
        dag = self._dag
        n = self._root
        out: list[int] = []
        while True:
            pick = r.randrange(counts[n])
            if dag.final[n]:
                if pick == 0:
                    return _word_of(out, self._generators)
                pick -= 1
            for x, c in dag.kids[n]:
                if pick < counts[c]:
                    out.append(x)
                    n = c
                    break
                pick -= counts[c]

    # --- walks and pictures -------------------------------------------------------------

    def representative_walk(self, klass: FreeWord | str | Sequence[str]) -> tuple[int, ...]:
        """Edges of ``G`` (indices) of one walk of ``H`` whose class is ``klass``.

        Raises
        ------
        HomotopySetError
            If ``klass`` is not in the set, or the set was not built from walks.
        """
        return self.representative(klass)[1]

    def representative(self, klass: FreeWord | str | Sequence[str]) -> tuple[int, tuple[int, ...]]:
        """The start region and the edges of one walk of ``H`` whose class is ``klass``.

        Found greedily from the first layer: at each step an edge is taken whose target still
        holds the rest of the class (the stored ``T_i`` are exactly those sets).

        Raises
        ------
        HomotopySetError
            If ``klass`` is not in the set, or the set was not built from walks.
        """
        walks = self._walks
        if walks is None or not self._nodes:
            raise HomotopySetError("this set was not built from walks; it has no representatives")
        target = as_free_word(klass)
        if target not in self:
            raise HomotopySetError(f"class {target} is not in the set")
        dag, index = self._dag, self._index
        start = None
        for r, w in walks.starts.items():
            rest = w.inverse() * target
            if dag.contains(self._nodes[0][r], _letters(rest, index)):
                start, target = r, rest
                break
        assert start is not None
        here = start
        edges: list[int] = []
        for i, layer in enumerate(walks.steps):
            for u, v, e in layer:
                if u != here:
                    continue
                rest = walks.edge_words[e].inverse() * target
                if dag.contains(self._nodes[i + 1][v], _letters(rest, index)):
                    edges.append(e)
                    here, target = v, rest
                    break
            else:  # pragma: no cover - the nodes are unions over exactly these edges
                raise AssertionError("lost the walk")
        return start, tuple(edges)

    def representative_path(self, klass: FreeWord | str | Sequence[str]) -> tuple[Point2, ...]:
        """A polyline from the basepoint (to the end point) along one walk of class ``klass``.

        Like the paper's Fig. 22(b): the walk's sample paths, joined at the regions' sample
        points, with the basepoint connectors at both ends.

        Raises
        ------
        HomotopySetError
            If ``klass`` is not in the set, or the set has no geometry.
        """
        from beamfilter.graph.sample_paths import walk_path

        ctx = self._need_context()
        edges = self.representative_walk(klass)
        return tuple(walk_path(ctx.graph, list(edges), ctx.start, ctx.end))

    def _need_context(self) -> PathContext:
        if self._context is None:
            raise HomotopySetError("this set was built without geometry (no graph or basis)")
        return self._context

    # --- abelian and Magnus images ------------------------------------------------------

    def winding_vectors(self) -> set[tuple[int, ...]]:
        """The distinct exponent-sum vectors of the classes, in generator order.

        Computed over the automaton (a set of vectors per state), without listing classes.

        Examples
        --------
        >>> s = HomotopySet.of_words(["a b a^-1", "b", "a a"], generators=("a", "b"))
        >>> sorted(s.winding_vectors())
        [(0, 1), (2, 0)]
        """
        dag = self._dag
        n_gen = len(self._generators)
        zero = (0,) * n_gen
        table: dict[int, set[tuple[int, ...]]] = {EMPTY: set()}
        for n in dag.reachable(self._root):
            vecs: set[tuple[int, ...]] = {zero} if dag.final[n] else set()
            for x, c in dag.kids[n]:
                j, s = x >> 1, -1 if x & 1 else 1
                for v in table[c]:
                    vecs.add((*v[:j], v[j] + s, *v[j + 1:]))
            table[n] = vecs
        return table[self._root]

    def to_json(self, limit: int | None = None) -> list[list[str]]:
        """The classes (up to ``limit``) in shortlex order, each as a JSON list of tokens."""
        return [w.to_json() for w in self.enumerate(limit)]

    def __repr__(self) -> str:
        return f"<HomotopySet of {self.count()} classes over {list(self._generators)}>"


def _check_in_free_space(ctx: PathContext, pts: Sequence[Point2]) -> None:
    # a path through an obstacle has no homotopy class in X: refuse it rather than count rays
    from shapely.geometry import LineString, Point

    free = ctx.graph.decomposition.environment.free_space

    def inside(a: Point2, b: Point2) -> bool:
        return bool(free.covers(Point(a) if a == b else LineString([a, b])))

    if len(pts) == 1:
        if not free.covers(Point(pts[0])):
            raise HomotopySetError(
                f"the path's point ({pts[0][0]:g}, {pts[0][1]:g}) is outside the free space")
        return
    if free.covers(LineString(pts)):
        return
    for k in range(len(pts) - 1):
        a, b = pts[k], pts[k + 1]
        if not inside(a, b):
            raise HomotopySetError(
                f"segment {k + 1} of the path, from ({a[0]:g}, {a[1]:g}) to ({b[0]:g}, {b[1]:g}), "
                "leaves the free space (crosses an obstacle or the boundary)")


def _tolerance(ctx: PathContext) -> float:
    try:
        return float(ctx.graph.decomposition.environment.tolerance) * 10
    except AttributeError:  # pragma: no cover - contexts always come with a graph
        return 1e-9


def _far(a: Point2, b: Point2, tol: float) -> bool:
    return abs(a[0] - b[0]) > tol or abs(a[1] - b[1]) > tol


def _letters(word: FreeWord, index: Mapping[str, int]) -> tuple[int, ...]:
    return tuple(2 * index[g] + (e < 0) for g, e in word.letters)


def _word_of(letters: Iterable[int], gens: Sequence[str]) -> FreeWord:
    return FreeWord.from_letters((gens[x >> 1], -1 if x & 1 else 1) for x in letters)
