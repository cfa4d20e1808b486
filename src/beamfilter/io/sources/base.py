"""What every live source shares: the items it yields, the polling protocol and debouncing.

A source is polled: :meth:`Source.poll` waits at most ``timeout`` seconds and returns every item
available by then, in arrival order. An item is either :class:`Received` (an event, not yet checked
against the environment's labels) or :class:`Rejected` (bytes, a line or a message that could not be
read, with where it was and why). Nothing a source reads is ever fatal: bad input becomes a
:class:`Rejected` item.

Sources that can redeliver (MQTT with QoS 1) hold back their acknowledgement until the consumer
calls :meth:`Source.commit` with the items it has made durable; for the other sources ``commit``
does nothing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from types import TracebackType
from typing import Any

from beamfilter.errors import SourceError
from beamfilter.io.logs import Event

__all__ = [
    "Debouncer",
    "Item",
    "Received",
    "Rejected",
    "Source",
]


@dataclass(frozen=True, slots=True)
class Received:
    """An event read from a source.

    ``event.source`` is always set (the event's own ``source`` field, else the source's name);
    ``position`` says where in the stream it was (``"line 3"``, ``"byte 17"``, ``"message 5"``);
    ``received`` is the wall-clock time it was read; ``token`` is the source's private handle for
    acknowledging it. ``numbered`` says that ``event.seq`` is not the event's own but its line
    (token) number in a file: the store keeps such events under the source ``SOURCE#line@ID``
    (:attr:`store_source`), apart from the file's explicit seqs, so that line 0 and an event with
    ``"seq": 0`` are not taken for one another; ``incarnation`` is the ``ID``, which tells a file
    from the one that replaced it at the same path after a log rotation (see
    :class:`~beamfilter.io.sources.files.FileSource`).
    """

    event: Event
    received: float
    position: str
    token: Any = field(default=None, compare=False)
    numbered: bool = False
    incarnation: str = ""

    @property
    def store_source(self) -> str:
        """The source the store keys this event under (with ``event.seq``)."""
        source = self.event.source or "?"
        if not self.numbered:
            return source
        return f"{source}#line@{self.incarnation}" if self.incarnation else f"{source}#line"

    @property
    def replay_key(self) -> str | None:
        """What makes this event, if it is rejected, the same input when it comes again (a file
        read again after a restart, a message redelivered): its place in its file, else its own
        ``seq``; ``None`` when it has neither."""
        if self.numbered:
            return f"{self.position}@{self.incarnation}" if self.incarnation else self.position
        if self.event.seq is not None:
            return f"seq {self.event.seq}"
        return None


@dataclass(frozen=True, slots=True)
class Rejected:
    """Input that is not an event: garbage bytes, a malformed line or message, a dropped repeat.

    ``count`` is how many inputs this record stands for (a run of garbage bytes is one record
    with ``count`` the number of bytes). ``replay_key`` is set by sources that read the same input
    again after a restart (files): the store logs a rejected input with the same source and key
    once only.
    """

    source: str
    position: str
    raw: str
    reason: str
    received: float
    count: int = 1
    token: Any = field(default=None, compare=False)
    replay_key: str | None = None


Item = Received | Rejected


class Source:
    """Base class of the live sources (see the module docstring for the protocol).

    Subclasses implement :meth:`poll` and may override :meth:`commit` and :meth:`close`.
    ``finished`` becomes true when the source can never yield anything again (end of a file that
    is not followed, end of standard input).
    """

    name: str = "source"
    finished: bool = False
    #: Whether the time an item is read says when it happened: not for files and stdin, whose
    #: lines arrive in bursts (every line of one read gets the same time), so the debouncer only
    #: looks at their events' own ``t``.
    timed_arrivals: bool = True

    def poll(self, timeout: float) -> list[Item]:  # pragma: no cover - abstract
        """Wait at most ``timeout`` seconds; return every item available, in arrival order."""
        raise NotImplementedError

    def commit(self, items: Sequence[Item]) -> None:
        """Acknowledge items the consumer has made durable (no-op unless the source redelivers)."""

    def close(self) -> None:
        """Release the underlying port, connection or file."""

    def position(self) -> tuple[str, dict[str, Any]] | None:
        """Where reading may resume after the items returned so far: ``(key, value)``, stored
        by the watcher in the same transaction as those items (``None``: nothing to resume,
        the source sends again what was not acknowledged, or reads from the start)."""
        return None

    def resume(self, positions: dict[str, dict[str, Any]]) -> None:
        """Before the first poll: the positions stored by earlier runs (``key → value``)."""

    @property
    def stats(self) -> dict[str, int]:
        """Counters of the source itself (bytes read, messages, reconnects, ...)."""
        return {}

    @property
    def status(self) -> str | None:
        """A few words on the connection, for sources that have one (``None``: nothing to say)."""
        return None

    def __enter__(self) -> Source:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def stamp(event: Event, source: str) -> Event:
    """``event`` with its ``source`` filled in when it has none."""
    return event if event.source is not None else replace(event, source=source)


class Debouncer:
    """Drop a repeat of the same label within ``window`` seconds, as the paper's CPLD did.

    The rule is a lockout per ``(source, label)``: an event is dropped when the last *kept* event
    of the same label from the same source is less than ``window`` seconds older; the direction is
    not looked at (a real body cannot cross a beam and come back within a debounce window, so
    ``a a'`` that close is chatter too). Time is the event's ``t`` when it has one, else the time
    it was received; with neither (``received=None``: a source whose arrival times mean nothing,
    such as a file) the event is kept and not remembered.

    Examples
    --------
    >>> d = Debouncer(0.05)
    >>> [d.check(Event("a", t=t), t) is None for t in (0.0, 0.01, 0.2)]
    [True, False, True]
    >>> [d.check(Event("b"), None) is None for _ in range(3)]
    [True, True, True]
    """

    def __init__(self, window: float) -> None:
        if window < 0:
            raise SourceError(f"debounce window must be >= 0 seconds, got {window}")
        self.window = window
        self._last: dict[tuple[str | None, str], float] = {}

    def check(self, event: Event, received: float | None) -> str | None:
        """``None`` to keep the event, else the reason it is dropped."""
        if self.window <= 0:
            return None
        now = event.t if event.t is not None else received
        if now is None:
            return None
        key = (event.source, event.label)
        last = self._last.get(key)
        if last is not None and 0 <= now - last < self.window:
            return (f"debounced: repeat of {event.label!r} {1000 * (now - last):.1f} ms after "
                    f"the last one (window {1000 * self.window:g} ms)")
        self._last[key] = now
        return None


def now() -> float:
    """Wall-clock seconds (one place, so that every item is stamped the same way)."""
    return time.time()
