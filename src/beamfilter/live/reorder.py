"""Per-source ``seq`` order for the watcher: reordering, gaps, late events and quarantine.

The rule (docs/live.md, "Late events, gaps and quarantine"), per source, with ``next`` the seq
after the source's last logged event:

- an event with ``seq == next`` goes on at once;
- an event with ``next < seq <= next + max_jump`` waits up to ``window`` seconds for the ones
  before it; when the wait is over the held events go on in order and the seqs still missing are
  a *gap* (recorded with the source, the first and the last missing seq);
- an event with ``seq > next + max_jump`` is an *implausible jump*: one stray or forged message
  (``"seq": 1000000``) must not move the source on, or every genuine event after it would be late.
  It is held apart, as a suspect. When ``confirm`` suspects close together (each within
  ``max_jump`` of the first) arrive and no plausible event of the source came since the first of
  them, the source really jumped (a broker lost its queue): the suspects go on and the jump is a
  gap. When a plausible event arrives instead, or the suspects wait longer than
  ``max(window, jump_wait)``, they go to *quarantine*: stored with their reason, never applied,
  shown to the operator;
- an event with ``seq < next`` is *late*: dropped as a copy when it is logged already, else
  rejected as late (its successors are applied; the filter cannot take it back).

A source seen for the first time may start anywhere (a device that was counting before the
watcher started): its first seq is trusted, and where it starts is not a gap.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass

from beamfilter.io.sources.base import Item, Received, Rejected

__all__ = ["Reorderer"]

#: A jump of more than this many seqs needs confirmation (see the module docstring).
MAX_JUMP = 1000
#: How many suspects close together confirm a jump.
CONFIRM = 3
#: Seconds suspects wait for confirmation at least.
JUMP_WAIT = 2.0


@dataclass
class _Suspects:
    """The implausible jumps of one source waiting for confirmation."""

    items: list[Received]
    since: float  # receipt time of the first
    order: int  # arrival number of the first


class Reorderer:
    """Put each source's events back in ``seq`` order when they arrive out of order.

    MQTT reorders in practice: after a reconnect a publisher sends its new messages and the ones
    it queued while disconnected in either order, and a broker redelivers unacknowledged
    messages after newer ones. The module docstring gives the rule. Events without ``seq``,
    events numbered by their line in a file, and all events when ``window`` is 0 pass straight
    through. After each :meth:`order`, :attr:`new_gaps` and :attr:`quarantined` hold what it
    found, for the watcher to store with the batch.

    Examples
    --------
    >>> r = Reorderer(10.0, lambda source: None)
    >>> from beamfilter.io.logs import Event
    >>> rx = lambda seq: Received(Event("a", seq=seq, source="s"), 0.0, f"#{seq}")
    >>> [i.event.seq for i in r.order([rx(0), rx(2), rx(3)], now=1.0)], r.held
    ([0], 2)
    >>> [i.event.seq for i in r.order([rx(1)], now=1.0)], r.held
    ([1, 2, 3], 0)
    >>> [i.event.seq for i in r.order([rx(7), rx(6)], now=1.0)], r.gaps
    ([], 0)
    >>> [i.event.seq for i in r.order([], now=11.0)], r.new_gaps   # the wait is over: 4, 5 missing
    ([6, 7], [('s', 4, 5)])
    >>> [i.event.seq for i in r.order([rx(10**6), rx(8)], now=12.0)]   # a stray jump
    [8]
    >>> [(i.event.seq, why[:17]) for i, why in r.quarantined]
    [(1000000, 'implausible jump:')]
    >>> late = Reorderer(10.0, lambda source: None)   # a source that was at 500 already
    >>> [i.event.seq for i in late.order([rx(501), rx(500)], now=1.0) + late.order([], now=12.0)]
    [500, 501]
    >>> late.gaps
    0
    """

    def __init__(self, window: float, last_seq: Callable[[str], int | None], *,
                 max_jump: int = MAX_JUMP, confirm: int = CONFIRM,
                 jump_wait: float = JUMP_WAIT) -> None:
        self.window = window
        self.last_seq = last_seq
        self.max_jump = max_jump
        self.confirm = max(1, confirm)
        self.jump_wait = max(window, jump_wait)
        self.expected: dict[str, int] = {}
        self.pending: dict[str, list[tuple[int, int, Received]]] = {}
        # per source, the receipt times of the held events as a heap (lazily pruned of released
        # ones), so the oldest is found in O(log n) instead of a scan of everything held
        self._arrivals: dict[str, list[tuple[float, int]]] = {}
        self._released: set[int] = set()
        self._suspects: dict[str, _Suspects] = {}
        self._plausible: dict[str, int] = {}  # arrival number of a source's last plausible event
        self.gaps = 0
        #: Gaps found by the last :meth:`order`: ``(source, first missing, last missing)``.
        self.new_gaps: list[tuple[str, int, int]] = []
        #: Events the last :meth:`order` put in quarantine, with the reason.
        self.quarantined: list[tuple[Received, str]] = []
        self._n = 0
        self._late: set[int] = set()
        self._fresh: set[str] = set()  # sources never logged, none of whose events went on yet

    @property
    def held(self) -> int:
        """Events held back: waiting for their predecessors, or suspects of a jump."""
        return (sum(len(h) for h in self.pending.values())
                + sum(len(s.items) for s in self._suspects.values()))

    def is_late(self, item: Item) -> bool:
        """Whether the last :meth:`order` released ``item`` below its source's next ``seq``."""
        return id(item) in self._late

    def _expected(self, source: str) -> int:
        if source not in self.expected:
            last = self.last_seq(source)
            self.expected[source] = 0 if last is None else last + 1
            if last is None:
                self._fresh.add(source)
        return self.expected[source]

    def order(self, items: list[Item], *, flush: bool = False,
              now: float | None = None) -> list[Item]:
        """The items that may go on now, in order (the rest is held back)."""
        self._late = set()
        self.new_gaps = []
        self.quarantined = []
        if self.window <= 0 and not self.pending and not self._suspects:
            return items
        t = time.time() if now is None else now
        out: list[Item] = []
        for item in items:
            if (isinstance(item, Rejected) or item.event.seq is None or item.numbered
                    or self.window <= 0):
                out.append(item)
                continue
            source = item.event.source or ""
            seq = item.event.seq
            expected = self._expected(source)
            if seq < expected:
                self._late.add(id(item))
                out.append(item)
                continue
            n = self._n
            self._n += 1
            if seq > expected + self.max_jump and source not in self._fresh:
                self._suspect(source, item, n)
                continue
            self._plausible[source] = n
            heapq.heappush(self.pending.setdefault(source, []), (seq, n, item))
            heapq.heappush(self._arrivals.setdefault(source, []), (item.received, n))
            # released at once when it is the next one: events without seq that follow in the
            # batch keep their place after it
            self._release(source, out, flush, t)
        for source in list(self._suspects):
            self._judge(source, out, flush, t)
        for source in list(self.pending):
            self._release(source, out, flush, t)
        return out

    def _suspect(self, source: str, item: Received, n: int) -> None:
        held = self._suspects.get(source)
        if held is None:
            self._suspects[source] = _Suspects([item], item.received, n)
            return
        assert item.event.seq is not None
        first = min(s.event.seq or 0 for s in held.items)
        if abs(item.event.seq - first) <= self.max_jump:
            held.items.append(item)
        else:  # far from the others too: it cannot confirm them, nor they it
            self.quarantined.append((item, self._why(source, item)))

    def _why(self, source: str, item: Received) -> str:
        return (f"implausible jump: seq {item.event.seq} is more than {self.max_jump} ahead of "
                f"the next seq {self.expected.get(source)} of {source!r}, and no later event "
                "confirmed it")

    def _judge(self, source: str, out: list[Item], flush: bool, t: float) -> None:
        """Confirm the suspects of ``source`` as a real jump, quarantine them, or let them wait."""
        held = self._suspects[source]
        contradicted = self._plausible.get(source, -1) > held.order
        if not contradicted and len(held.items) >= self.confirm:
            del self._suspects[source]
            self._release(source, out, True, t)  # what waited below the jump goes on first
            first = min(s.event.seq or 0 for s in held.items)
            expected = self.expected[source]
            if first > expected:  # the source really jumped: what it skipped is a gap
                self.new_gaps.append((source, expected, first - 1))
                self.gaps += 1
                self.expected[source] = first
            for s in held.items:
                n = self._n
                self._n += 1
                heapq.heappush(self.pending.setdefault(source, []), (s.event.seq or 0, n, s))
                heapq.heappush(self._arrivals.setdefault(source, []), (s.received, n))
            self._release(source, out, flush, t)
        elif contradicted or flush or t - held.since >= self.jump_wait:
            del self._suspects[source]
            self.quarantined.extend((s, self._why(source, s)) for s in held.items)

    def _release(self, source: str, out: list[Item], flush: bool, t: float) -> None:
        heap = self.pending.get(source)
        if not heap:
            return
        while heap:
            seq, n, item = heap[0]
            expected = self.expected[source]
            if seq < expected:  # a second copy of something held: let the store drop it
                heapq.heappop(heap)
                self._released.add(n)
                out.append(item)
            elif seq == expected or flush or t - self._oldest(source) >= self.window:
                if seq > expected and source not in self._fresh:
                    self.gaps += 1
                    self.new_gaps.append((source, expected, seq - 1))
                self._fresh.discard(source)
                heapq.heappop(heap)
                self._released.add(n)
                out.append(item)
                self.expected[source] = seq + 1
            else:
                break
        if not heap:
            del self.pending[source]
            for _, n in self._arrivals.pop(source, ()):
                self._released.discard(n)

    def _oldest(self, source: str) -> float:
        """The receipt time of the oldest event of ``source`` still held."""
        arrivals = self._arrivals[source]
        while arrivals[0][1] in self._released:
            self._released.discard(heapq.heappop(arrivals)[1])
        return arrivals[0][0]
