"""A live source over a plan with paired beams: each pair's two crossings become one directed one.

A plan with paired beams answers in its paired environment (docs/environments.md, "Paired beams"),
where each pair is one directed beam; the beams themselves still report their own labels.
:class:`PairedSource` wraps any source and does for a stream what
:func:`beamfilter.filters.paired.pair_word` does for a word, with the same convention: the first
member and then the second is a positive crossing of the pair (labelled as the first member), the
reverse a negative one. The combined event is the completing one (its ``seq``, ``t``, line) with the
pair's label and direction.

A stream never stops on bad input, so what ``pair_word`` refuses is reported here as rejected
input, never applied, which is exact for the filter (the body did not cross the pair):

- a *half crossing*: a member crossed and crossed again before the other one (both records);
- an *unpaired half*: a member crossed, then another beam (the half; the other beam goes on);
- a stream that ends between the two members (the half).

Events are paired in arrival order. While a half waits for its other member the source reports no
resume position, so that a restart reads that half again rather than losing it; for sources that
redeliver (MQTT) the half is not acknowledged until its pair is complete.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from beamfilter.errors import ParseError
from beamfilter.filters.paired import BeamPair
from beamfilter.io.logs import event_observation
from beamfilter.io.sources.base import Item, Received, Rejected, Source
from beamfilter.words import Alphabet

__all__ = ["PairedSource"]


@dataclass(frozen=True, slots=True)
class _Both:
    """The token of a combined event: the two items it was made of (acknowledged together)."""

    first: Received
    second: Received


class PairedSource(Source):
    """``inner``'s events with each pair's two member crossings made one (module docstring).

    Parameters
    ----------
    inner
        The source of raw events (labels as the beams report them).
    pairs
        The plan's pairs (:attr:`beamfilter.plan.Plan.pairs`).
    alphabet
        The labels of the raw events (:attr:`beamfilter.plan.Plan.alphabet`), to check the
        members' events.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.io.logs import Event
    >>> plan = bf.examples.plan("fig4")
    >>> class Feed(Source):
    ...     def __init__(self, labels):
    ...         self.items = [Received(Event(x, seq=i, source="s"), 0.0, f"#{i}")
    ...                       for i, x in enumerate(labels)]
    ...     def poll(self, timeout):
    ...         out, self.items = self.items, []
    ...         return out
    >>> src = PairedSource(Feed(["d", "a", "b", "b", "b", "c"]), plan.pairs, plan.alphabet)
    >>> [(i.event.label, i.event.dir, i.event.seq) if isinstance(i, Received) else i.reason[:13]
    ...  for i in src.poll(0)]
    [('d', None, 0), ('a', 1, 2), 'half crossing', 'half crossing', ('c', None, 5)]
    """

    def __init__(self, inner: Source, pairs: Sequence[BeamPair], alphabet: Alphabet) -> None:
        self.inner = inner
        self.name = inner.name
        self.timed_arrivals = inner.timed_arrivals
        self.alphabet = alphabet
        self._member: dict[str, tuple[BeamPair, bool]] = {}
        for p in pairs:
            self._member[p.first.label] = (p, True)
            self._member[p.second.label] = (p, False)
        self._pending: Received | None = None

    # the protocol ------------------------------------------------------------------------------

    def poll(self, timeout: float) -> list[Item]:
        out: list[Item] = []
        for item in self.inner.poll(timeout):
            if isinstance(item, Rejected):
                out.append(item)
            else:
                out.extend(self._received(item))
        if self.inner.finished and self._pending is not None:
            half, self._pending = self._pending, None
            out.append(self._rejected(half, "unpaired half: the stream ended between the "
                                            f"paired beams {self._names(half)}"))
        return out

    @property
    def finished(self) -> bool:  # type: ignore[override]
        return self.inner.finished and self._pending is None

    def position(self) -> tuple[str, dict[str, Any]] | None:
        # a waiting half is not durable yet: resuming after it would lose it
        return None if self._pending is not None else self.inner.position()

    def resume(self, positions: dict[str, dict[str, Any]]) -> None:
        self.inner.resume(positions)

    def commit(self, items: Sequence[Item]) -> None:
        inner: list[Item] = []
        for item in items:
            if isinstance(item, Received) and isinstance(item.token, _Both):
                inner.extend((item.token.first, item.token.second))
            else:
                inner.append(item)
        self.inner.commit(inner)

    def close(self) -> None:
        self.inner.close()

    @property
    def stats(self) -> dict[str, int]:
        return self.inner.stats

    @property
    def status(self) -> str | None:
        return self.inner.status

    def __getattr__(self, name: str) -> Any:
        # what a particular source offers besides the protocol (wait_connected, last_error, ...)
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # pairing -----------------------------------------------------------------------------------

    def _received(self, item: Received) -> list[Item]:
        member = self._member.get(item.event.label)
        pending = self._pending
        if member is None:
            if pending is None:
                return [item]
            self._pending = None
            return [self._rejected(pending, f"unpaired half: beam {item.event.label!r} crossed "
                                            f"before the other beam of {self._names(pending)}"),
                    item]
        try:
            event_observation(item.event, self.alphabet, item.event.index)
        except ParseError as exc:
            return [self._rejected(item, exc.problem)]
        pair, first = member
        if pending is None:
            self._pending = item
            return []
        self._pending = None
        if self._member[pending.event.label][0] != pair:
            self._pending = item
            return [self._rejected(pending, f"unpaired half: beam {item.event.label!r} crossed "
                                            f"before the other beam of {self._names(pending)}")]
        if pending.event.label == item.event.label:
            why = (f"half crossing of the paired beams {self._names(item)}: "
                   f"{item.event.label!r} crossed twice without the other beam between")
            return [self._rejected(pending, why), self._rejected(item, why)]
        # the first member then the second is positive (docs/environments.md)
        event = replace(item.event, label=pair.label, dir=-1 if first else 1)
        return [replace(item, event=event, token=_Both(pending, item))]

    def _names(self, item: Received) -> str:
        return "|".join(self._member[item.event.label][0].labels)

    def _rejected(self, item: Received, reason: str) -> Rejected:
        e = item.event
        raw = f"{e.label}{'' if e.dir is None else (' +1' if e.dir == 1 else ' -1')}"
        return Rejected(e.source or self.name, item.position, raw, reason, item.received,
                        token=item.token, replay_key=item.replay_key)
