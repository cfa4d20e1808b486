"""The terminal view of ``beamfilter watch`` (docs/live.md, "The terminal view").

:func:`render` draws a :class:`~beamfilter.live.snapshot.Snapshot` as a rich panel: the possible
regions, the number of possible region sequences, the verdict, the counters, the source's
statistics, the extras and devices, the latest events and rejected inputs.
:func:`run_with_view` runs a :class:`~beamfilter.live.watcher.Watcher` with that panel refreshed a
few times a second. rich is imported inside the functions: the watcher does not need it.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from beamfilter.live.snapshot import Snapshot

if TYPE_CHECKING:
    from beamfilter.live.watcher import Watcher

__all__ = ["render", "run_with_view"]



def render(snap: Snapshot, *, title: str = "beamfilter watch") -> Any:
    """A rich renderable of a :meth:`Watcher.snapshot`: state, counters, latest events."""
    from rich.console import Group
    from rich.panel import Panel
    from rich.table import Table
    from rich.text import Text

    possible = set(snap.possible)
    regions = Text()
    for rid in snap.regions:
        style = "bold black on dark_orange" if rid in possible else "dim"
        regions.append(f" {rid} ", style=style)
        regions.append(" ")
    head = Table.grid(padding=(0, 2))
    head.add_column(style="bold")
    head.add_column()
    status = snap.source_status
    head.add_row("source", Text(snap.source + ("  (finished)" if snap.finished else ""))
                 + (Text("") if status is None else
                    Text(f"  {status}", style="green" if status == "connected" else "bold red")))
    head.add_row("possible regions", regions)
    head.add_row("possible sequences", snap.sequences_text +
                 ("" if not snap.segment_start else f"  (since event {snap.segment_start})"))
    verdict = (Text("consistent", style="green") if snap.consistent else
               Text(f"INCONSISTENT: {snap.impossible} impossible event(s), policy "
                    f"{snap.policy}", style="bold red"))
    gaps = snap.gaps_total
    if gaps:
        last = snap.gaps[-1] if snap.gaps else None
        verdict.append(f", with {gaps} gap{'s' if gaps != 1 else ''}" +
                       ("" if last is None else
                        f" (last: {last.source} seq {last.first} .. {last.last})"),
                       style="yellow")
    head.add_row("word", verdict)
    if snap.quarantined:
        head.add_row("quarantined", Text(f"{snap.quarantined} event(s) with an implausible "
                                         "seq jump (beamfilter state FILE --quarantine)",
                                         style="yellow"))
    head.add_row("events", f"{snap.events} accepted · {snap.rejected} rejected · "
                 f"{snap.duplicates} duplicate · {snap.rate:.0f}/s")
    stats = snap.source_stats
    if stats:
        head.add_row("source stats", " · ".join(f"{k} {v}" for k, v in stats.items()))
    events = Table(title="latest events", expand=True, title_justify="left")
    for col in ("#", "observation", "seq", "where", "possible after"):
        events.add_column(col, overflow="fold")
    for e in snap.latest[-10:]:
        style = "red" if e.flag else ""
        events.add_row(str(e.id), e.observation, str(e.seq), str(e.position),
                       " ".join(e.possible or ()) or "(before restart)", style=style)
    for key, value in (snap.extras or {}).items():
        head.add_row(key, str(value))
    for d in snap.devices or ():  # smart-home device sources
        head.add_row(f"device {d['name']}", f"{d['availability']} · {d['state'] or '—'} · "
                     f"{d['crossings']} crossing(s), {d['unchanged']} repeat(s), "
                     f"{d['flaps']} flap(s)")
    parts: list[Any] = [head, events]
    if snap.latest_rejected:
        rej = Table(title="latest rejected input", expand=True, title_justify="left")
        for col in ("where", "input", "reason"):
            rej.add_column(col, overflow="fold")
        for r in snap.latest_rejected[-5:]:
            rej.add_row(f"{r.source} {r.position}", r.raw, r.reason)
        parts.append(rej)
    return Panel(Group(*parts), title=title, border_style="blue")


def run_with_view(watcher: Watcher, console: Any, *, until_idle: float | None = None,
                  max_events: int | None = None, live: bool = True) -> None:
    """:meth:`Watcher.run` with a rich Live view refreshed a few times a second."""
    if not live:
        watcher.run(until_idle=until_idle, max_events=max_events)
        return
    from rich.live import Live

    last = [0.0]

    def tick(w: Watcher) -> None:
        now = time.monotonic()
        if now - last[0] >= 0.25:
            last[0] = now
            view.update(render(w.snapshot()))

    with Live(render(watcher.snapshot()), console=console, refresh_per_second=4,
              transient=False, auto_refresh=False) as view:
        watcher.run(until_idle=until_idle, max_events=max_events, on_tick=tick)
        view.update(render(watcher.snapshot()), refresh=True)
