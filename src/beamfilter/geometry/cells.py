"""Regions and intervals: the cells of a decomposition (docs/environments.md).

A plan of 20,000 beams has some 70,000 regions and 200,000 intervals, and most uses (``G``,
sample points, the simulator) want their arrays rather than an object per cell; so
:class:`Regions` and :class:`Intervals` hold arrays and build a :class:`Region` or
:class:`Interval` when one is asked for.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, SupportsIndex, overload

import numpy as np
from shapely.geometry import Polygon

if TYPE_CHECKING:
    from beamfilter.environment import Beam

__all__ = ["Interval", "Intervals", "Region", "Regions"]

Point2 = tuple[float, float]


@dataclass(frozen=True, eq=False)
class Region:
    """A region: a connected open 2-cell of ``X`` minus the beams."""

    id: str
    index: int
    polygon: Polygon
    sample: Point2
    bounded: bool
    encloses: tuple[str, ...]
    hole_count: int = 0
    #: Distance from ``sample`` to the nearest beam, wall or obstacle.
    clearance: float = 0.0

    @property
    def area(self) -> float:
        """Area of the region (``inf`` for a region reaching infinity)."""
        return float(self.polygon.area) if self.bounded else math.inf

    @property
    def simply_connected(self) -> bool:
        """Whether every loop in the region can be shrunk to a point within it."""
        return self.hole_count == 0


@dataclass(frozen=True, slots=True)
class Interval:
    """A 1-cell: a maximal piece of one beam between crossing points and ends.

    ``start → end`` runs the same way as the beam's ``p → q``; ``right`` and ``left`` are the
    indices of the regions on either side.
    """

    id: str
    beam: str
    label: str
    directed: bool
    start: Point2
    end: Point2
    right: int
    left: int

    @property
    def midpoint(self) -> Point2:
        return ((self.start[0] + self.end[0]) / 2, (self.start[1] + self.end[1]) / 2)


class Regions(Sequence[Region]):
    """The regions of a decomposition, held as arrays; a :class:`Region` is built the first time
    it is asked for (and then kept, so that each region is one object).

    Arrays, parallel and read-only: ``polygon`` (shapely polygons), ``sample`` (``(n, 2)``),
    ``bounded``, ``clearance``; ``encloses`` and ``hole_count`` map the indices of the few
    regions with holes to their values.
    """

    __slots__ = ("_built", "bounded", "clearance", "encloses", "hole_count", "polygon", "sample")

    def __init__(self, polygon: np.ndarray, sample: np.ndarray, bounded: np.ndarray,
                 clearance: np.ndarray, encloses: dict[int, tuple[str, ...]],
                 hole_count: dict[int, int]) -> None:
        self.polygon = polygon
        self.polygon.flags.writeable = False
        self.sample = _frozen(sample, np.float64).reshape(-1, 2)
        self.bounded = _frozen(bounded, np.bool_)
        self.clearance = _frozen(clearance, np.float64)
        self.encloses = encloses
        self.hole_count = hole_count
        self._built: list[Region | None] = [None] * len(polygon)

    def __len__(self) -> int:
        return len(self.polygon)

    @overload
    def __getitem__(self, k: SupportsIndex) -> Region: ...

    @overload
    def __getitem__(self, k: slice) -> tuple[Region, ...]: ...

    def __getitem__(self, k: SupportsIndex | slice) -> Region | tuple[Region, ...]:
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        i = operator.index(k)
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"region index {i} out of range ({n} regions)")
        i %= n
        region = self._built[i]
        if region is None:
            x, y = self.sample[i].tolist()
            region = Region(id=f"r{i + 1}", index=i, polygon=self.polygon[i], sample=(x, y),
                            bounded=bool(self.bounded[i]), encloses=self.encloses.get(i, ()),
                            hole_count=self.hole_count.get(i, 0),
                            clearance=float(self.clearance[i]))
            self._built[i] = region
        return region

    def __iter__(self) -> Iterator[Region]:
        return (self[i] for i in range(len(self)))

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Regions | tuple | list):
            return tuple(self) == tuple(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<{len(self)} regions>"


class Intervals(Sequence[Interval]):
    """The intervals of a decomposition, held as arrays; an :class:`Interval` is built when one
    is asked for.

    A plan of 20,000 beams has some 200,000 intervals, and most uses (``G``, sample points,
    the simulator) want their arrays, not an object per interval. The arrays are read-only and
    parallel: ``beam_index`` (into the environment's beams), ``start`` and ``end`` (``(n, 2)``),
    ``right`` and ``left`` (region indices), ``rank`` (position along the beam).
    """

    __slots__ = ("_beams", "_built", "beam_index", "end", "left", "rank", "right", "start")

    def __init__(self, beams: tuple[Beam, ...], beam_index: np.ndarray, start: np.ndarray,
                 end: np.ndarray, right: np.ndarray, left: np.ndarray, rank: np.ndarray) -> None:
        self._beams = beams
        self._built: tuple[Interval, ...] | None = None
        self.beam_index = _frozen(beam_index, np.int64)
        self.start = _frozen(start, np.float64).reshape(-1, 2)
        self.end = _frozen(end, np.float64).reshape(-1, 2)
        self.right = _frozen(right, np.int64)
        self.left = _frozen(left, np.int64)
        self.rank = _frozen(rank, np.int64)

    def __len__(self) -> int:
        return len(self.beam_index)

    @overload
    def __getitem__(self, k: SupportsIndex) -> Interval: ...

    @overload
    def __getitem__(self, k: slice) -> tuple[Interval, ...]: ...

    def __getitem__(self, k: SupportsIndex | slice) -> Interval | tuple[Interval, ...]:
        if isinstance(k, slice):
            return self._all()[k]
        i = operator.index(k)
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"interval index {i} out of range ({n} intervals)")
        i %= n
        if self._built is not None:
            return self._built[i]
        b = self._beams[int(self.beam_index[i])]
        (x0, y0), (x1, y1) = self.start[i].tolist(), self.end[i].tolist()
        return Interval(id=f"{b.id}.{int(self.rank[i])}", beam=b.id, label=b.label,
                        directed=b.directed, start=(x0, y0), end=(x1, y1),
                        right=int(self.right[i]), left=int(self.left[i]))

    def __iter__(self) -> Iterator[Interval]:
        return iter(self._all())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Intervals | tuple | list):
            return self._all() == tuple(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<{len(self)} intervals>"

    def _all(self) -> tuple[Interval, ...]:
        """Every interval as an object, built once, on the first walk over them all."""
        if self._built is None:
            beams = [self._beams[i] for i in self.beam_index.tolist()]
            self._built = tuple(
                Interval(id=f"{b.id}.{kk}", beam=b.id, label=b.label, directed=b.directed,
                         start=(x0, y0), end=(x1, y1), right=r, left=lft)
                for b, (x0, y0), (x1, y1), r, lft, kk in zip(
                    beams, self.start.tolist(), self.end.tolist(), self.right.tolist(),
                    self.left.tolist(), self.rank.tolist(), strict=True))
        return self._built


def _frozen(a: np.ndarray, dtype: type) -> np.ndarray:
    out: np.ndarray = np.array(a, dtype=dtype)
    out.flags.writeable = False
    return out
