"""Sets of regions as integer bitmasks: the region filter's information states.

A :class:`RegionSet` is immutable; bit ``i`` of its mask is region index ``i``, whose id is
``r{i+1}`` (the numbering of the decomposition, docs/environments.md).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from beamfilter.errors import FilterError, ParseError

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["RegionSet", "check_region", "mask_bits", "region_index"]


def mask_bits(mask: int) -> Iterator[int]:
    """The indices of the set bits of ``mask``, lowest first."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


@dataclass(frozen=True, slots=True)
class RegionSet:
    """An immutable set of region indices, held as an integer bitmask (bit ``i`` = region ``i``).

    Iteration yields indices in increasing order; :attr:`ids` gives the region ids ``r1 …``
    (region index ``i`` has id ``r{i+1}``, the rule of the decomposition). Membership accepts
    indices and ids.

    Examples
    --------
    >>> s = RegionSet.of([3, 0, "r2"])
    >>> s.ids, len(s), 1 in s, "r4" in s, "r3" in s
    (('r1', 'r2', 'r4'), 3, True, True, False)
    >>> list(s), s == RegionSet(0b1011), s | RegionSet.of([5])
    ([0, 1, 3], True, RegionSet('r1', 'r2', 'r4', 'r6'))
    """

    mask: int = 0

    @classmethod
    def of(cls, regions: Iterable[int | str]) -> RegionSet:
        """The set of the given region indices or ids (``"r3"``)."""
        mask = 0
        for r in regions:
            mask |= 1 << region_index(r)
        return cls(mask)

    @classmethod
    def full(cls, n: int) -> RegionSet:
        """All of regions ``0 … n-1``."""
        return cls((1 << n) - 1)

    @property
    def indices(self) -> tuple[int, ...]:
        return tuple(mask_bits(self.mask))

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(f"r{i + 1}" for i in mask_bits(self.mask))

    def __len__(self) -> int:
        return self.mask.bit_count()

    def __iter__(self) -> Iterator[int]:
        return mask_bits(self.mask)

    def __bool__(self) -> bool:
        return self.mask != 0

    def __contains__(self, region: object) -> bool:
        if isinstance(region, bool) or not isinstance(region, int | str):
            return False
        try:
            return bool(self.mask >> region_index(region) & 1)
        except FilterError:
            return False

    def __or__(self, other: RegionSet) -> RegionSet:
        return RegionSet(self.mask | other.mask)

    def __and__(self, other: RegionSet) -> RegionSet:
        return RegionSet(self.mask & other.mask)

    def __sub__(self, other: RegionSet) -> RegionSet:
        return RegionSet(self.mask & ~other.mask)

    def __le__(self, other: RegionSet) -> bool:
        return self.mask & ~other.mask == 0

    def __repr__(self) -> str:
        return "RegionSet(" + ", ".join(repr(i) for i in self.ids) + ")"

    def __str__(self) -> str:
        return "{" + ", ".join(self.ids) + "}"


def region_index(region: int | str) -> int:
    """The index of a region given by index or id (``"r3"`` is 2), or :class:`FilterError`."""
    if isinstance(region, str):
        if region.startswith("r") and region[1:].isdigit() and int(region[1:]) >= 1:
            return int(region[1:]) - 1
        raise FilterError(f"{region!r} is not a region id (r1, r2, …)")
    if isinstance(region, int | np.integer) and not isinstance(region, bool) and region >= 0:
        return int(region)
    raise FilterError(f"{region!r} is not a region index")


def check_region(graph: RegionGraph, region: str | int, position: int) -> int:
    """The index of a region of ``graph``, or :class:`ParseError` naming ``position``."""
    m = graph.n_regions
    try:
        idx = region_index(region)
    except FilterError:
        raise ParseError(position, str(region), f"not a region (regions are r1..r{m})") from None
    if idx >= m:
        raise ParseError(position, str(region), f"no such region (regions are r1..r{m})")
    return idx
