"""Winding numbers and Magnus invariants of all walks of ``H`` at once (docs/homotopy.md, paper Sec.
6).

The abelianisation (exponent sums) and the Magnus expansion are homomorphisms of the free group,
so they can be applied to the words of the walks *before* reduction, edge by edge: the image of a
walk is the sum (for winding vectors) or product (for Magnus series) of its edges' images. A
backward dynamic programme over the layered graph keeps, per alive state, the *set* of images of
the walks from that state to the end, and never goes through the classes:

    V_k(t) = {image(exit word of t)},    V_i(u) = ⋃_{e: u → v} image(w_e) ∘ V_{i+1}(v).

The sets are exact (no interval over-approximation): a winding vector per generator range would be
exact only when the coordinates were independent, which they are not in general.

Winding vectors are packed into one integer each (mixed radix, one digit per generator, sized by
an exact bound on that generator's exponent sum) so that a set is a sorted numpy array and a
layer is a few vectorised unions. Magnus series truncated at degree ``d`` are coefficient vectors
over the monomials of degree ``1 … d`` (the constant term is always 1); multiplying on the left by
a fixed series is an affine map, applied to a whole set as one integer matrix product.

Examples
--------
>>> from beamfilter.topology.freegroup import FreeWord
>>> from beamfilter.topology.walks import WalkLayers
>>> o1, o2, one = FreeWord.parse("o1"), FreeWord.parse("o2"), FreeWord.identity()
>>> walks = WalkLayers.build(("o1", "o2"), (o1, o2, one), [[(0, 0, 0), (0, 0, 1), (0, 0, 2)]] * 2,
...                          {0: one}, {0: one})
>>> winding_vector_set(walks)
[(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (2, 0)]
>>> fig19 = FreeWord.parse("o1 o2 o1^-1 o2^-1")
>>> word_invariants(fig19, ("o1", "o2"), order=2)
{'winding': {'o1': 0, 'o2': 0}, 'order2': {'o1 o2': 1}}
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from math import comb, prod
from typing import Any

import numpy as np

from beamfilter.errors import TooLargeError, WindingError
from beamfilter.topology.freegroup import FreeWord, abelianize
from beamfilter.topology.magnus import magnus_coefficients
from beamfilter.topology.walks import WalkLayers

__all__ = [
    "MAX_MONOMIALS",
    "MagnusSpace",
    "invariant_set",
    "magnus_series_set",
    "monomial_count",
    "winding_vector_set",
    "word_invariants",
]

_INT64_SAFE = 1 << 62

#: The most monomials a :class:`MagnusSpace` may have: the exact set propagates dense
#: ``n x n`` matrices (one per edge), so ``n`` much larger would not fit in memory.
MAX_MONOMIALS = 1024


# --------------------------------------------------------------------------------------------
# Winding vectors


def _abelian(word: FreeWord, gens: Sequence[str]) -> np.ndarray:
    return np.array(list(abelianize(word, gens).values()), dtype=np.int64).reshape(len(gens))


def winding_vector_set(walks: WalkLayers,
                       generators: Sequence[str] | None = None) -> list[tuple[int, ...]]:
    """The exact set of winding vectors (exponent sums) of all walks, sorted.

    Parameters
    ----------
    walks
        The layered graph with words on its edges.
    generators
        The generators to report, in this order (default: ``walks.generators``). Leaving a
        generator out is the same as deleting its letters first.

    Returns
    -------
    list of tuple of int
        One tuple per distinct vector, coordinates in ``generators`` order; empty when there is
        no walk.

    Examples
    --------
    >>> from beamfilter.topology.walks import WalkLayers
    >>> a, one = FreeWord.parse("a"), FreeWord.identity()
    >>> w = WalkLayers.build(("a",), (a, a.inverse()), [[(0, 0, 0), (0, 0, 1)]] * 3,
    ...                      {0: one}, {0: one})
    >>> winding_vector_set(w)
    [(-3,), (-1,), (1,), (3,)]
    """
    gens = tuple(walks.generators if generators is None else generators)
    if walks.empty:
        return []
    n = len(gens)
    used = {e for layer in walks.steps for _, _, e in layer}
    vec = {e: _abelian(walks.edge_words[e], gens) for e in used}
    exits = {r: _abelian(w, gens) for r, w in walks.ends.items()}
    enters = {r: _abelian(w, gens) for r, w in walks.starts.items()}
    # an exact bound on |exponent sum| of each generator, over every partial walk
    bound = np.zeros(n, dtype=object)
    for layer in walks.steps:
        if layer:
            bound += np.max(np.abs(np.stack([vec[e] for _, _, e in layer])), axis=0).astype(object)
    bound += np.max(np.abs(np.stack(list(exits.values()))), axis=0).astype(object)
    bound += np.max(np.abs(np.stack(list(enters.values()))), axis=0).astype(object)
    radix = [2 * int(b) + 1 for b in bound]
    if prod(radix) < _INT64_SAFE:
        return _packed_vectors(walks, gens, vec, exits, enters, [int(b) for b in bound], radix)
    return _python_vectors(walks, vec, exits, enters)


def _packed_vectors(walks: WalkLayers, gens: Sequence[str], vec: Mapping[int, np.ndarray],
                    exits: Mapping[int, np.ndarray], enters: Mapping[int, np.ndarray],
                    bound: list[int], radix: list[int]) -> list[tuple[int, ...]]:
    weight = np.array([prod(radix[:j]) for j in range(len(gens))], dtype=np.int64)
    offset = int(np.dot(np.array(bound, dtype=np.int64), weight)) if gens else 0

    def shift(v: np.ndarray) -> int:
        return int(np.dot(v, weight)) if len(v) else 0

    delta = {e: shift(v) for e, v in vec.items()}
    layer_sets: dict[int, np.ndarray] = {
        r: np.array([offset + shift(v)], dtype=np.int64) for r, v in exits.items()}
    for steps in reversed(walks.steps):
        parts: dict[int, list[np.ndarray]] = {}
        for u, v, e in steps:
            parts.setdefault(u, []).append(layer_sets[v] + delta[e])
        layer_sets = {u: np.unique(np.concatenate(p)) for u, p in parts.items()}
    final = np.unique(np.concatenate([layer_sets[r] + shift(v) for r, v in enters.items()]))
    # decode the mixed-radix digits (each digit is a coordinate plus its bound)
    out = np.empty((len(final), len(gens)), dtype=np.int64)
    rest = final.copy()
    for j in range(len(gens)):
        out[:, j] = rest % radix[j] - bound[j]
        rest //= radix[j]
    return sorted(map(tuple, out.tolist()))


def _python_vectors(walks: WalkLayers, vec: Mapping[int, np.ndarray],
                    exits: Mapping[int, np.ndarray],
                    enters: Mapping[int, np.ndarray]) -> list[tuple[int, ...]]:
    def add(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(x + y for x, y in zip(a, b, strict=True))

    tv = {e: tuple(int(x) for x in v) for e, v in vec.items()}
    sets: dict[int, set[tuple[int, ...]]] = {
        r: {tuple(int(x) for x in v)} for r, v in exits.items()}
    for steps in reversed(walks.steps):
        nxt: dict[int, set[tuple[int, ...]]] = {}
        for u, v, e in steps:
            nxt.setdefault(u, set()).update(add(tv[e], s) for s in sets[v])
        sets = nxt
    out: set[tuple[int, ...]] = set()
    for r, vs in enters.items():
        t = tuple(int(x) for x in vs)
        out.update(add(t, s) for s in sets[r])
    return sorted(out)


# --------------------------------------------------------------------------------------------
# Magnus series


def monomial_count(generators: int, degree: int) -> int:
    """``Σ_{k=1..degree} generators^k``, stopping once it passes ``10^12`` (not computed further).

    Examples
    --------
    >>> monomial_count(2, 3), monomial_count(1, 5), monomial_count(0, 9)
    (14, 5, 0)
    """
    if generators <= 1:
        return generators * degree
    total, term = 0, 1
    for _ in range(degree):
        term *= generators
        total += term
        if total > 10**12:
            break
    return total


def _occurring(walks: WalkLayers, generators: Sequence[str]) -> tuple[str, ...]:
    """The generators with a letter on some walk, in ``generators`` order."""
    words = [walks.edge_words[e] for layer in walks.steps for _, _, e in layer]
    words += [*walks.starts.values(), *walks.ends.values()]
    seen = set().union(*(w.generators for w in words)) if words else set()
    return tuple(g for g in generators if g in seen)


@dataclass(frozen=True, eq=False)
class MagnusSpace:
    """Truncated Magnus series over ordered generators, as coefficient vectors.

    A series ``1 + Σ μ(m) m`` (``m`` over monomials of degree ``1 … degree``, non-commuting) is
    the vector of its ``μ(m)``, monomials ordered by degree and then lexicographically in
    generator order.

    Examples
    --------
    >>> space = MagnusSpace(("o1", "o2"), 2)
    >>> space.monomials
    (('o1',), ('o2',), ('o1', 'o1'), ('o1', 'o2'), ('o2', 'o1'), ('o2', 'o2'))
    >>> space.series(FreeWord.parse("o1 o2 o1^-1 o2^-1"))
    (0, 0, 0, 1, -1, 0)
    """

    generators: tuple[str, ...]
    degree: int

    def __post_init__(self) -> None:
        if self.degree < 1:
            raise WindingError(f"the Magnus degree must be at least 1, not {self.degree}")
        object.__setattr__(self, "generators", tuple(self.generators))
        size = monomial_count(len(self.generators), self.degree)
        if size > MAX_MONOMIALS:
            # the count itself is astronomic for high orders: give it only while readable
            raise TooLargeError(
                f"order {self.degree} over {len(self.generators)} generators",
                size if size <= 10**12 else None, MAX_MONOMIALS, unit="Magnus monomials",
                hint="ask for a lower order")

    @cached_property
    def monomials(self) -> tuple[tuple[str, ...], ...]:
        out: list[tuple[str, ...]] = []
        for k in range(1, self.degree + 1):
            out.extend(itertools.product(self.generators, repeat=k))
        return tuple(out)

    @cached_property
    def index(self) -> dict[tuple[str, ...], int]:
        return {m: i for i, m in enumerate(self.monomials)}

    @cached_property
    def _splits(self) -> tuple[tuple[int, int, int], ...]:
        """``(m, p, q)`` for every monomial ``m = p q`` with ``p`` and ``q`` non-empty."""
        idx = self.index
        return tuple((idx[m], idx[m[:j]], idx[m[j:]])
                     for m in self.monomials for j in range(1, len(m)))

    def series(self, word: FreeWord) -> tuple[int, ...]:
        """The coefficient vector of ``word``'s expansion (letters of other generators dropped)."""
        coeffs = magnus_coefficients(word, self.generators, self.degree)
        out = [0] * len(self.monomials)
        idx = self.index
        for m, c in coeffs.items():
            if m:
                out[idx[m]] = c
        return tuple(out)

    def left_map(self, series: Sequence[int], dtype: Any = np.int64) -> np.ndarray:
        """``L`` with ``(1 + a)(1 + s) = 1 + a + L s``: the linear part of left multiplication."""
        n = len(self.monomials)
        mat = np.zeros((n, n), dtype=dtype)
        mat[np.arange(n), np.arange(n)] = 1
        for m, p, q in self._splits:
            if series[p]:
                mat[m, q] += series[p]
        return mat

    def coefficients(self, vector: Sequence[int]) -> dict[tuple[str, ...], int]:
        """The nonzero coefficients of a vector, by monomial."""
        return {m: int(c) for m, c in zip(self.monomials, vector, strict=True) if c}


