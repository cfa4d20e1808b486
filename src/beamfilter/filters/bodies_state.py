"""The information states of several bodies (docs/bodies.md): sets of configurations.

A :class:`BodiesState` holds the configurations the bodies may be in as one sorted ``int64``
array of codes of a :mod:`~beamfilter.graph.products` product, never as a Python object per
configuration; a :class:`BodiesRun` is the states of one word. The filter that steps them is
:class:`~beamfilter.filters.bodies.BodiesFilter`; the initial-state specs it reads
(:data:`ANY`, :data:`TOGETHER`, assignments, occupancies) are named here, beside the states they
describe.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final, TypeAlias

import numpy as np

from beamfilter.errors import BodiesSpecError, BodiesValueError, InconsistentWordError
from beamfilter.graph.products import BodyProduct, Codes
from beamfilter.observation import Word

__all__ = ["ANY", "TOGETHER", "BodiesRun", "BodiesState", "InitialSpec"]

ANY: Final = "any"
"""Initial spec: every configuration."""
TOGETHER: Final = "together"
"""Initial spec: every body in one region, any region."""

RegionSpec: TypeAlias = str | int

_SHOW: Final = 6  # configurations shown by str() before "…"


class BodiesState:
    """A set of configurations of the bodies: an information state of :class:`BodiesFilter`.

    Immutable and hashable (two states are equal when they hold the same configurations of the
    same product), so it can key the breadth-first search of a question filter.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.filters.bodies import BodiesFilter
    >>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2, labelled=True)
    >>> s = bodies.step(bodies.initial("r1,r1"), "b")
    >>> len(s), s.assignments(), ("r2", "r1") in s
    (2, [('r1', 'r2'), ('r2', 'r1')], True)
    >>> print(s)
    {(r1, r2), (r2, r1)}
    """

    __slots__ = ("_hash", "codes", "product")

    def __init__(self, product: BodyProduct, codes: Codes) -> None:
        arr = np.array(codes, dtype=np.int64)
        arr.setflags(write=False)
        self.product = product
        self.codes = arr
        self._hash = hash((product.labelled, product.n_bodies, arr.tobytes()))

    # -- value semantics ------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BodiesState):
            return NotImplemented
        return (self._hash == other._hash and self.product.graph is other.product.graph
                and self.product.labelled == other.product.labelled
                and self.product.n_bodies == other.product.n_bodies
                and np.array_equal(self.codes, other.codes))

    def __hash__(self) -> int:
        return self._hash

    def __len__(self) -> int:
        return len(self.codes)

    def __repr__(self) -> str:
        kind = "assignments" if self.labelled else "occupancies"
        return f"BodiesState({len(self)} {kind}: {self})"

    def __str__(self) -> str:
        items = [self._format_row(r) for r in self.product.decode(self.codes[:_SHOW])]
        more = f", … ({len(self)} in all)" if len(self) > _SHOW else ""
        return "{" + ", ".join(items) + more + "}"

    def _format_row(self, row: np.ndarray) -> str:
        ids = self.region_ids
        if self.labelled:
            return "(" + ", ".join(ids[int(r)] for r in row) + ")"
        # unlabelled: the multiset of regions, e.g. r1*2+r3
        parts = []
        for r, group in itertools.groupby(int(x) for x in row):
            k = len(list(group))
            parts.append(ids[r] if k == 1 else f"{ids[r]}*{k}")
        return "+".join(parts)

    # -- queries --------------------------------------------------------------------------------

    @property
    def labelled(self) -> bool:
        return self.product.labelled

    @property
    def n_bodies(self) -> int:
        return self.product.n_bodies

    @property
    def region_ids(self) -> tuple[str, ...]:
        return self.product.graph.region_ids

    def rows(self) -> np.ndarray:
        """Region indices, one row per configuration and one column per body.

        For unlabelled bodies each row is the sorted multiset of the bodies' regions.
        """
        return self.product.decode(self.codes)

    def counts(self) -> np.ndarray:
        """Occupancy vectors, one row per configuration (``len(self) × m``)."""
        return self.product.counts(self.codes)

    def assignments(self) -> list[tuple[str, ...]]:
        """The configurations as tuples of region ids (sorted multisets when unlabelled)."""
        ids = self.region_ids
        return [tuple(ids[int(r)] for r in row) for row in self.rows()]

    def occupancies(self) -> list[dict[str, int]]:
        """The distinct occupancy vectors, as ``{region id: count}`` of the occupied regions."""
        ids = self.region_ids
        seen: dict[tuple[int, ...], None] = {}
        for row in self.counts().tolist():
            seen.setdefault(tuple(row), None)
        return [{ids[j]: c for j, c in enumerate(row) if c} for row in seen]

    def possible_regions(self, body: int | None = None) -> tuple[str, ...]:
        """Regions some body (or the given labelled body) may be in, in region order."""
        rows = self.rows()
        if body is not None:
            if not self.labelled:
                raise BodiesValueError("unlabelled bodies have no identity; omit the body index")
            if not 0 <= body < self.n_bodies:
                raise BodiesValueError(f"body {body} is out of range 0..{self.n_bodies - 1}")
            rows = rows[:, body]
        ids = self.region_ids
        return tuple(ids[int(r)] for r in np.unique(rows))

    def __contains__(self, item: object) -> bool:
        """An assignment (sequence of region ids or indices) or an occupancy (mapping)."""
        product = self.product
        try:
            if isinstance(item, Mapping):
                counts = occupancy_counts(product, item, item)
                target = np.asarray(counts, dtype=np.int64)
                return bool((self.counts() == target).all(axis=1).any())
            if isinstance(item, str) or not isinstance(item, Sequence):
                return False
            row = [spec_region_index(product, r, item) for r in item]
            if len(row) != product.n_bodies:
                return False
            code = int(product.encode([row])[0])
        except BodiesSpecError:
            return False
        i = int(np.searchsorted(self.codes, code))
        return i < len(self.codes) and int(self.codes[i]) == code

    def to_json(self, limit: int | None = None) -> dict[str, Any]:
        """``{"labelled", "bodies", "size", "assignments" | "occupancies", "truncated"}``.

        Labelled states list assignments (one region id per body); unlabelled ones occupancies
        (``{region id: count}``). ``limit`` caps the list; ``truncated`` says whether it did.
        """
        shown = self.codes if limit is None else self.codes[:limit]
        sub = BodiesState(self.product, shown)
        doc: dict[str, Any] = {"labelled": self.labelled, "bodies": self.n_bodies,
                               "size": len(self)}
        if self.labelled:
            doc["assignments"] = [list(a) for a in sub.assignments()]
        else:
            ids = self.region_ids
            doc["occupancies"] = [{ids[j]: int(c) for j, c in enumerate(row) if c}
                                  for row in sub.counts()]
        doc["truncated"] = len(shown) < len(self)
        return doc


InitialSpec: TypeAlias = (
    str
    | BodiesState
    | Mapping[RegionSpec, int]
    | Sequence[RegionSpec]
    | Iterable[Sequence[RegionSpec] | Mapping[RegionSpec, int]]
)


@dataclass(frozen=True)
class BodiesRun:
    """The information states of a bodies filter over a word.

    ``states[0]`` is the initial state, ``states[i]`` the state after observation ``i - 1``. An
    inconsistent word's states stop at the last non-empty one: ``failed_at`` is the first
    impossible observation and ``len(states) == failed_at + 1``.
    """

    word: Word
    states: tuple[BodiesState, ...]
    consistent: bool
    failed_at: int | None

    @property
    def last_state(self) -> BodiesState:
        """The last non-empty state (the final state of a consistent word)."""
        return self.states[-1]

    @property
    def final(self) -> BodiesState:
        """The state after the whole word: empty when the word is inconsistent."""
        last = self.states[-1]
        return last if self.consistent else BodiesState(last.product, np.zeros(0, np.int64))

    def check(self) -> BodiesRun:
        """Return ``self``, or raise :class:`~beamfilter.errors.InconsistentWordError`."""
        if self.failed_at is not None:
            raise InconsistentWordError(self.failed_at, str(self.word[self.failed_at]),
                                        self.last_state)
        return self

    def to_json(self, limit: int | None = 100) -> dict[str, Any]:
        """``{"initial", "steps": [{"observation", "size"}], "final", "consistent", "failed_at",
        "last_state"}``; states as :meth:`BodiesState.to_json` (lists capped at ``limit``)."""
        steps = [{"observation": str(o), "size": len(s)}
                 for o, s in zip(self.word, self.states[1:], strict=False)]
        if self.failed_at is not None:
            steps.append({"observation": str(self.word[self.failed_at]), "size": 0})
        return {
            "initial": self.states[0].to_json(limit),
            "steps": steps,
            "final": self.final.to_json(limit),
            "consistent": self.consistent,
            "failed_at": self.failed_at,
            "last_state": {"after": len(self.states) - 1, **self.last_state.to_json(limit)},
        }


def spec_region_index(product: BodyProduct, region: object, spec: object) -> int:
    m = product.n_regions
    if isinstance(region, bool):
        raise BodiesSpecError(spec, f"{region!r} is not a region")
    if isinstance(region, int | np.integer):
        if 0 <= int(region) < m:
            return int(region)
        raise BodiesSpecError(spec, f"region index {region} is out of range 0..{m - 1}")
    if isinstance(region, str):
        token = region.strip()
        if token.startswith("r") and token[1:].isdigit() and 1 <= int(token[1:]) <= m:
            return int(token[1:]) - 1
        raise BodiesSpecError(spec, f"unknown region {token!r} (regions are r1..r{m})")
    raise BodiesSpecError(spec, f"{region!r} is not a region id")


def occupancy_counts(product: BodyProduct, item: Mapping[Any, Any], spec: object) -> list[int]:
    counts = [0] * product.n_regions
    for region, count in item.items():
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
            raise BodiesSpecError(spec, f"count {count!r} of region {region!r} is not a "
                                        "non-negative integer")
        counts[spec_region_index(product, region, spec)] += int(count)
    if sum(counts) != product.n_bodies:
        raise BodiesSpecError(spec, f"occupancy {dict(item)} holds {sum(counts)} bodies, "
                                    f"not {product.n_bodies}")
    return counts


def multiset_permutations(items: list[int]) -> Iterator[tuple[int, ...]]:
    """Distinct orderings of a sorted multiset, each once (unlike itertools.permutations)."""
    counts: dict[int, int] = {}
    for x in items:
        counts[x] = counts.get(x, 0) + 1
    values = sorted(counts)
    n = len(items)
    current: list[int] = []

    def rec() -> Iterator[tuple[int, ...]]:
        if len(current) == n:
            yield tuple(current)
            return
        for v in values:
            if counts[v]:
                counts[v] -= 1
                current.append(v)
                yield from rec()
                current.pop()
                counts[v] += 1

    return rec()
