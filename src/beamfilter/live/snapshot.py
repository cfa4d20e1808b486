"""What a view of a live run reads: the watcher's snapshot, a typed value with a JSON form.

:meth:`beamfilter.live.watcher.Watcher.snapshot` returns a :class:`Snapshot`: frozen,
keyword-only, one typed field per thing a view shows, with a few small values nested in it
(:class:`Gap`, :class:`LatestEvent`, :class:`RejectedInput`, :class:`ImpossibleEvent`).
:meth:`Snapshot.to_json` gives the JSON object the dashboard (``/api/state``, docs/live.md), the
MQTT publisher and the terminal view have always read: same keys, same order, same values.

Two parts stay JSON objects inside the value, since their keys are not the watcher's to fix:
``extras`` (the answers of optional parts: several bodies, homotopy; see
:mod:`beamfilter.live.answers`) and ``devices`` (one entry per mapped smart-home device, as the
device source reports it; docs/smart-home.md). Both are left out of the JSON when absent.

Examples
--------
>>> gap = Gap(source="door", first=3, last=4, detected=1.5)
>>> gap.to_json()
{'source': 'door', 'first': 3, 'last': 4, 'detected': 1.5}
>>> gap == Gap(source="door", first=3, last=4, detected=1.5)
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

__all__ = ["Gap", "ImpossibleEvent", "LatestEvent", "RejectedInput", "Snapshot"]


@dataclass(frozen=True, kw_only=True, slots=True)
class Gap:
    """A run of seqs a source skipped: events never received (``first`` .. ``last``), found at
    ``detected`` (seconds since the epoch)."""

    source: str
    first: int
    last: int
    detected: float

    def to_json(self) -> dict[str, Any]:
        return {"source": self.source, "first": self.first, "last": self.last,
                "detected": self.detected}


@dataclass(frozen=True, kw_only=True, slots=True)
class ImpossibleEvent:
    """An event no possible region allowed: the ``index``-th applied (from 0), its id in the
    state file (``None`` when it was not logged), its observation and the regions possible
    just before it."""

    index: int
    id: int | None
    observation: str
    before: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "id": self.id, "observation": self.observation,
                "before": list(self.before)}


@dataclass(frozen=True, kw_only=True, slots=True)
class LatestEvent:
    """One of the latest applied events. ``possible`` is the set of regions possible after it,
    ``None`` for events read back from the state file after a restart (the file does not keep
    it; the JSON then has no ``possible`` key)."""

    id: int
    source: str | None
    seq: int | None
    observation: str
    label: str
    dir: int | None
    t: float | None
    received: float
    position: str
    flag: str | None
    possible: tuple[str, ...] | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "id": self.id, "source": self.source, "seq": self.seq,
            "observation": self.observation, "label": self.label, "dir": self.dir,
            "t": self.t, "received": self.received, "position": self.position,
            "flag": self.flag}
        if self.possible is not None:
            out["possible"] = list(self.possible)
        return out


@dataclass(frozen=True, kw_only=True, slots=True)
class RejectedInput:
    """Input that was not applied, as a view lists it. ``id`` is its row in the state file,
    ``None`` for input rejected since the watcher started (the JSON then has no ``id`` key);
    ``count`` is how many inputs it stands for (a run of garbage bytes is one)."""

    id: int | None = None
    source: str
    position: str
    raw: str
    reason: str
    received: float
    count: int

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {} if self.id is None else {"id": self.id}
        out.update(source=self.source, position=self.position, raw=self.raw,
                   reason=self.reason, received=self.received, count=self.count)
        return out


def _frozen_map(data: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(data))


@dataclass(frozen=True, kw_only=True, slots=True)
class Snapshot:
    """Everything a view of a live run shows (docs/live.md, "The dashboard").

    Compares by value. It is not hashable: ``source_stats``, ``extras`` and ``devices`` are
    read-only mappings.

    Attributes
    ----------
    version
        Grows by one with every change a view should show (see ``Watcher.wait_change``).
    source, source_stats, source_status, finished
        The source's name (without a password), its counters, its connection status (``None``
        for sources without one) and whether it can yield nothing more.
    events, rejected, duplicates, replayed, held
        Accepted events (in the state file), rejected inputs, copies ignored, events re-applied
        on start, events held back waiting for the ones before them.
    gaps, gaps_total, quarantined
        The latest gaps (at most 20) and how many in all; events in quarantine.
    possible, regions
        The regions possible now, and every region of the environment.
    sequences, sequences_text, sequences_digits
        The number of possible region sequences: exact text while short (else ``None``), the
        text a person reads (``"1.2e+345"``), its number of digits (``None``: not counted).
    consistent, impossible, impossible_events, segment_start, policy
        Whether no event was impossible, how many were, the latest of them (at most 20), the
        event the filter restarted at (policy ``reset``) and the policy.
    latest, latest_rejected
        The latest applied events (at most 50) and rejected inputs (at most 20), oldest first.
    rate, started
        Events per second lately; when the watcher started (seconds since the epoch).
    extras
        Answers of the optional parts (``None``: none enabled).
    devices
        Smart-home devices of the source (``None``: not a device source).
    """

    version: int
    source: str
    source_stats: Mapping[str, int]
    source_status: str | None
    finished: bool
    events: int
    rejected: int
    duplicates: int
    replayed: int
    held: int
    gaps: tuple[Gap, ...]
    gaps_total: int
    quarantined: int
    possible: tuple[str, ...]
    sequences: str | None
    sequences_text: str
    sequences_digits: int | None
    consistent: bool
    impossible: int
    impossible_events: tuple[ImpossibleEvent, ...]
    segment_start: int
    policy: str
    latest: tuple[LatestEvent, ...]
    latest_rejected: tuple[RejectedInput, ...]
    rate: float
    started: float
    regions: tuple[str, ...]
    extras: Mapping[str, str] | None = None
    devices: tuple[Mapping[str, Any], ...] | None = None

    def __post_init__(self) -> None:
        # read-only copies: a view must not change what another view is shown
        object.__setattr__(self, "source_stats", _frozen_map(self.source_stats))
        if self.extras is not None:
            object.__setattr__(self, "extras", _frozen_map(self.extras))
        if self.devices is not None:
            object.__setattr__(self, "devices", tuple(_frozen_map(d) for d in self.devices))

    def with_extras(self, extras: Mapping[str, str]) -> Snapshot:
        """A copy with ``extras`` (the watcher adds the optional parts' answers last)."""
        return replace(self, extras=extras)

    def with_devices(self, devices: Sequence[Mapping[str, Any]]) -> Snapshot:
        """A copy with the device source's ``devices``."""
        return replace(self, devices=tuple(devices))

    def to_json(self) -> dict[str, Any]:
        """The JSON object views read (keys in this order; ``extras`` and ``devices`` only when
        present)."""
        out: dict[str, Any] = {
            "version": self.version,
            "source": self.source,
            "source_stats": dict(self.source_stats),
            "source_status": self.source_status,
            "finished": self.finished,
            "events": self.events,
            "rejected": self.rejected,
            "duplicates": self.duplicates,
            "replayed": self.replayed,
            "held": self.held,
            "gaps": [g.to_json() for g in self.gaps],
            "gaps_total": self.gaps_total,
            "quarantined": self.quarantined,
            "possible": list(self.possible),
            "sequences": self.sequences,
            "sequences_text": self.sequences_text,
            "sequences_digits": self.sequences_digits,
            "consistent": self.consistent,
            "impossible": self.impossible,
            "impossible_events": [e.to_json() for e in self.impossible_events],
            "segment_start": self.segment_start,
            "policy": self.policy,
            "latest": [e.to_json() for e in self.latest],
            "latest_rejected": [r.to_json() for r in self.latest_rejected],
            "rate": self.rate,
            "started": self.started,
            "regions": list(self.regions),
        }
        if self.extras is not None:
            out["extras"] = dict(self.extras)
        if self.devices is not None:
            out["devices"] = [dict(d) for d in self.devices]
        return out

