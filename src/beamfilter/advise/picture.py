"""Before and after: the plan as given and as advised, added beams drawn in green.

For ``tight`` a third panel shows the curve (beams added → mean possible share and mean possible
regions). matplotlib is imported inside the function, as everywhere in beamfilter.
"""

from __future__ import annotations

from typing import Any

from beamfilter.advise.plan import Advice
from beamfilter.environment import Environment, validate
from beamfilter.geometry.decomposition import decompose

__all__ = ["ADDED", "plot_advice"]

ADDED = "#1b9e4b"


def _enclosing_regions(d: Any) -> list[str]:
    return [r.id for r in d.regions if not r.simply_connected]


def plot_advice(before: Environment, advice: Advice, path: str) -> None:
    """Write the before/after picture of ``advice`` to ``path`` (.png, .svg or .pdf).

    Regions that are not simply connected are filled orange in both panels, so the picture shows
    the enclosing region disappear.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beamfilter.plotting import plot_environment, save_figure

    d0 = decompose(validate(before))
    d1 = decompose(validate(advice.environment))
    panels = 3 if advice.curve else 2
    fig, axes = plt.subplots(1, panels, figsize=(6.2 * panels, 4.6))
    h0, h1 = _enclosing_regions(d0), _enclosing_regions(d1)
    plot_environment(d0, ax=axes[0], highlight=h0,
                     title=f"before: {len(d0.regions)} region(s)"
                           + (f"\n{', '.join(h0)} not simply connected (orange)" if h0 else ""))
    what = (f"after --goal {advice.goal}: {len(advice.added)} beam(s) added (green)"
            + (f", {len(advice.removed)} removed" if advice.removed else "")
            + f"; {len(d1.regions)} region(s)\n{advice.achieved}")
    plot_environment(d1, ax=axes[1], highlight=h1, title=what)
    added = {a.beam.id for a in advice.added}
    for b in d1.environment.beams:
        if b.id in added:
            axes[1].plot([b.p[0], b.q[0]], [b.p[1], b.q[1]], color=ADDED, lw=3.2, zorder=5.5,
                         solid_capstyle="round")
    if advice.curve:
        ax = axes[2]
        ks = [row["beams"] for row in advice.curve]
        ax.plot(ks, [row["share"] for row in advice.curve], "o-", color=ADDED,
                label="mean possible share of the floor")
        ax.set_xlabel("beams added")
        ax.set_ylabel("mean possible share", color=ADDED)
        ax.set_ylim(0, 1.05)
        ax.set_xticks(ks)
        twin = ax.twinx()
        twin.plot(ks, [row["possible_regions"] for row in advice.curve], "s--", color="#555555",
                  label="mean possible regions")
        twin.set_ylabel("mean possible regions per observation", color="#555555")
        top = max(row["possible_regions"] for row in advice.curve)
        twin.set_ylim(0, 1.2 * top)
        lines = ax.get_lines() + twin.get_lines()
        ax.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper right")
        ax.set_title("ambiguity as beams are added", fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
