"""From device reports to crossings: edge detection with a hold time, and pairs of devices.

Bridges report *states*, not crossings: Zigbee2MQTT republishes a device's whole state whenever
anything changes (battery, link quality), ESPHome republishes on reconnect, a person standing in
a beam keeps it broken for as long as they stand. A crossing is the **edge** into the broken
state, and only when the beam was clear for at least the *hold* time before it: a beam that
flickers (clear for a few milliseconds, broken again) while a body passes or leaves it is one
crossing, not several. :class:`EdgeDetector` implements this per device:

============================  =============  ==================================================
previous state                report         verdict
============================  =============  ==================================================
any                           retained       ``baseline``: the broker's stored state, sent on
                                             subscribing, says nothing happened now
unknown (first report)        broken         ``crossing`` (bridges publish on change)
unknown                       clear          ``clear``
broken                        broken         ``unchanged`` (a repeated report)
clear                         clear          ``unchanged``
broken                        clear          ``clear`` (the hold time starts)
clear for ``>= hold`` s       broken         ``crossing``
clear for ``< hold`` s        broken         ``flap`` (not a crossing)
============================  =============  ==================================================

:class:`Pairer` turns the crossings of the two devices of a declared pair (the plan's ``pair``
property) into one directed crossing: the first member's edge then the second's within
``gap`` seconds is positive, the reverse negative, as in :mod:`beamfilter.filters.paired`. A half
that is not completed — the same member again, another beam, or nothing within the gap — is an
*unpaired half*: reported, never applied, which is exact for the filter (the body did not cross
the pair). Both classes are pure: they are given the times and keep no clock.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from beamfilter.errors import SourceError

__all__ = ["Crossing", "DeviceState", "EdgeDetector", "Pairer", "Unpaired"]

VERDICTS = ("baseline", "crossing", "clear", "unchanged", "flap")


@dataclass(slots=True)
class DeviceState:
    """What is known about one device (mutable bookkeeping, owned by one detector)."""

    broken: bool | None = None
    changed: float | None = None  # when the current state began
    clear_since: float | None = None  # when the beam last became clear (None: long ago)
    reports: int = 0
    crossings: int = 0
    unchanged: int = 0
    flaps: int = 0
    last_report: float | None = None


class EdgeDetector:
    """Per-device edge detection with a hold time (see the module docstring).

    Examples
    --------
    >>> e = EdgeDetector(hold=0.25)
    >>> [e.report("hall", b, t) for b, t in [(True, 0.0), (True, 0.1), (False, 0.4),
    ...                                      (True, 0.45), (False, 0.5), (True, 1.0)]]
    ['crossing', 'unchanged', 'clear', 'flap', 'clear', 'crossing']
    """

    def __init__(self, hold: float) -> None:
        if hold < 0:
            raise SourceError(f"hold time must be >= 0 seconds, got {hold}")
        self.hold = hold
        self.states: dict[str, DeviceState] = {}

    def report(self, device: str, broken: bool, t: float, *, retained: bool = False) -> str:
        """The verdict on one report of ``device`` at time ``t`` (seconds), and remember it."""
        s = self.states.setdefault(device, DeviceState())
        s.reports += 1
        s.last_report = t
        previous = s.broken
        if retained:
            verdict = "baseline"
        elif previous is None:
            verdict = "crossing" if broken else "clear"
        elif previous == broken:
            verdict = "unchanged"
        elif not broken:
            verdict = "clear"
        elif s.clear_since is not None and t - s.clear_since < self.hold:
            verdict = "flap"
        else:
            verdict = "crossing"
        if verdict == "unchanged":
            s.unchanged += 1
            return verdict
        if verdict == "crossing":
            s.crossings += 1
        elif verdict == "flap":
            s.flaps += 1
        if previous != broken or s.changed is None:
            s.changed = t
        s.broken = broken
        if not broken:
            # a retained or first "clear" is clear since long ago: the next break counts
            s.clear_since = t if previous is True and not retained else None
        return verdict


@dataclass(frozen=True, slots=True)
class Crossing:
    """A crossing of beam ``label``: ``dir`` ``1``/``-1`` for a pair, ``None`` otherwise;
    ``devices`` the device (or the pair's two devices, in crossing order) that made it."""

    label: str
    dir: int | None
    t: float
    devices: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Unpaired:
    """An edge of pair member ``device`` (pair ``label``) at ``t`` that made no crossing."""

    label: str
    device: str
    t: float
    reason: str


class Pairer:
    """Directed crossings from the edges of paired devices (see the module docstring).

    Parameters
    ----------
    pairs
        The pair's label (its first member's) → ``(first device, second device)``.
    gap
        The largest time in seconds between the two edges of one crossing.

    Examples
    --------
    >>> p = Pairer({"d": ("outer", "inner")}, gap=2.0)
    >>> p.edge("outer", "d1", 0.0), p.edge("inner", "d2", 0.5)
    ([], [Crossing(label='d', dir=1, t=0.5, devices=('outer', 'inner'))])
    >>> p.edge("inner", "d2", 3.0), p.edge("inner", "d2", 3.2)[0].reason
    ([], 'inner again before outer: the body turned back')
    >>> p.expire(9.0)[0].reason
    'no edge of outer within 2 s'
    """

    def __init__(self, pairs: Mapping[str, tuple[str, str]], gap: float) -> None:
        self.gap = gap
        self.member: dict[str, tuple[str, int]] = {}
        self.partner: dict[str, str] = {}
        for label, (first, second) in pairs.items():
            self.member[first] = (label, 0)
            self.member[second] = (label, 1)
            self.partner[first], self.partner[second] = second, first
        self.pending: tuple[str, float, float] | None = None  # device, t, arrival
        self.unpaired = 0

    def edge(self, device: str, label: str, t: float, *,
             arrival: float | None = None) -> list[Crossing | Unpaired]:
        """The outcome of a crossing edge of ``device`` (which watches beam ``label``) at ``t``.

        ``arrival`` is when it was received (for :meth:`expire`; default ``t``).
        """
        out: list[Crossing | Unpaired] = []
        pend = self.pending
        if pend is not None:
            pdev, pt, _ = pend
            if self.partner.get(pdev) == device and t - pt <= self.gap:
                self.pending = None
                plabel, half = self.member[pdev]
                return [Crossing(plabel, 1 if half == 0 else -1, t, (pdev, device))]
            if pdev == device:
                why = f"{device} again before {self.partner[device]}: the body turned back"
            elif t - pt > self.gap:
                why = f"no edge of {self.partner[pdev]} within {self.gap:g} s"
            else:
                why = f"followed by {device} (another beam) before {self.partner[pdev]}"
            out.append(self._unpaired(pdev, pt, why))
            self.pending = None
        if device in self.member:
            self.pending = (device, t, t if arrival is None else arrival)
        else:
            out.append(Crossing(label, None, t, (device,)))
        return out

    def expire(self, now: float) -> list[Crossing | Unpaired]:
        """The pending half, as unpaired, once ``gap`` seconds passed since it arrived."""
        pend = self.pending
        if pend is None or now - pend[2] <= self.gap:
            return []
        self.pending = None
        pdev, pt, _ = pend
        return [self._unpaired(pdev, pt, f"no edge of {self.partner[pdev]} within "
                                         f"{self.gap:g} s")]

    def _unpaired(self, device: str, t: float, why: str) -> Unpaired:
        self.unpaired += 1
        return Unpaired(self.member[device][0], device, t, why)
