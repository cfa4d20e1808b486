"""Pictures with matplotlib, imported lazily so that ``import beamfilter`` stays light.

Every function takes ``ax=None`` (a new figure when omitted) and returns the axes it drew on.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from typing import TYPE_CHECKING, Any

from beamfilter.environment import Point2

if TYPE_CHECKING:
    from beamfilter.geometry.decomposition import Decomposition
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["plot_environment", "plot_graph", "plot_steps", "save_figure"]

HIGHLIGHT = "#f4a259"
REGION = "#eef3f8"
OBSTACLE = "#7a7a7a"
BEAM = "#c0392b"
PATH = "#1f6feb"


def _axes(ax: Any) -> Any:
    if ax is not None:
        return ax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(7, 5))
    return ax


def _view(d: Decomposition) -> tuple[float, float, float, float]:
    env = d.environment
    if env.bounded:
        return env.wall.bounds
    xs: list[float] = []
    ys: list[float] = []
    for o in env.obstacles:
        xs += [p[0] for p in o.polygon]
        ys += [p[1] for p in o.polygon]
    for b in env.beams:
        xs += [b.p[0]]
        ys += [b.p[1]]
    for r in d.regions:
        xs.append(r.sample[0])
        ys.append(r.sample[1])
    if not xs:
        return (-1, -1, 1, 1)
    pad = 0.3 * max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    return (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)


def plot_environment(d: Decomposition, *, ax: Any = None, highlight: Collection[str] = (),
                     path: Sequence[Point2] | None = None, region_labels: bool = True,
                     title: str | None = None) -> Any:
    """Draw obstacles, beams (labels, arrows for directed ones) and regions with their ids.

    ``highlight`` is a set of region ids to fill in orange (for example the filter's possible
    regions); ``path`` a polyline drawn on top.
    """
    from matplotlib.patches import FancyArrowPatch
    from matplotlib.patches import Polygon as MplPolygon

    ax = _axes(ax)
    env = d.environment
    xmin, ymin, xmax, ymax = _view(d)
    size = max(xmax - xmin, ymax - ymin)
    hl = set(highlight)
    for r in d.regions:
        color = HIGHLIGHT if r.id in hl else REGION
        ax.add_patch(MplPolygon(list(r.polygon.exterior.coords), closed=True, facecolor=color,
                                edgecolor="none", zorder=1))
        for hole in r.polygon.interiors:
            ax.add_patch(MplPolygon(list(hole.coords), closed=True, facecolor="white",
                                    edgecolor="none", zorder=1.1))
    # regions lying in a hole of another are drawn again on top so the hole's fill never hides
    # them (obstacles in holes are drawn later anyway)
    holes = [h for r in d.regions for h in r.polygon.interiors]
    if holes:
        from shapely.geometry import Polygon as ShapelyPolygon

        shapes = [ShapelyPolygon(h) for h in holes]
        for r in d.regions:
            point = r.polygon.representative_point()
            if any(h.contains(point) for h in shapes):
                color = HIGHLIGHT if r.id in hl else REGION
                ax.add_patch(MplPolygon(list(r.polygon.exterior.coords), closed=True,
                                        facecolor=color, edgecolor="none", zorder=1.2))
    for o in env.obstacles:
        ax.add_patch(MplPolygon(list(o.polygon), closed=True, facecolor=OBSTACLE,
                                edgecolor="#333333", zorder=3))
    if env.bounded:
        ring = list(env.wall.exterior.coords)
        ax.plot([p[0] for p in ring], [p[1] for p in ring], color="#222222", lw=2, zorder=4)
    for b in env.beams:
        ax.plot([b.p[0], b.q[0]], [b.p[1], b.q[1]], color=BEAM, lw=1.6, zorder=5)
        mx, my = (b.p[0] + b.q[0]) / 2, (b.p[1] + b.q[1]) / 2
        ux, uy = b.direction
        if b.directed:
            # the arrow points the positive way: from the right side to the left side
            s = 0.03 * size
            ax.add_patch(FancyArrowPatch((mx, my), (mx - uy * s, my + ux * s),
                                         arrowstyle="-|>", mutation_scale=10, color=BEAM,
                                         zorder=6))
        off = 0.018 * size
        ax.annotate(b.label, (mx + uy * off, my - ux * off), color=BEAM, fontsize=9,
                    ha="center", va="center", zorder=7, fontweight="bold")
    if region_labels:
        for r in d.regions:
            ax.annotate(r.id, r.sample, fontsize=8, ha="center", va="center", color="#17324d",
                        zorder=8)
    if path:
        ax.plot([p[0] for p in path], [p[1] for p in path], color=PATH, lw=1.3, zorder=9)
        ax.plot([path[0][0]], [path[0][1]], "o", color=PATH, ms=5, zorder=10)
        ax.plot([path[-1][0]], [path[-1][1]], "s", color=PATH, ms=5, zorder=10)
    ax.set_xlim(xmin - 0.02 * size, xmax + 0.02 * size)
    ax.set_ylim(ymin - 0.02 * size, ymax + 0.02 * size)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_graph(g: RegionGraph, *, ax: Any = None, title: str | None = None) -> Any:
    """Draw ``G`` on top of the floor plan: regions at their sample points, one arc per edge."""
    from matplotlib.patches import FancyArrowPatch

    d = g.decomposition
    ax = plot_environment(d, ax=ax, region_labels=False, title=title)
    pos = [r.sample for r in d.regions]
    seen: dict[tuple[int, int], int] = {}
    for e in g.edges:
        key = (e.source, e.target)
        k = seen.get(key, 0)
        seen[key] = k + 1
        a, b = pos[e.source], pos[e.target]
        if e.source == e.target:
            rad_loop = 0.25 + 0.12 * k
            ax.add_patch(FancyArrowPatch(a, (a[0] + 1e-3, a[1]), arrowstyle="-|>",
                                         connectionstyle=f"arc3,rad={-40 * rad_loop}",
                                         color="#2d6a4f", mutation_scale=8, zorder=11))
            ax.annotate(str(e.observation), (a[0], a[1] + rad_loop), fontsize=7, color="#2d6a4f",
                        zorder=12)
            continue
        rad = 0.15 + 0.12 * k
        ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", connectionstyle=f"arc3,rad={rad}",
                                     color="#2d6a4f", mutation_scale=9, shrinkA=8, shrinkB=8,
                                     zorder=11))
        mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
        dx, dy = b[0] - a[0], b[1] - a[1]
        n = math.hypot(dx, dy) or 1.0
        ax.annotate(str(e.observation), (mx + dy / n * rad * n / 2, my - dx / n * rad * n / 2),
                    fontsize=7, color="#2d6a4f", ha="center", zorder=12)
    for r in d.regions:
        ax.annotate(r.id, r.sample, fontsize=8, ha="center", va="center", zorder=13,
                    bbox={"boxstyle": "circle", "fc": "white", "ec": "#2d6a4f"})
    return ax


def plot_steps(d: Decomposition, states: Sequence[Collection[str]], labels: Sequence[str],
               *, columns: int = 4, path: Sequence[Point2] | None = None) -> Any:
    """A grid of panels, one per filter step, each with the possible regions highlighted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(states)
    cols = min(columns, max(n, 1))
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.axis("off")
            continue
        plot_environment(d, ax=ax, highlight=states[k], title=labels[k],
                         path=path if k == n - 1 else None)
    fig.tight_layout()
    return fig


def save_figure(ax_or_fig: Any, path: str) -> None:
    """Save the figure of an axes (or a figure) to ``path`` (format from the suffix)."""
    import matplotlib.pyplot as plt

    fig = ax_or_fig if hasattr(ax_or_fig, "savefig") else ax_or_fig.figure
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
