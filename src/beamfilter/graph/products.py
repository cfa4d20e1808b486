"""Products of the region graph for several bodies (docs/bodies.md), as integer kernels.

With ``n`` bodies in the ``m`` regions of ``G`` a *configuration* says where the bodies are:

- labelled bodies: an assignment, one region per body — a vertex of the ``n``-fold product
  ``G^n`` (``m^n`` of them);
- unlabelled bodies: an occupancy vector, the number of bodies per region (``C(m+n-1, n)`` of
  them, the paper's Fig. 12).

An observation moves exactly one body along one edge of ``G`` carrying it. Nothing here builds
``G^n`` vertex by vertex: a configuration is one ``int64`` *code* and a set of configurations a
sorted array of codes, moved by a whole array at a time.

- :class:`LabelledProduct` codes an assignment ``(r_0, …, r_{n-1})`` in mixed radix,
  ``Σ r_i · m^(n-1-i)`` (body 0 is the most significant digit, so sorted codes are assignments in
  lexicographic order);
- :class:`OccupancyProduct` codes an occupancy by the rank of its multiset of regions in the
  combinatorial number system: with the bodies' regions sorted, ``r_0 ≤ … ≤ r_{n-1}``,
  ``c_i = r_i + i`` is strictly increasing and the code is ``Σ C(c_i, i + 1)``. Codes are exactly
  ``0 … C(m+n-1, n) - 1``, so the limit is the number of occupancies itself, not a padded radix.

Both need the size of their space below ``2^63``; beyond that they raise
:class:`TooLargeError` when built.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from beamfilter.errors import BodiesValueError, TooLargeError
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.observation import Observation

__all__ = [
    "BodyProduct",
    "LabelledProduct",
    "OccupancyProduct",
    "body_product",
]

Codes = NDArray[np.int64]

_INT64_MAX = np.iinfo(np.int64).max

_BITMAP_MAX = 1 << 28  # spaces up to this size may be deduplicated with a bitmap (<= 256 MB)

DEFAULT_MAX_CONFIGURATIONS = 20_000_000
"""Default cap on the configurations one step may produce (before duplicates are removed)."""


def _check_bodies(n_bodies: int) -> int:
    if isinstance(n_bodies, bool) or not isinstance(n_bodies, int | np.integer) or n_bodies < 1:
        raise BodiesValueError(f"the number of bodies must be a positive integer, got {n_bodies!r}")
    return int(n_bodies)


@dataclass(frozen=True, eq=False)
class _Moves:
    """Successors on one observation, deduplicated, as CSR: ``indices[indptr[u]:indptr[u+1]]``."""

    indptr: NDArray[np.int64]
    indices: NDArray[np.int64]

    @property
    def degree(self) -> NDArray[np.int64]:
        return np.diff(self.indptr)


class BodyProduct:
    """What both products share: the graph, the moves per observation, codes and their cap.

    Use :class:`LabelledProduct` or :class:`OccupancyProduct` (or :func:`body_product`).
    """

    labelled: bool = False

    def __init__(self, graph: RegionGraph, n_bodies: int, *,
                 max_configurations: int = DEFAULT_MAX_CONFIGURATIONS) -> None:
        self.graph = graph
        self.n_bodies = _check_bodies(n_bodies)
        self.n_regions = graph.n_regions
        self.max_configurations = int(max_configurations)
        size = self._size()
        if size > _INT64_MAX:
            raise TooLargeError(
                f"{self.n_bodies} {'labelled' if self.labelled else 'unlabelled'} bodies in "
                f"{self.n_regions} regions", size, int(_INT64_MAX),
                unit="assignments" if self.labelled else "occupancies",
                limit="a 64-bit code holds (2^63)",
                hint="unlabelled bodies need far fewer" if self.labelled else None)
        self.size: int = size

    # -- subclass interface ---------------------------------------------------------------------

    def _size(self) -> int:
        raise NotImplementedError

    def encode(self, rows: NDArray[np.integer] | Sequence[Sequence[int]]) -> Codes:
        """Codes of configurations given as rows of region indices, one column per body."""
        raise NotImplementedError

    def decode(self, codes: Codes) -> NDArray[np.int64]:
        """Rows of region indices (``len(codes) × n``) of the configurations ``codes``."""
        raise NotImplementedError

    def _moved(self, rows: NDArray[np.int64], body: int, targets: NDArray[np.int64],
               origin: NDArray[np.int64], codes: Codes) -> Codes:
        raise NotImplementedError

    def _movable(self, rows: NDArray[np.int64], body: int) -> NDArray[np.bool_] | None:
        return None

    # -- shared ---------------------------------------------------------------------------------

    @property
    def alphabet(self) -> tuple[Observation, ...]:
        return self.graph.alphabet

    @cached_property
    def _moves(self) -> tuple[_Moves, ...]:
        g = self.graph
        m = self.n_regions
        out = []
        for c in range(len(g.alphabet)):
            sel = g.obs == c
            # parallel edges (several intervals between the same two regions) collapse: a
            # configuration set is about where bodies are, not which interval they used
            pairs = np.unique(np.stack([g.src[sel], g.dst[sel]], axis=1), axis=0)
            counts = np.bincount(pairs[:, 0], minlength=m) if len(pairs) else np.zeros(m, int)
            indptr = np.zeros(m + 1, dtype=np.int64)
            np.cumsum(counts, out=indptr[1:])
            out.append(_Moves(indptr, pairs[:, 1].astype(np.int64) if len(pairs)
                              else np.zeros(0, np.int64)))
        return tuple(out)

    @cached_property
    def _symbol_codes(self) -> dict[str, int]:
        return {str(o): c for o, c in self.graph.code.items()}

    def observation_code(self, observation: Observation | str | int) -> int:
        """The integer code of an observation (an :class:`Observation`, its text, or the code).

        Examples
        --------
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> body_product(g, 2).observation_code("b")
        1
        """
        g = self.graph
        if isinstance(observation, bool):
            raise BodiesValueError(f"observation {observation!r} is not an observation")
        if isinstance(observation, int | np.integer):
            c = int(observation)
            if not 0 <= c < len(g.alphabet):
                raise BodiesValueError(
                    f"observation code {c} is out of range 0..{len(g.alphabet) - 1}")
            return c
        if isinstance(observation, str):
            found = self._symbol_codes.get(observation)
            if found is not None:
                return found
        elif isinstance(observation, Observation) and observation in g.code:
            return g.code[observation]
        known = ", ".join(str(o) for o in g.alphabet) or "none"
        raise BodiesValueError(f"unknown observation {observation!r} (known: {known})")

    def normalize(self, codes: Iterable[int] | Codes) -> Codes:
        """Sorted unique ``int64`` array of valid codes (raises for codes out of range)."""
        arr = self.unique(np.asarray(list(codes) if not isinstance(codes, np.ndarray)
                                     else codes, dtype=np.int64).ravel())
        if len(arr) and (arr[0] < 0 or arr[-1] >= self.size):
            bad = int(arr[0]) if arr[0] < 0 else int(arr[-1])
            raise BodiesValueError(f"configuration code {bad} is out of range 0..{self.size - 1}")
        return arr

    def unique(self, codes: Codes) -> Codes:
        """Sorted distinct codes; faster than :func:`numpy.unique` on large arrays.

        When the codes are dense in the space a bitmap over the whole space is cheapest (no
        sort at all); otherwise a plain sort and a neighbour comparison.

        Examples
        --------
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> LabelledProduct(g, 2).unique(np.array([5, 1, 5, 0])).tolist()
        [0, 1, 5]
        """
        codes = np.asarray(codes, dtype=np.int64)
        k = len(codes)
        if k < 2:
            return codes.copy()
        if self.size <= _BITMAP_MAX and self.size <= 16 * k:
            if codes.min() < 0 or codes.max() >= self.size:
                raise BodiesValueError(
                    f"configuration code out of range 0..{self.size - 1}")
            mark = np.zeros(self.size, dtype=bool)
            mark[codes] = True
            return np.flatnonzero(mark).astype(np.int64)
        out = np.sort(codes)
        keep = np.empty(k, dtype=bool)
        keep[0] = True
        np.not_equal(out[1:], out[:-1], out=keep[1:])
        return out[keep]

    def all_codes(self) -> Codes:
        """Every configuration (raises :class:`TooLargeError` above the cap).

        Examples
        --------
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> len(LabelledProduct(g, 2).all_codes()), len(OccupancyProduct(g, 2).all_codes())
        (9, 6)
        """
        if self.size > self.max_configurations:
            raise TooLargeError(
                f"every configuration of {self.n_bodies} bodies in {self.n_regions} regions",
                self.size, self.max_configurations)
        return np.arange(self.size, dtype=np.int64)

    def counts(self, codes: Codes) -> NDArray[np.int64]:
        """Occupancy vectors (``len(codes) × m``): bodies per region of each configuration.

        Examples
        --------
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> p = LabelledProduct(g, 2)
        >>> p.counts(p.encode([[0, 2]])).tolist()
        [[1, 0, 1]]
        """
        rows = self.decode(np.asarray(codes, dtype=np.int64))
        k, m = len(rows), self.n_regions
        flat = (np.arange(k, dtype=np.int64)[:, None] * m + rows).ravel()
        return np.bincount(flat, minlength=k * m).reshape(k, m).astype(np.int64)

    def _expand(self, codes: Codes, obs: int) -> tuple[NDArray[np.int64], Codes]:
        """Every one-body move on ``obs``: (index into ``codes`` of the origin, new code)."""
        moves = self._moves[obs]
        degree = moves.degree
        rows = self.decode(codes)
        origins: list[NDArray[np.int64]] = []
        news: list[Codes] = []
        total = 0
        for body in range(self.n_bodies):
            d = rows[:, body]
            deg = degree[d]
            movable = self._movable(rows, body)
            if movable is not None:
                deg = np.where(movable, deg, 0)
            count = int(deg.sum())
            if count == 0:
                continue
            total += count
            if total > self.max_configurations:
                raise TooLargeError(
                    f"moving {len(codes)} configurations on {self.alphabet[obs]}",
                    total, self.max_configurations)
            origin = np.repeat(np.arange(len(codes), dtype=np.int64), deg)
            first = np.cumsum(deg) - deg
            offset = np.arange(count, dtype=np.int64) - np.repeat(first, deg)
            targets = moves.indices[np.repeat(moves.indptr[d], deg) + offset]
            origins.append(origin)
            news.append(self._moved(rows, body, targets, origin, codes))
        if not news:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate(origins), np.concatenate(news)

    def step(self, codes: Codes, observation: Observation | str | int) -> Codes:
        """The configurations reachable from ``codes`` by one observation: one body moves.

        ``codes`` must be a sorted unique array (as returned here and by :meth:`normalize`); the
        result is one too, empty when the observation is impossible from every configuration.

        Examples
        --------
        Two bodies in room ``r1`` of the paper's Fig. 11; a crossing of ``b`` (between ``r1`` and
        ``r2``) separates them:

        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> p = LabelledProduct(g, 2)
        >>> p.decode(p.step(p.encode([[0, 0]]), "b")).tolist()
        [[0, 1], [1, 0]]
        >>> q = OccupancyProduct(g, 2)
        >>> q.counts(q.step(q.encode([[0, 0]]), "b")).tolist()
        [[1, 1, 0]]
        """
        obs = self.observation_code(observation)
        codes = np.asarray(codes, dtype=np.int64)
        if len(codes) == 0:
            return codes
        return self.unique(self._expand(codes, obs)[1])

    def edges(self) -> tuple[Codes, Codes, NDArray[np.int64]]:
        """The product graph materialised: arrays ``(src, dst, obs)``, one entry per distinct move.

        For labelled bodies this is ``G^n`` (with parallel edges of ``G`` merged); for unlabelled
        ones the graph of occupancy vectors. Only for spaces within the cap.

        Examples
        --------
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> src, dst, obs = LabelledProduct(g, 2).edges()
        >>> len(src)  # 9 assignments, each with 2 bodies × 2 beams around its room
        36
        """
        codes = self.all_codes()
        srcs, dsts, obss = [], [], []
        for c in range(len(self.alphabet)):
            origin, new = self._expand(codes, c)
            pairs = np.unique(np.stack([codes[origin], new], axis=1), axis=0) if len(new) \
                else np.zeros((0, 2), np.int64)
            srcs.append(pairs[:, 0])
            dsts.append(pairs[:, 1])
            obss.append(np.full(len(pairs), c, dtype=np.int64))
        return (np.concatenate(srcs).astype(np.int64), np.concatenate(dsts).astype(np.int64),
                np.concatenate(obss))

    def _rows(self, rows: NDArray[np.integer] | Sequence[Sequence[int]]) -> NDArray[np.int64]:
        arr = np.asarray(rows, dtype=np.int64)
        if arr.ndim == 1 and arr.size == 0:
            arr = arr.reshape(0, self.n_bodies)
        if arr.ndim != 2 or arr.shape[1] != self.n_bodies:
            raise BodiesValueError(
                f"configurations must be rows of {self.n_bodies} region indices, "
                f"got shape {arr.shape}")
        if arr.size and (arr.min() < 0 or arr.max() >= self.n_regions):
            bad = int(arr.min()) if arr.min() < 0 else int(arr.max())
            raise BodiesValueError(
                f"region index {bad} is out of range 0..{self.n_regions - 1}")
        return arr

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.n_bodies} bodies, {self.n_regions} regions, "
                f"{self.size} configurations)")


class LabelledProduct(BodyProduct):
    """Labelled bodies: ``G^n``, assignments coded in mixed radix ``m``, body 0 most significant.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
    >>> p = LabelledProduct(g, 2)
    >>> p.size, p.encode([[1, 2]]).tolist(), p.decode(np.array([5, 7])).tolist()
    (9, [5], [[1, 2], [2, 1]])
    """

    labelled = True

    def _size(self) -> int:
        return int(self.n_regions) ** self.n_bodies

    @cached_property
    def _powers(self) -> NDArray[np.int64]:
        n = self.n_bodies
        return np.array([self.n_regions ** (n - 1 - i) for i in range(n)], dtype=np.int64)

    def encode(self, rows: NDArray[np.integer] | Sequence[Sequence[int]]) -> Codes:
        arr = self._rows(rows)
        return (arr * self._powers).sum(axis=1).astype(np.int64)

    def decode(self, codes: Codes) -> NDArray[np.int64]:
        codes = np.asarray(codes, dtype=np.int64)
        return (codes[:, None] // self._powers) % max(self.n_regions, 1)

    def _moved(self, rows: NDArray[np.int64], body: int, targets: NDArray[np.int64],
               origin: NDArray[np.int64], codes: Codes) -> Codes:
        return codes[origin] + (targets - rows[origin, body]) * self._powers[body]


class OccupancyProduct(BodyProduct):
    """Unlabelled bodies: occupancy vectors, coded by the rank of their sorted region multiset.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
    >>> q = OccupancyProduct(g, 2)
    >>> q.size, q.counts(q.all_codes()).tolist()
    (6, [[2, 0, 0], [1, 1, 0], [0, 2, 0], [1, 0, 1], [0, 1, 1], [0, 0, 2]])
    """

    labelled = False

    def _size(self) -> int:
        return math.comb(self.n_regions + self.n_bodies - 1, self.n_bodies)

    @cached_property
    def _binomials(self) -> NDArray[np.int64]:
        # table[i, c] = C(c, i + 1), clipped: entries beyond every rank are never needed exactly
        n, top = self.n_bodies, self.n_regions + self.n_bodies - 1
        table = np.empty((n, max(top, 1)), dtype=np.int64)
        for i in range(n):
            for c in range(max(top, 1)):
                table[i, c] = min(math.comb(c, i + 1), _INT64_MAX)
        return table

    def encode(self, rows: NDArray[np.integer] | Sequence[Sequence[int]]) -> Codes:
        arr = np.sort(self._rows(rows), axis=1)
        c = arr + np.arange(self.n_bodies, dtype=np.int64)
        table = self._binomials
        return table[np.arange(self.n_bodies), c].sum(axis=1).astype(np.int64)

    def encode_counts(self, counts: NDArray[np.integer] | Sequence[Sequence[int]]) -> Codes:
        """Codes of occupancy vectors (rows of ``m`` non-negative counts summing to ``n``).

        Examples
        --------
        >>> import beamfilter as bf
        >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
        >>> OccupancyProduct(g, 2).encode_counts([[0, 1, 1]]).tolist()
        [4]
        """
        arr = np.asarray(counts, dtype=np.int64)
        if arr.ndim == 1 and arr.size == 0:
            arr = arr.reshape(0, self.n_regions)
        if arr.ndim != 2 or arr.shape[1] != self.n_regions:
            raise BodiesValueError(
                f"occupancies must be rows of {self.n_regions} counts, got shape {arr.shape}")
        if arr.size and arr.min() < 0:
            raise BodiesValueError(f"negative count in occupancy {arr[arr.min(axis=1) < 0][0]}")
        bad = arr.sum(axis=1) != self.n_bodies
        if bad.any():
            raise BodiesValueError(
                f"occupancy {arr[bad][0].tolist()} has {int(arr[bad][0].sum())} bodies, "
                f"not {self.n_bodies}")
        cum = np.cumsum(arr, axis=1)
        rows = np.stack([(cum <= j).sum(axis=1) for j in range(self.n_bodies)], axis=1)
        return self.encode(rows)

    def decode(self, codes: Codes) -> NDArray[np.int64]:
        rank = np.array(codes, dtype=np.int64)
        n = self.n_bodies
        rows = np.empty((len(rank), n), dtype=np.int64)
        table = self._binomials
        for i in range(n - 1, -1, -1):
            c = np.searchsorted(table[i], rank, side="right") - 1
            rank = rank - table[i, c]
            rows[:, i] = c - i
        return rows

    def _movable(self, rows: NDArray[np.int64], body: int) -> NDArray[np.bool_] | None:
        # rows are sorted, so bodies in one region are adjacent: moving any of them gives the
        # same occupancy, and only the first needs to be tried
        if body == 0:
            return None
        return np.asarray(rows[:, body] != rows[:, body - 1])

    def _moved(self, rows: NDArray[np.int64], body: int, targets: NDArray[np.int64],
               origin: NDArray[np.int64], codes: Codes) -> Codes:
        new = rows[origin].copy()
        new[:, body] = targets
        return self.encode(new)


def body_product(graph: RegionGraph, n_bodies: int, *, labelled: bool = False,
                 max_configurations: int = DEFAULT_MAX_CONFIGURATIONS) -> BodyProduct:
    """The product for ``n_bodies`` bodies: :class:`LabelledProduct` or :class:`OccupancyProduct`.

    Raises
    ------
    TooLargeError
        When the configuration space does not fit 64-bit codes.

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig11").graph  # the paper's Fig. 11
    >>> body_product(g, 2, labelled=True).size, body_product(g, 2).size
    (9, 6)
    """
    cls = LabelledProduct if labelled else OccupancyProduct
    return cls(graph, n_bodies, max_configurations=max_configurations)
