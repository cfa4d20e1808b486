"""The information state of a live run: the region filter plus a policy for impossible events.

A live stream can contain an event that no possible region allows (a missed crossing, a beam that
fired without a body, a bounce without bounce tolerance). A :class:`Tracker` never dies on one.
It flags the event and applies the run's *policy*:

``reset`` (the default)
    Restart from "anywhere": the state becomes the regions reachable from *any* region by that
    observation (the body has just crossed a beam reporting it, so it is on the far side of one).
    The count of possible region sequences restarts there as well.
``skip``
    Treat the event as a sensor glitch: keep the state from before it, as if it had not been
    received (it stays in the log, flagged).

Either way the run is no longer *consistent* (``consistent`` is false from the first impossible
event on), and the flagged events are listed. The tracker's state is a small JSON value
(:meth:`Tracker.checkpoint`), so that the watcher can save it and resume exactly.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from beamfilter.errors import TrackerError
from beamfilter.filters.counting import SequenceCounter
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.region_set import RegionSet
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.live.counts import decimal_text
from beamfilter.live.snapshot import ImpossibleEvent
from beamfilter.observation import Observation

__all__ = ["POLICIES", "Step", "Tracker"]

POLICIES = ("reset", "skip")
_KEEP_IMPOSSIBLE = 200


@dataclass(frozen=True, slots=True)
class Step:
    """What one applied event did: the new state, and whether the event was impossible."""

    possible: RegionSet
    impossible: bool


def _counter(graph: RegionGraph, start: RegionSet, bounce: bool | frozenset[str],
             counts: list[int] | None = None) -> SequenceCounter:
    """A :class:`~beamfilter.filters.counting.SequenceCounter` from ``start``, or resumed from
    per-region ``counts`` saved in a checkpoint."""
    if counts is not None:
        return SequenceCounter.from_counts(graph, {u: c for u, c in enumerate(counts) if c},
                                           bounce=bounce)
    return SequenceCounter(graph, start.indices, bounce=bounce)


def _counts_of(counter: SequenceCounter, m: int) -> list[int]:
    per_id = counter.counts
    ids = counter.graph.region_ids
    return [per_id.get(ids[u], 0) for u in range(m)]


class Tracker:
    """Region filter + impossible-event policy + count of possible region sequences.

    Parameters
    ----------
    graph
        The region graph.
    initial
        Region ids the body may start in (default: every region).
    bounce
        Bounce tolerance (docs/filters.md).
    policy
        ``"reset"`` or ``"skip"`` (see the module docstring).
    count
        Keep the number of possible region sequences (exact Python integers; costs a little per
        event, so it can be turned off for very fast streams).

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.plan import Plan
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),
    ...                          Beam("b", (4, 0), (4, 2), label="b")))
    >>> t = Tracker(Plan(env).graph, ["r1"])
    >>> t.apply(Observation("a")).possible.ids, t.sequences
    (('r2',), 1)
    >>> step = t.apply(Observation("a"))       # fine: back to r1
    >>> step = t.apply(Observation("b"))       # impossible from r1: reset
    >>> step.impossible, step.possible.ids, t.consistent
    (True, ('r2', 'r3'), False)
    """

    def __init__(self, graph: RegionGraph, initial: Iterable[str] | None = None, *,
                 bounce: bool | frozenset[str] = False, policy: str = "reset",
                 count: bool = True) -> None:
        if policy not in POLICIES:
            raise TrackerError(f"unknown policy {policy!r} for impossible events "
                               f"(known: {', '.join(POLICIES)})")
        self.graph = graph
        self.bounce = bounce
        self.policy = policy
        self.initial_ids = None if initial is None else tuple(initial)
        self.filter = RegionFilter(graph, self.initial_ids, bounce=bounce)
        self.anywhere = RegionFilter(graph, None, bounce=bounce)
        self.state: RegionSet = self.filter.initial
        self.applied = 0
        self.impossible = 0
        self.impossible_events: deque[ImpossibleEvent] = deque(maxlen=_KEEP_IMPOSSIBLE)
        self.segment_start = 0
        self.count = count
        self._counter = _counter(graph, self.state, bounce) if count else None
        self._codes = dict(graph.code)

    @property
    def consistent(self) -> bool:
        """No impossible event so far."""
        return self.impossible == 0

    @property
    def sequences(self) -> int | None:
        """Possible region sequences since the start (or the last reset); ``None`` if not kept."""
        return None if self._counter is None else self._counter.count

    def apply(self, observation: Observation, event_id: int | None = None) -> Step:
        """Apply one observation; an impossible one is flagged and handled by the policy."""
        code = self._codes[observation]
        nxt = self.filter.update(self.state, code)
        index = self.applied
        self.applied += 1
        if nxt:
            self.state = nxt
            if self._counter is not None:
                self._counter.update(code)
            return Step(nxt, False)
        self.impossible += 1
        self.impossible_events.append(ImpossibleEvent(index=index, id=event_id,
                                                      observation=str(observation),
                                                      before=self.state.ids))
        if self.policy == "reset":
            self.state = self.anywhere.update(self.anywhere.initial, code)
            self.segment_start = self.applied
            if self._counter is not None:
                self._counter = _counter(self.graph, self.state, self.bounce)
        return Step(self.state, True)

    def checkpoint(self) -> dict[str, Any]:
        """The tracker's state as JSON (restore with :meth:`restore`)."""
        return {
            "possible": list(self.state.ids),
            "applied": self.applied,
            "impossible": self.impossible,
            "impossible_events": [e.to_json() for e in self.impossible_events],
            "segment_start": self.segment_start,
            # hex: exact at any size, where decimal str() stops at 4300 digits
            "counts": None if self._counter is None else [
                hex(c) for c in _counts_of(self._counter, self.graph.n_regions)],
        }

    def restore(self, data: dict[str, Any]) -> None:
        """Load a :meth:`checkpoint` of a tracker over the same graph and settings."""
        try:
            state = RegionSet.of(data["possible"])
            if state.mask >> self.graph.n_regions:
                raise TrackerError("the checkpoint names regions this environment lacks")
            self.state = state
            self.applied = int(data["applied"])
            self.impossible = int(data["impossible"])
            self.impossible_events = deque(
                map(_impossible_event, data.get("impossible_events", ())),
                maxlen=_KEEP_IMPOSSIBLE)
            self.segment_start = int(data.get("segment_start", 0))
            counts = data.get("counts")
            if self.count:
                if counts is not None and len(counts) == self.graph.n_regions:
                    self._counter = _counter(self.graph, self.state, self.bounce,
                                             [int(c, 0) for c in counts])
                else:
                    # a checkpoint written without counting: count again from here
                    self._counter = _counter(self.graph, self.state, self.bounce)
                    self.segment_start = self.applied
        except (KeyError, TypeError, ValueError) as exc:
            raise TrackerError(f"unreadable checkpoint ({exc})") from exc

    def summary(self) -> dict[str, Any]:
        """``possible``, ``sequences``, ``consistent``, ``impossible`` and ``applied``."""
        seq = self.sequences
        return {
            "possible": list(self.state.ids),
            "sequences": None if seq is None else decimal_text(seq),
            "consistent": self.consistent,
            "impossible": self.impossible,
            "applied": self.applied,
            "segment_start": self.segment_start,
        }


def _impossible_event(data: dict[str, Any]) -> ImpossibleEvent:
    """An :class:`ImpossibleEvent` read back from a checkpoint (``KeyError``, ``TypeError`` or
    ``ValueError``, which :meth:`Tracker.restore` reports, when it is not one)."""
    event_id, before = data["id"], data["before"]
    if not isinstance(before, list) or not all(isinstance(r, str) for r in before):
        raise TypeError(f"'before' must be a list of region ids, got {before!r:.40}")
    return ImpossibleEvent(index=int(data["index"]),
                           id=None if event_id is None else int(event_id),
                           observation=str(data["observation"]), before=tuple(before))
