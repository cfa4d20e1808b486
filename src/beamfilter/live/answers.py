"""More answers for the dashboard, when a run asks for them.

The region filter is the core of a live run; these are extras, each computed only when asked for
(their layers are imported then):

- **several bodies** (``--bodies N``, :mod:`beamfilter.filters.bodies`): a
  :class:`~beamfilter.filters.bodies.BodiesTracker` follows the stream event by event (the
  beams cannot tell the bodies apart; the state is the set of possible occupancies). An
  impossible event for the bodies is reported and the tracker restarts from ``any`` with that
  event applied (like the single-body policy ``reset``).
- **homotopy classes and winding numbers** (``--basepoint X,Y``,
  :mod:`beamfilter.topology.homotopy`): the possible classes of the path so far *as a loop at the
  basepoint* — meaningful when the body is back in the basepoint's region, which the answer says.
  These are recomputed over the word since the last reset, in a background thread at most every
  ``every`` seconds and only for words up to ``max_events`` long (a report or ``beamfilter
  homotopy`` handles longer ones offline).

:meth:`LiveAnswers.answers` returns plain text values, ready for the page.
"""

from __future__ import annotations

import threading
import time
from array import array
from collections.abc import Collection
from typing import Any

from beamfilter.errors import BeamfilterError
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.observation import Observation

__all__ = ["LiveAnswers"]


class LiveAnswers:
    """Extras fed by the watcher, read by the dashboard (thread-safe).

    Parameters
    ----------
    graph
        The region graph.
    basepoint
        Loop basepoint for homotopy classes and winding numbers (``None``: not computed).
    bodies, bodies_start
        Number of bodies to follow and their initial state (``"any"``, ``"together"``,
        ``"r1,r1"``...); ``None``: not followed.
    every, max_events
        Throttle and size limit of the homotopy computation.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.plan import Plan
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a"),
    ...                          Beam("b", (4, 0), (4, 2), label="b")))
    >>> extra = LiveAnswers(Plan(env).graph, bodies=2, bodies_start="r1,r1")
    >>> for o in (Observation("a"), Observation("b")):
    ...     extra.observe(o)
    >>> extra.answers()["bodies"]
    '{r1+r3}'
    """

    def __init__(self, graph: RegionGraph, *, basepoint: tuple[float, float] | None = None,
                 bodies: int | None = None, bodies_start: str | None = None,
                 every: float = 2.0, max_events: int = 5000) -> None:
        self.graph = graph
        self.basepoint = basepoint
        self.every = every
        self.max_events = max_events
        self._lock = threading.Lock()
        self._codes = array("I")
        self._segment = 0
        self._topology: dict[str, str] = {}
        self._computed_for = -1
        self._last_run = 0.0
        self._worker: threading.Thread | None = None
        self._bodies: Any = None
        self._bodies_note = ""
        self._bodies_spec = bodies_start or "any"
        if bodies is not None:
            from beamfilter.filters.bodies import BodiesFilter

            self._bodies_filter = BodiesFilter(graph, bodies)
            self._bodies = self._bodies_filter.tracker(self._bodies_spec)
        self._base_region: str | None = None
        if basepoint is not None:
            self._base_region = graph.decomposition.locate(*basepoint).id

    @property
    def enabled(self) -> bool:
        return self.basepoint is not None or self._bodies is not None

    def observe(self, observation: Observation) -> None:
        """One applied event (called by the watcher, in order)."""
        with self._lock:
            self._codes.append(self.graph.code[observation])
            if self._bodies is not None:
                try:
                    self._bodies.update(observation)
                except BeamfilterError as exc:
                    index = len(self._codes) - 1
                    self._bodies_note = (f"event {index + 1} was impossible for the bodies "
                                         f"({exc.__class__.__name__}); restarted from 'any'")
                    # as the single-body policy "reset": anywhere, then this crossing
                    self._bodies = self._bodies_filter.tracker("any")
                    self._bodies.update(observation)

    def segment(self, start: int) -> None:
        """The single-body filter restarted at event ``start`` (policy ``reset``)."""
        with self._lock:
            self._segment = start

    def answers(self, possible: Collection[str] | None = None) -> dict[str, str]:
        """The current extras as text (may start a background recomputation).

        ``possible`` is the set of regions the single-body filter allows now (the homotopy
        answer needs the body to be able to be back at the basepoint); ``None``: not known.
        """
        out: dict[str, str] = {}
        with self._lock:
            if self._bodies is not None:
                out["bodies"] = str(self._bodies.state)
            if self._bodies_note:
                out["bodies note"] = self._bodies_note
            if self.basepoint is not None:
                out.update(self._topology)
                self._maybe_recompute(possible)
        return out

    def _maybe_recompute(self, possible: Collection[str] | None) -> None:
        n = len(self._codes)
        stale = self._computed_for != n
        busy = self._worker is not None and self._worker.is_alive()
        if not stale or busy or time.monotonic() - self._last_run < self.every:
            return
        word = self._codes[self._segment:].tolist()
        self._last_run = time.monotonic()
        self._worker = threading.Thread(target=self._compute,
                                        args=(n, word, None if possible is None else
                                              set(possible)),
                                        name="beamfilter-answers", daemon=True)
        self._worker.start()

    def _compute(self, n: int, word: list[int], possible: set[str] | None) -> None:
        assert self.basepoint is not None
        result: dict[str, str] = {}
        back = possible is None or self._base_region in possible
        where = f"loop at ({self.basepoint[0]:g}, {self.basepoint[1]:g})"
        if len(word) > self.max_events:
            result["homotopy"] = (f"word of {len(word)} events since the last reset is longer "
                                  f"than {self.max_events}: use beamfilter report")
        elif not back:
            result["homotopy"] = (f"the body cannot be back in {self._base_region} now, so the "
                                  "path so far is not a loop at the basepoint")
        else:
            # imported here: the topology layer is only loaded when a basepoint asks for it
            from beamfilter.topology.homotopy import homotopy_classes, winding_vectors

            try:
                classes = homotopy_classes(self.graph, word, self.basepoint)
                winding = winding_vectors(self.graph, word, self.basepoint)
            except BeamfilterError as exc:
                result["homotopy"] = f"not computed: {exc}"
            else:
                shown = [str(w) for w in classes.classes.enumerate(3)]
                count = classes.count()
                result[f"homotopy classes ({where})"] = (
                    f"{count}: {', '.join(shown)}{' …' if count > len(shown) else ''}")
                vectors = winding.vectors[:4]
                result["winding numbers"] = "; ".join(
                    ", ".join(f"{k} {v:+d}" for k, v in vec.items()) or "(no obstacles)"
                    for vec in vectors) + (" …" if len(winding.vectors) > 4 else "")
                if classes.undetermined:
                    result["undetermined obstacles"] = ", ".join(classes.undetermined)
        with self._lock:
            self._topology = result
            self._computed_for = n
