"""What a view of a live run reads: the watcher's snapshot, as a typed dictionary.

A :class:`Snapshot` is plain JSON-ready data (the dashboard sends it as it is), so it is a
``TypedDict`` rather than a class of its own: every key is named and typed here, and mypy checks
the views that read it, while the wire format stays a JSON object. ``extras`` holds the answers
of optional parts (several bodies, homotopy; see :mod:`beamfilter.live.answers`) and of the
dashboard's own hooks.
"""

from __future__ import annotations

from typing import Any, NotRequired, TypedDict

__all__ = ["Gap", "Snapshot"]


class Gap(TypedDict):
    """A run of seqs a source skipped: events never received."""

    source: str
    first: int
    last: int
    detected: float


class Snapshot(TypedDict):
    """:meth:`beamfilter.live.watcher.Watcher.snapshot` (see docs/live.md)."""

    version: int
    source: str
    source_stats: dict[str, int]
    source_status: str | None
    finished: bool
    events: int
    rejected: int
    duplicates: int
    replayed: int
    held: int
    gaps: list[Gap]
    gaps_total: int
    quarantined: int
    possible: list[str]
    sequences: str | None
    sequences_text: str
    sequences_digits: int | None
    consistent: bool
    impossible: int
    impossible_events: list[dict[str, Any]]
    segment_start: int
    policy: str
    latest: list[dict[str, Any]]
    latest_rejected: list[dict[str, Any]]
    rate: float
    started: float
    regions: list[str]
    extras: NotRequired[dict[str, Any]]
    #: smart-home device sources (docs/smart-home.md): one entry per mapped device
    devices: NotRequired[list[dict[str, Any]]]
    title: NotRequired[str]
