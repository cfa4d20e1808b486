"""The long-running loop of ``beamfilter watch``: source → checks → store → filter → views.

One :class:`Watcher` owns a source, a :class:`~beamfilter.live.store.Store` and a
:class:`~beamfilter.live.tracker.Tracker`. Each turn of the loop:

1. polls the source for whatever arrived (a batch);
2. checks every event: debouncing, then its label and direction against the environment
   (:func:`~beamfilter.io.logs.event_observation`); what fails becomes a rejected input with its
   position and reason;
3. writes the batch (accepted events and rejected inputs) to the store in one transaction;
4. acknowledges the batch to the source (MQTT PUBACKs) — only now, after the commit;
5. applies the new (non-duplicate) events to the tracker, in order;
6. every ``checkpoint_every`` events or ``checkpoint_seconds`` seconds, and on exit, saves the
   tracker's state with the id of the last event it includes.

On start it loads the checkpoint and re-applies the logged events after it, so a restart — also
after ``kill -9`` — continues exactly where the log ends. Views (the rich terminal view in
:mod:`beamfilter.live.view`, the web dashboard) read :meth:`Watcher.snapshot`, which is safe to
call from other threads.

A watcher starts from a :class:`~beamfilter.plan.Plan` (or a region graph), an open source and a
store: ``Watcher(plan, source, store, *, settings=..., debounce=..., ...)``. It answers in
``plan.graph``, the regions ``beamfilter filter`` names for the same plan (for paired beams, those
of the paired environment: the source then delivers each pair's crossings as one):

>>> import beamfilter as bf
>>> from beamfilter.io.sources import open_source
>>> from beamfilter.live.store import Store
>>> plan = bf.examples.plan("fig3b")
>>> log = bf.examples.path("fig3b_log.csv")
>>> watcher = Watcher(plan, open_source(f"file:{log}", alphabet=plan.alphabet), Store(None))
>>> watcher.run()
>>> snap = watcher.snapshot()
>>> snap.events, snap.possible, snap.consistent
(17, ('r6',), True)
>>> snap.to_json()["possible"]
['r6']
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from beamfilter.errors import ParseError
from beamfilter.filters.region_set import RegionSet
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.io.geojson import dump_environment
from beamfilter.io.logs import event_observation
from beamfilter.io.sources.base import Debouncer, Item, Received, Rejected, Source
from beamfilter.live.answers import LiveAnswers
from beamfilter.live.counts import count_digits, format_count
from beamfilter.live.reorder import Reorderer
from beamfilter.live.replay import offline_state, verdict
from beamfilter.live.snapshot import Gap, LatestEvent, RejectedInput, Snapshot
from beamfilter.live.store import RAW_LIMIT, LoggedEvent, Store, bounded
from beamfilter.live.tracker import Tracker
from beamfilter.observation import Observation
from beamfilter.plan import Plan
from beamfilter.words import Alphabet

__all__ = ["Reorderer", "Watcher", "WatcherSettings", "offline_state", "verdict"]

_LATEST = 50


@dataclass(frozen=True)
class WatcherSettings:
    """Filter settings a state file is tied to (a restart must use the same)."""

    initial: tuple[str, ...] | None = None
    bounce: bool | frozenset[str] = False  # a label set: Plan.bounce_labels
    policy: str = "reset"

    def to_json(self) -> dict[str, Any]:
        return {"initial": None if self.initial is None else list(self.initial),
                "bounce": self.bounce if isinstance(self.bounce, bool) else sorted(self.bounce),
                "policy": self.policy}


class Watcher:
    """Run a source into a store and a tracker.

    Parameters
    ----------
    plan
        The plan the watcher answers in: its :attr:`~beamfilter.plan.Plan.graph` (for a plan
        with paired beams, that of the paired environment, as ``beamfilter filter`` answers), or
        a region graph. Events are checked against that graph's labels, so on a paired plan the
        source gives each pair's two crossings as one directed crossing (``beamfilter watch``
        pairs the stream the way :meth:`~beamfilter.plan.Plan.word` pairs a word; smart-home
        device sources pair their devices themselves).
    source
        An open source (see :func:`beamfilter.io.sources.open_source`).
    store
        The state file; ``Store(None)`` keeps everything in memory.
    settings
        Initial regions, bounce tolerance, impossible-event policy.
    debounce
        Seconds; drop a repeat of a label within this time (0: off).
    checkpoint_every, checkpoint_seconds
        How often the tracker's state is saved.
    count
        Keep the number of possible region sequences.
    on_change
        Called (from the watcher's thread) after each batch is applied.
    keep_latencies
        Record, per applied event, seconds from the event's ``t`` (or its receipt) to its
        application, for benchmarks.
    answers
        Extras to feed with every applied event (several bodies, homotopy; see
        :mod:`beamfilter.live.answers`); they appear in :meth:`snapshot` as ``extras``.
    reorder
        Seconds an event may wait for the events before it (by ``seq``, per source) that have not
        arrived yet; see :class:`~beamfilter.live.reorder.Reorderer` (also for gaps, late events
        and the quarantine of implausible jumps). 0 turns reordering off.
    append
        Accept a state file that watched another source before (see
        :meth:`~beamfilter.live.store.Store.bind`).
    """

    def __init__(self, plan: Plan | RegionGraph, source: Source, store: Store, *,
                 settings: WatcherSettings | None = None, debounce: float = 0.0,
                 checkpoint_every: int = 1000, checkpoint_seconds: float = 1.0,
                 count: bool = True, on_change: Callable[[Watcher], None] | None = None,
                 keep_latencies: bool = False, reorder: float = 0.0,
                 answers: LiveAnswers | None = None, append: bool = False) -> None:
        graph = plan.graph if isinstance(plan, Plan) else plan
        self.graph = graph
        self.decomposition: Decomposition = graph.decomposition
        self.source = source
        self.store = store
        self.settings = settings or WatcherSettings()
        self.alphabet = Alphabet.of(graph.decomposition.environment)
        self.debouncer = Debouncer(debounce)
        self.checkpoint_every = max(1, checkpoint_every)
        self.checkpoint_seconds = checkpoint_seconds
        self.on_change = on_change
        self.lock = threading.Lock()
        self.version = 0
        self.changed = threading.Condition(self.lock)
        self.latencies: list[float] | None = [] if keep_latencies else None
        self.started = time.time()
        self.stopping = threading.Event()
        self.tracker = Tracker(graph, self.settings.initial, bounce=self.settings.bounce,
                               policy=self.settings.policy, count=count)
        self.answers = answers
        env_text = dump_environment(graph.decomposition.environment)
        store.bind(env_text, self.settings.to_json(), source=source.name, append=append)
        source.resume(store.positions(source.name))
        self._obs_cache: dict[str, Observation] = {o_text: o for o in graph.alphabet
                                                   for o_text in (str(o),)}
        self._pending_flags: list[tuple[int, str]] = []
        self._since_checkpoint = 0
        self._last_checkpoint = time.monotonic()
        self._applied_id = 0
        self.replayed = self._resume()
        counts = store.counts()
        self.events = counts["events"]
        self.rejected = counts["rejected"]
        self.duplicates = counts["duplicates"]
        self.quarantined = store.quarantined_count()
        self.gaps = store.gap_count()
        self.latest_gaps: deque[Gap] = deque(store.gaps(20), maxlen=20)
        #: When the last item (event or rejected input) arrived (``time.monotonic()``).
        self.last_input = time.monotonic()
        # an applied event is kept as a tuple, made a LatestEvent only when a view asks (most
        # events are never shown); events read back from the store after a restart are ready
        self.latest: deque[LatestEvent | _Applied] = deque(
            (_logged_event(e) for e in store.latest_events(_LATEST)), maxlen=_LATEST)
        self.latest_rejected: deque[RejectedInput] = deque(
            (RejectedInput(**r) for r in store.latest_rejected(20)), maxlen=20)
        self._rate: deque[tuple[float, int]] = deque(maxlen=64)
        self.reorderer = Reorderer(reorder, store.last_seq)

    # start-up ---------------------------------------------------------------------------------

    def _resume(self) -> int:
        """Load the checkpoint and re-apply the events logged after it; return how many."""
        cp = self.store.load_checkpoint()
        applied = 0
        if cp is not None:
            applied, data = cp
            self.tracker.restore(data)
        replayed = 0
        for ev in self.store.events_after(applied):
            step = self.tracker.apply(self._observation(ev.observation), ev.id)
            if step.impossible:
                self._pending_flags.append((ev.id, "impossible"))
            applied = ev.id
            replayed += 1
        self._applied_id = applied
        if self.answers is not None:
            # the extras keep no checkpoint of their own: they read the whole log again
            for ev in self.store.events_after(0):
                self.answers.observe(self._observation(ev.observation))
            self.answers.segment(self.tracker.segment_start)
        if replayed:
            self.checkpoint()
        return replayed

    def _observation(self, text: str) -> Observation:
        obs = self._obs_cache.get(text)
        if obs is None:
            obs = self.alphabet.observation(text, 0)
            self._obs_cache[text] = obs
        return obs

    # the loop ---------------------------------------------------------------------------------

    def process(self, items: Iterable[Item], *, flush: bool = False) -> int:
        """Check, store, acknowledge and apply one batch; return the number of new events.

        With reordering on, events that arrived before their predecessors are held back (not
        stored, not acknowledged) until those arrive or their wait is over; ``flush`` releases
        everything held.
        """
        arrived = list(items)
        batch = self.reorderer.order(arrived, flush=flush)
        quarantined = self.reorderer.quarantined
        if not batch and not quarantined:
            return 0
        accepted: list[tuple[Received, str]] = []
        observations: list[Observation] = []
        rejected: list[Rejected] = []
        to_quarantine: list[tuple[Received, str, str]] = []
        for suspect, reason in quarantined:
            try:
                obs_text = str(event_observation(suspect.event, self.alphabet,
                                                 suspect.event.index))
            except ParseError as exc:  # a forged jump with a bad label: just a rejected input
                rejected.append(self._rejected(suspect, exc.problem))
                continue
            to_quarantine.append((suspect, obs_text, reason))
        for item in batch:
            if isinstance(item, Rejected):
                rejected.append(item)
                continue
            event = item.event
            if event.source is not None and len(event.source) > RAW_LIMIT:
                rejected.append(self._rejected(item, f"source name of {len(event.source)} "
                                               f"characters (at most {RAW_LIMIT})"))
                continue
            # late and logged already: a copy, which the store counts as a duplicate
            if (self.reorderer.is_late(item) and event.seq is not None
                    and not self.store.has_event(str(event.source), event.seq)):
                rejected.append(self._rejected(
                    item, f"late: seq {event.seq} arrived after later events were applied"))
                continue
            try:
                obs = event_observation(event, self.alphabet, event.index)
            except ParseError as exc:
                rejected.append(self._rejected(item, exc.problem))
                continue
            bounce = self.debouncer.check(
                event, item.received if self.source.timed_arrivals else None)
            if bounce is not None:
                rejected.append(self._rejected(item, bounce))
                continue
            accepted.append((item, str(obs)))
            observations.append(obs)
        # a source's resume point covers the batch only when nothing of it is held back
        position = None if self.reorderer.held else self.source.position()
        ids = self.store.write(accepted, rejected, quarantined=to_quarantine,
                               gaps=self.reorderer.new_gaps,
                               position=None if position is None else
                               (self.source.name, *position))
        done = [*batch, *(q for q, _ in quarantined)]
        self.source.commit(done)
        new = 0
        applied_at = time.time()
        with self.lock:
            for (item, text), obs, eid in zip(accepted, observations, ids, strict=True):
                if eid is None:  # a copy (counted below), or rejected by the store
                    continue
                step = self.tracker.apply(obs, eid)
                if step.impossible:
                    self._pending_flags.append((eid, "impossible"))
                if self.answers is not None:
                    self.answers.observe(obs)
                    if step.impossible:
                        self.answers.segment(self.tracker.segment_start)
                self._applied_id = eid
                new += 1
                e = item.event
                self.latest.append((eid, item, text, step.possible, step.impossible))
                if self.latencies is not None:
                    self.latencies.append(applied_at - (e.t if e.t is not None
                                                        else item.received))
            self.events += new
            self.duplicates += self.store.last_duplicates
            self.quarantined += len(to_quarantine)
            for source, first, last in self.reorderer.new_gaps:
                self.gaps += 1
                self.latest_gaps.append(Gap(source=source, first=first, last=last,
                                            detected=applied_at))
            for r in self.store.last_rejected:
                self.rejected += r.count
                self.latest_rejected.append(RejectedInput(
                    source=r.source, position=r.position, raw=r.raw, reason=r.reason,
                    received=r.received, count=r.count))
            self._rate.append((time.monotonic(), self.events))
            self.version += 1
            self.changed.notify_all()
        self._since_checkpoint += new
        if self._since_checkpoint >= self.checkpoint_every:
            self.checkpoint()
        if self.on_change is not None:
            self.on_change(self)
        return new

    def _rejected(self, item: Received, reason: str) -> Rejected:
        e = item.event
        return Rejected(bounded(e.source or self.source.name), item.position, _raw(item), reason,
                        item.received, token=item.token, replay_key=item.replay_key)

    def checkpoint(self) -> None:
        """Save the tracker's state now (with the flags of the events applied since the last)."""
        with self.lock:
            data = self.tracker.checkpoint()
            applied = self._applied_id
            flags, self._pending_flags = self._pending_flags, []
        self.store.save_checkpoint(applied, data, flags)
        self._since_checkpoint = 0
        self._last_checkpoint = time.monotonic()

    def run(self, *, until_idle: float | None = None, max_events: int | None = None,
            poll: float = 0.1, on_tick: Callable[[Watcher], None] | None = None) -> None:
        """Loop until :meth:`stop` is called, ``max_events`` new events were applied, or:

        - with ``until_idle``: nothing arrived from the source (no event, no rejected input) for
          that many seconds, whatever the source's state — at the end of a file, while a broker
          is down, or while a followed file does not exist yet;
        - without it: the source finished (the end of a file that is not followed, of stdin).
        """
        self.last_input = time.monotonic()
        new_total = 0
        try:
            while not self.stopping.is_set():
                wait = poll
                if until_idle is not None:
                    wait = max(0.0, min(poll, until_idle - (time.monotonic() - self.last_input)))
                items = self.source.poll(wait)
                news = getattr(self.source, "take_news", None)  # device sources: availability
                if news is not None and news() and not items:
                    self.touch()
                if items:
                    new_total += self.process(items)
                    self.last_input = time.monotonic()
                elif self.reorderer.held:
                    new_total += self.process([], flush=self.source.finished)
                elif until_idle is not None:
                    if time.monotonic() - self.last_input >= until_idle:
                        break
                    if self.source.finished:  # poll returns at once now: do not spin
                        self.stopping.wait(wait)
                elif self.source.finished:
                    break
                if (self._since_checkpoint and
                        time.monotonic() - self._last_checkpoint >= self.checkpoint_seconds):
                    self.checkpoint()
                if on_tick is not None:
                    on_tick(self)
                if max_events is not None and new_total >= max_events:
                    break
        finally:
            if self.reorderer.held:
                with contextlib.suppress(Exception):
                    self.process([], flush=True)
            if self._since_checkpoint or self._pending_flags:
                with contextlib.suppress(Exception):
                    self.checkpoint()

    def touch(self) -> None:
        """Tell the views that something they show changed besides the events."""
        with self.lock:
            self.version += 1
            self.changed.notify_all()

    def stop(self) -> None:
        """Ask :meth:`run` to return after the current batch (thread-safe)."""
        self.stopping.set()

    # views ------------------------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        """Everything a view shows (thread-safe); :meth:`Snapshot.to_json
        <beamfilter.live.snapshot.Snapshot.to_json>` is what the dashboard sends."""
        with self.lock:
            t = self.tracker
            rate = 0.0
            if len(self._rate) >= 2:
                (t0, n0), (t1, n1) = self._rate[0], self._rate[-1]
                if t1 > t0:
                    rate = (n1 - n0) / (t1 - t0)
            seq = t.sequences
            snap = Snapshot(
                version=self.version,
                source=self.source.name,
                source_stats=self.source.stats,
                source_status=self.source.status,
                finished=self.source.finished,
                events=self.events,
                rejected=self.rejected,
                duplicates=self.duplicates,
                replayed=self.replayed,
                held=self.reorderer.held,
                gaps=tuple(self.latest_gaps),
                gaps_total=self.gaps,
                quarantined=self.quarantined,
                possible=t.state.ids,
                # exact text only while it is short: a view refreshes many times a second
                sequences=None if seq is None or seq.bit_length() > 3300 else str(seq),
                sequences_text=format_count(seq),
                sequences_digits=None if seq is None else count_digits(seq),
                consistent=t.consistent,
                impossible=t.impossible,
                impossible_events=tuple(t.impossible_events)[-20:],
                segment_start=t.segment_start,
                policy=t.policy,
                latest=self._latest_shown(),
                latest_rejected=tuple(self.latest_rejected),
                rate=rate,
                started=self.started,
                regions=tuple(self.graph.region_ids),
            )
        if self.answers is not None and self.answers.enabled:
            snap = snap.with_extras(self.answers.answers(snap.possible))
        devices = getattr(self.source, "device_snapshot", None)  # smart-home device sources
        if devices is not None:
            snap = snap.with_devices(devices())
        return snap

    def _latest_shown(self) -> tuple[LatestEvent, ...]:
        """The latest events as values; each is made once, when a view first shows it (call
        with :attr:`lock` held)."""
        shown = tuple(map(_latest_event, self.latest))
        self.latest = deque(shown, maxlen=_LATEST)
        return shown

    def wait_change(self, version: int, timeout: float) -> int:
        """Block until :attr:`version` differs from ``version`` (or ``timeout``); return it."""
        with self.changed:
            self.changed.wait_for(lambda: self.version != version, timeout)
            return self.version


#: An applied event as the watcher keeps it: id, item, observation text, regions after, impossible.
_Applied = tuple[int, Received, str, RegionSet, bool]


def _latest_event(entry: LatestEvent | _Applied) -> LatestEvent:
    if isinstance(entry, LatestEvent):  # read back from the store after a restart
        return entry
    eid, item, text, possible, impossible = entry
    e = item.event
    return LatestEvent(id=eid, source=e.source, seq=e.seq, observation=text, label=e.label,
                       dir=e.dir, t=e.t, received=item.received, position=item.position,
                       flag="impossible" if impossible else None, possible=possible.ids)


def _logged_event(e: LoggedEvent) -> LatestEvent:
    return LatestEvent(id=e.id, source=e.source, seq=e.seq, observation=e.observation,
                       label=e.label, dir=e.dir, t=e.t, received=e.received,
                       position=e.position, flag=e.flag)


def _raw(item: Received) -> str:
    e = item.event
    return f"{e.label}{'' if e.dir is None else (' +1' if e.dir == 1 else ' -1')}"
