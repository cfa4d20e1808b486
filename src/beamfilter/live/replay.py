"""What a state file says without a watcher: its checkpoint plus the logged events after it.

:func:`offline_state` is what ``beamfilter state`` prints (and, replaying the whole log,
what ``beamfilter state --check`` compares it with); :func:`verdict` says a run in a few words.
Nothing here writes to the file.
"""

from __future__ import annotations

from typing import Any

from beamfilter.graph.region_graph import RegionGraph
from beamfilter.live.store import Store
from beamfilter.live.tracker import Tracker
from beamfilter.observation import Observation
from beamfilter.plan import Plan
from beamfilter.words import Alphabet

__all__ = ["offline_state", "verdict"]


def verdict(consistent: bool, impossible: int, gaps: int) -> str:
    """The run in a few words: never plainly "consistent" when events are missing.

    Examples
    --------
    >>> verdict(True, 0, 0), verdict(True, 0, 2)
    ('consistent', 'consistent, with 2 gaps')
    >>> verdict(False, 1, 1)
    'inconsistent (1 impossible event), with 1 gap'
    """
    text = ("consistent" if consistent else
            f"inconsistent ({impossible} impossible event{'s' if impossible != 1 else ''})")
    return text + (f", with {gaps} gap{'s' if gaps != 1 else ''}" if gaps else "")


def offline_state(plan: Plan | RegionGraph, store: Store, *, from_start: bool = False
                  ) -> dict[str, Any]:
    """The state of a state file: its checkpoint plus the logged events after it, without
    writing anything (what ``beamfilter state`` prints); with ``from_start``, a replay of the
    whole log instead (what ``beamfilter state --check`` compares it with).

    Returns ``{"events", "rejected", "duplicates", "possible", "consistent", "impossible",
    "sequences", "impossible_events", "rejected_by_reason", "gaps", "verdict", "quarantined",
    "sources", "settings"}``; ``gaps`` lists every recorded gap (source, first and last missing
    seq, when it was found).
    """
    graph = plan.graph if isinstance(plan, Plan) else plan
    settings = store.settings()
    initial = settings.get("initial")
    tracker = Tracker(graph, None if initial is None else tuple(initial),
                      bounce=(b if isinstance(b := settings.get("bounce", False), bool)
                              else frozenset(b)),
                      policy=str(settings.get("policy", "reset")))
    cp = None if from_start else store.load_checkpoint()
    applied = 0
    if cp is not None:
        applied, data = cp
        tracker.restore(data)
    alphabet = Alphabet.of(graph.decomposition.environment)
    cache: dict[str, Observation] = {}
    for ev in store.events_after(applied):
        obs = cache.get(ev.observation)
        if obs is None:
            obs = cache[ev.observation] = alphabet.observation(ev.observation, 0)
        tracker.apply(obs, ev.id)
    counts = store.counts()
    summary = tracker.summary()
    gaps = [g.to_json() for g in store.gaps()]
    return {
        "events": counts["events"],
        "rejected": counts["rejected"],
        "duplicates": counts["duplicates"],
        "possible": summary["possible"],
        "consistent": summary["consistent"],
        "impossible": summary["impossible"],
        "sequences": summary["sequences"],
        "impossible_events": [e.to_json() for e in tracker.impossible_events],
        "rejected_by_reason": store.rejected_by_reason(),
        "gaps": gaps,
        "verdict": verdict(summary["consistent"], summary["impossible"], len(gaps)),
        "quarantined": store.quarantined_count(),
        "sources": store.sources(),
        "settings": settings,
    }