def magnus_series_set(walks: WalkLayers, degree: int,
                      generators: Sequence[str] | None = None) -> tuple[MagnusSpace,
                                                                       list[tuple[int, ...]]]:
    """The exact set of Magnus series (truncated at ``degree``) of all walks.

    Returns
    -------
    (MagnusSpace, list of tuple of int)
        The space (monomial order) and the distinct coefficient vectors, sorted.

    Examples
    --------
    >>> from beamfilter.topology.walks import WalkLayers
    >>> one = FreeWord.identity()
    >>> c = FreeWord.parse("o1 o2 o1^-1 o2^-1")
    >>> w = WalkLayers.build(("o1", "o2"), (c, c.inverse()), [[(0, 0, 0), (0, 0, 1)]],
    ...                      {0: one}, {0: one})
    >>> space, series = magnus_series_set(w, 2)
    >>> [space.coefficients(s) for s in series]
    [{('o1', 'o2'): -1, ('o2', 'o1'): 1}, {('o1', 'o2'): 1, ('o2', 'o1'): -1}]
    """
    gens = tuple(walks.generators if generators is None else generators)
    space = MagnusSpace(gens, degree)
    if walks.empty:
        return space, []
    used = {e for layer in walks.steps for _, _, e in layer}
    longest = sum(max((len(walks.edge_words[e]) for _, _, e in layer), default=0)
                  for layer in walks.steps)
    longest += max(len(w) for w in walks.ends.values()) + max(len(w) for w in walks.starts.values())
    exact64 = comb(longest + degree - 1, degree) < _INT64_SAFE if longest else True
    dtype: Any = np.int64 if exact64 else object
    series = {e: space.series(walks.edge_words[e]) for e in used}
    maps = {e: (space.left_map(s, dtype), np.array(s, dtype=dtype)) for e, s in series.items()}
    dedupe = _unique_rows if exact64 else _unique_rows_object
    sets: dict[int, np.ndarray] = {
        r: np.array([space.series(w)], dtype=dtype).reshape(1, -1) for r, w in walks.ends.items()}
    for steps in reversed(walks.steps):
        parts: dict[int, list[np.ndarray]] = {}
        for u, v, e in steps:
            mat, add = maps[e]
            parts.setdefault(u, []).append(sets[v] @ mat.T + add)
        sets = {u: dedupe(np.concatenate(p)) for u, p in parts.items()}
    finals = []
    for r, w in walks.starts.items():
        s = space.series(w)
        finals.append(sets[r] @ space.left_map(s, dtype).T + np.array(s, dtype=dtype))
    result = dedupe(np.concatenate(finals))
    return space, sorted(tuple(int(x) for x in row) for row in result.tolist())


def _unique_rows(a: np.ndarray) -> np.ndarray:
    if a.shape[1] == 0:
        return a[:1]
    return np.unique(a, axis=0)


def _unique_rows_object(a: np.ndarray) -> np.ndarray:
    rows = sorted({tuple(r) for r in a.tolist()})
    return np.array(rows, dtype=object).reshape(len(rows), a.shape[1])


# --------------------------------------------------------------------------------------------
# Invariants in the CLI's shape


def _pair_key(gi: str, gj: str) -> str:
    return f"{gi} {gj}"


def _invariants_of_vector(space: MagnusSpace, vector: Sequence[int], order: int,
                          generators: Sequence[str] | None = None) -> dict[str, Any]:
    # ``space`` may leave out generators with no letter anywhere: their coefficients are 0
    gens = space.generators if generators is None else tuple(generators)
    idx = space.index

    def coeff(m: tuple[str, ...]) -> int:
        i = idx.get(m)
        return 0 if i is None else int(vector[i])

    out: dict[str, Any] = {"winding": {g: coeff((g,)) for g in gens}}
    if order >= 2:
        out["order2"] = {_pair_key(gi, gj): -coeff((gj, gi))
                         for a, gi in enumerate(gens) for gj in gens[a + 1:]}
    if order >= 3:
        out["magnus"] = {" ".join(m): c for m, c in space.coefficients(vector).items()}
    return out


def word_invariants(word: FreeWord, generators: Sequence[str], order: int = 2) -> dict[str, Any]:
    """Winding numbers and higher invariants of one word, in the CLI's JSON shape.

    ``{"winding": {g: n}}``; with ``order >= 2`` also ``"order2": {"gi gj": c_ij}`` for ``i < j`` in
    ``generators`` order (``c_ij = -μ(ji)``, docs/homotopy.md); with ``order >= 3`` also
    ``"magnus"``, every nonzero coefficient up to degree ``order`` keyed by its monomial (``"o1 o2
    o2"`` is ``X_o1 X_o2 X_o2``).

    Examples
    --------
    >>> word_invariants(FreeWord.parse("o1 o1 o2"), ("o1", "o2"), order=1)
    {'winding': {'o1': 2, 'o2': 1}}
    """
    if order < 1:
        raise WindingError(f"the order must be at least 1, not {order}")
    # only the word's generators: the others' coefficients are all 0
    space = MagnusSpace(tuple(g for g in generators if g in word.generators), order)
    return _invariants_of_vector(space, space.series(word), order, generators)


def invariant_set(walks: WalkLayers, order: int,
                  generators: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The distinct possible invariants of all walks, in the shape of :func:`word_invariants`.

    Sorted by winding vector, then order-2 numbers, then the rest.

    Examples
    --------
    >>> from beamfilter.topology.walks import WalkLayers
    >>> one, c = FreeWord.identity(), FreeWord.parse("o1 o2 o1^-1 o2^-1")
    >>> w = WalkLayers.build(("o1", "o2"), (c, one), [[(0, 0, 0), (0, 0, 1)]],
    ...                      {0: one}, {0: one})
    >>> invariant_set(w, 2)
    [{'winding': {'o1': 0, 'o2': 0}, 'order2': {'o1 o2': 0}}, \
{'winding': {'o1': 0, 'o2': 0}, 'order2': {'o1 o2': 1}}]
    """
    if order < 1:
        raise WindingError(f"the order must be at least 1, not {order}")
    every = tuple(walks.generators if generators is None else generators)
    # exact over the generators that occur: a monomial with any other one has coefficient 0
    space, vectors = magnus_series_set(walks, order, _occurring(walks, every))
    gens = space.generators
    idx = space.index
    ordered = [idx[(g,)] for g in gens]
    ordered += [idx[(gj, gi)] for a, gi in enumerate(gens) for gj in gens[a + 1:]] \
        if order >= 2 else []

    def key(v: tuple[int, ...]) -> tuple[Any, ...]:
        head = [v[i] for i in ordered]
        # c_ij = -μ(ji): sort by c_ij, not by μ
        head[len(gens):] = [-x for x in head[len(gens):]]
        return (*head, *v)

    return [_invariants_of_vector(space, v, order, every) for v in sorted(vectors, key=key)]


def vectors_as_dicts(vectors: Iterable[Sequence[int]],
                     generators: Sequence[str]) -> list[dict[str, int]]:
    """Winding vectors as ``{generator: number}`` dicts (the CLI's ``"vectors"``)."""
    return [dict(zip(generators, map(int, v), strict=True)) for v in vectors]
