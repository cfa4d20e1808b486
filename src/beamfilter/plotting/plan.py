"""The floor plan: regions, obstacles, beams with their labels and arrows, and the filter's steps.

Every label is placed by :class:`~beamfilter.plotting.labels.LabelPlacer`, clear of the other
labels, the beams and the arrows; every picture has a title and a legend of its marks.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from beamfilter.environment import Point2
from beamfilter.plotting.labels import (
    LabelPlacer,
    font_size,
    line_candidates,
    place_labels,
    region_candidates,
    visible_part,
)

if TYPE_CHECKING:
    from beamfilter.geometry.decomposition import Decomposition

__all__ = ["DrawnPlan", "draw_plan", "plot_environment", "plot_steps", "save_figure"]

HIGHLIGHT = "#f4a259"
REGION = "#eef3f8"
OBSTACLE = "#7a7a7a"
BEAM = "#c0392b"
PATH = "#1f6feb"
REGION_TEXT = "#17324d"
TRUTH_HATCH = "///"
TRUTH = "#1f4e79"


def new_axes(figsize: tuple[float, float] = (7.0, 5.0)) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize)
    fig.subplots_adjust(left=0.02, right=0.98, top=0.92, bottom=0.12)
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
    # the middle of every interval: the edges of G cross there (sample paths), so it must show
    for iv in d.intervals:
        xs.append(iv.midpoint[0])
        ys.append(iv.midpoint[1])
    if not xs:
        return (-1, -1, 1, 1)
    pad = 0.12 * max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    return (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)


@dataclass
class DrawnPlan:
    """What :func:`draw_plan` drew, for the labels and marks added on top of it."""

    ax: Any
    d: Decomposition
    size: float
    #: Beam id -> the drawn pieces of the beam (its intervals, clipped to the view).
    beam_segments: dict[str, list[tuple[Point2, Point2]]] = field(default_factory=dict)
    #: The arrows of directed beams (matplotlib patches).
    arrows: list[Any] = field(default_factory=list)
    legend: list[Any] = field(default_factory=list)
    placer: LabelPlacer | None = None

    def block_plan(self, placer: LabelPlacer) -> None:
        """Keep labels off the beams and arrows (hard) and the walls and obstacles (soft)."""
        for segs in self.beam_segments.values():
            placer.block([LineString(s) for s in segs])
        placer.block_patches(self.arrows)
        env = self.d.environment
        placer.block([ShapelyPolygon(o.polygon).boundary for o in env.obstacles], soft=True)
        placer.block([ShapelyPolygon(o.polygon) for o in env.obstacles], soft=True)
        if env.bounded:
            placer.block(env.wall.exterior, soft=True)


def draw_plan(d: Decomposition, ax: Any, *, highlight: Collection[str] = (),
              truth: Collection[str] = ()) -> DrawnPlan:
    """Regions (``highlight`` filled, ``truth`` hatched), obstacles, wall, beams and arrows;
    the axes' limits set. No labels yet."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrowPatch, Patch
    from matplotlib.patches import Polygon as MplPolygon

    env = d.environment
    xmin, ymin, xmax, ymax = _view(d)
    size = max(xmax - xmin, ymax - ymin)
    plan = DrawnPlan(ax, d, size)
    hl, true = set(highlight), set(truth)

    def fill(r: Any, z: float) -> None:
        ax.add_patch(MplPolygon(list(r.polygon.exterior.coords), closed=True,
                                facecolor=HIGHLIGHT if r.id in hl else REGION,
                                edgecolor="none", zorder=z))
        if r.id in true:
            # thin, pale hatching: the region's id must stay readable on it
            import matplotlib

            with matplotlib.rc_context({"hatch.linewidth": 0.5, "hatch.color": TRUTH}):
                ax.add_patch(MplPolygon(list(r.polygon.exterior.coords), closed=True,
                                        facecolor="none", hatch=TRUTH_HATCH,
                                        edgecolor=(0.12, 0.31, 0.47, 0.45), lw=0,
                                        zorder=z + 0.05))

    for r in d.regions:
        fill(r, 1)
        for hole in r.polygon.interiors:
            ax.add_patch(MplPolygon(list(hole.coords), closed=True, facecolor="white",
                                    edgecolor="none", zorder=1.1))
    # regions lying in a hole of another are drawn again on top so the hole's fill never hides
    # them (obstacles in holes are drawn later anyway)
    holes = [ShapelyPolygon(h) for r in d.regions for h in r.polygon.interiors]
    if holes:
        for r in d.regions:
            point = r.polygon.representative_point()
            if any(h.contains(point) for h in holes):
                fill(r, 1.2)
    for o in env.obstacles:
        ax.add_patch(MplPolygon(list(o.polygon), closed=True, facecolor=OBSTACLE,
                                edgecolor="#333333", zorder=3))
    if env.bounded:
        ring = list(env.wall.exterior.coords)
        ax.plot([p[0] for p in ring], [p[1] for p in ring], color="#222222", lw=2, zorder=4)
    by_beam: dict[str, list[tuple[Point2, Point2]]] = {}
    for iv in d.intervals:
        by_beam.setdefault(iv.beam, []).append((iv.start, iv.end))
    plan.beam_segments = by_beam
    lw = 1.6 if len(env.beams) < 20 else 1.1
    for b in env.beams:
        segs = by_beam.get(b.id) or [(b.p, b.q)]
        by_beam[b.id] = segs
        for (p, q) in segs:
            ax.plot([p[0], q[0]], [p[1], q[1]], color=BEAM, lw=lw, zorder=5,
                    solid_capstyle="butt")
        if b.directed:
            # one arrow on the beam's longest piece, pointing the positive way: from the right
            # side to the left side; off the piece's middle, where the edges of G cross it
            p, q = max(segs, key=lambda s: math.dist(s[0], s[1]))
            mx, my = p[0] + 0.3 * (q[0] - p[0]), p[1] + 0.3 * (q[1] - p[1])
            ux, uy = b.direction
            s = 0.035 * size
            tip = (mx - uy * s, my + ux * s)
            plan.arrows.append(ax.add_patch(FancyArrowPatch(
                (mx, my), tip, arrowstyle="-|>", mutation_scale=9, color=BEAM, lw=1.2, zorder=6,
                shrinkA=0, shrinkB=0)))
    ax.set_xlim(xmin - 0.02 * size, xmax + 0.02 * size)
    ax.set_ylim(ymin - 0.02 * size, ymax + 0.02 * size)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    legend: list[Any] = [Patch(facecolor=OBSTACLE, edgecolor="#333333", label="obstacle")]
    kinds = {b.directed for b in env.beams}
    if True in kinds:
        legend.append(Line2D([], [], color=BEAM, marker="^", markersize=6,
                             label="directed beam (arrow: positive crossing)"))
    if False in kinds:
        legend.append(Line2D([], [], color=BEAM, label="undirected beam"))
    if hl:
        legend.append(Patch(facecolor=HIGHLIGHT, label="possible region"))
    if true:
        legend.append(Patch(facecolor=REGION, hatch=TRUTH_HATCH, edgecolor=TRUTH,
                            label="true region"))
    plan.legend = legend
    return plan


def place_plan_labels(plan: DrawnPlan, placer: LabelPlacer, fontsize: float, *,
                      region_labels: bool = True) -> None:
    """Region ids inside their regions (the smallest regions first, they have least room),
    then beam labels beside their beams."""
    d = plan.d
    step = None
    if region_labels:
        for r in sorted(d.regions, key=lambda r: r.area if r.bounded else math.inf):
            w, h = placer.size(r.id, fontsize=fontsize)
            step = max(min(w, h) / 2, plan.size / 200)
            poly = visible_part(r.polygon, placer.view)
            cands = region_candidates(poly, r.sample, step)
            placer.place(r.id, cands, within=poly, leader_to=cands[0], fontsize=fontsize,
                         color=REGION_TEXT, zorder=8)
    for b in d.environment.beams:
        segs = _visible(plan.beam_segments[b.id], placer.view) or plan.beam_segments[b.id]
        size = placer.size(b.label, fontsize=fontsize, fontweight="bold")
        cands = line_candidates(segs, size, gap=plan.size / 300)
        placer.place(b.label, cands, fontsize=fontsize, color=BEAM, fontweight="bold", zorder=7)


def _visible(segments: Sequence[tuple[Point2, Point2]], view: Any
             ) -> list[tuple[Point2, Point2]]:
    """The parts of ``segments`` inside ``view`` (a ray's far end lies outside the picture)."""
    out: list[tuple[Point2, Point2]] = []
    for s in segments:
        part = LineString(s).intersection(view)
        if part.geom_type == "LineString" and part.length > 0:
            (x0, y0), (x1, y1) = part.coords[0], part.coords[-1]
            out.append(((x0, y0), (x1, y1)))
    return out


def draw_path(ax: Any, path: Sequence[Point2], legend: list[Any], *, color: str = PATH,
              label: str = "path") -> None:
    """A polyline with its start (circle) and end (square) marked, and legend entries."""
    from matplotlib.lines import Line2D

    ax.plot([p[0] for p in path], [p[1] for p in path], color=color, lw=1.3, zorder=9)
    ax.plot([path[0][0]], [path[0][1]], "o", color=color, ms=6, zorder=10)
    ax.plot([path[-1][0]], [path[-1][1]], "s", color=color, ms=5, zorder=10)
    legend += [Line2D([], [], color=color, lw=1.3, label=label),
               Line2D([], [], color=color, marker="o", ls="none", label="start"),
               Line2D([], [], color=color, marker="s", ls="none", label="end")]


def add_legend(ax: Any, handles: list[Any], fontsize: float) -> None:
    """The legend under the axes, where it hides nothing."""
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.01),
                  ncol=min(3, len(handles)), fontsize=fontsize, frameon=False,
                  handlelength=1.8, columnspacing=1.2)


def plot_environment(d: Decomposition, *, ax: Any = None, highlight: Collection[str] = (),
                     path: Sequence[Point2] | None = None, region_labels: bool = True,
                     title: str | None = None, truth: Collection[str] = (),
                     legend: bool = True, fontsize: float | None = None) -> Any:
    """Draw obstacles, beams (labels, arrows for directed ones) and regions with their ids.

    ``highlight`` is a set of region ids to fill in orange (for example the filter's possible
    regions), ``truth`` a set to hatch (the body's true region); ``path`` a polyline drawn on
    top, its start a circle and its end a square. Returns the axes.

    Examples
    --------
    >>> import beamfilter as bf
    >>> d = bf.examples.plan("fig7").decomposition
    >>> ax = plot_environment(d, highlight=["r2"], title="fig7")
    >>> sorted(t.get_text() for t in ax.texts)
    ['a', 'b', 'r1', 'r2', 'r3', 'r4']
    """
    ax = ax if ax is not None else new_axes()
    plan = draw_plan(d, ax, highlight=highlight, truth=truth)
    if title:
        ax.set_title(title, fontsize=9)
    fs = fontsize or font_size(ax, len(d.regions) + len(d.environment.beams))
    handles = list(plan.legend)
    extra: list[Any] = []
    if path:
        draw_path(ax, path, handles)
        extra.append(LineString(path) if len(path) > 1 else LineString([path[0], path[0]]))

    def block(placer: LabelPlacer) -> None:
        plan.block_plan(placer)
        placer.block(extra, soft=True)
        if path:  # the start and end markers
            placer.block([Point(path[0]).buffer(0.012 * plan.size),
                          Point(path[-1]).buffer(0.012 * plan.size)])

    plan.placer = place_labels(ax, fs, block, lambda placer, size: place_plan_labels(
        plan, placer, size, region_labels=region_labels))
    if legend:
        add_legend(ax, handles, max(fs - 0.5, 6.5))
    ax._beamfilter_plan = plan  # for plot_graph and the homotopy pictures drawn on top
    return ax


def plot_steps(d: Decomposition, states: Sequence[Collection[str]], labels: Sequence[str],
               *, columns: int = 4, path: Sequence[Point2] | None = None,
               truth: Sequence[str | None] | None = None, title: str | None = None) -> Any:
    """A grid of panels, one per filter step, the possible regions filled (Figs. 9, 10).

    ``truth`` (optional) gives the body's true region per panel, hatched; ``path`` is drawn on
    the last panel. Returns the figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(states)
    cols = min(columns, max(n, 1))
    rows = max(1, math.ceil(n / cols))
    xmin, ymin, xmax, ymax = _view(d)
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    panel_w = 4.6 if len(d.regions) + len(d.environment.beams) > 16 else 3.6
    panel_h = panel_w * aspect + 0.45
    fig, axes = plt.subplots(rows, cols, figsize=(panel_w * cols, panel_h * rows + 0.9),
                             squeeze=False)
    # the layout is fixed before any label is placed: labels are measured in data units
    fig.subplots_adjust(left=0.01, right=0.99, top=1 - 0.55 / (panel_h * rows + 0.9),
                        bottom=0.5 / (panel_h * rows + 0.9), wspace=0.04,
                        hspace=0.38 / panel_h)
    handles: list[Any] = []
    fs = None
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.axis("off")
            continue
        true = [t] if truth is not None and k < len(truth) and (t := truth[k]) else []
        fs = fs or font_size(ax, len(d.regions) + len(d.environment.beams))
        plot_environment(d, ax=ax, highlight=states[k], title=labels[k], truth=true,
                         path=path if k == n - 1 else None, legend=False, fontsize=fs)
        ax.title.set_fontsize(fs + 0.5)
        plan = ax._beamfilter_plan
        for h in plan.legend:
            if h.get_label() not in {x.get_label() for x in handles}:
                handles.append(h)
    if not any(h.get_label() == "possible region" for h in handles):
        from matplotlib.patches import Patch

        handles.append(Patch(facecolor=HIGHLIGHT, label="possible region"))
    if title:
        fig.suptitle(title, fontsize=10)
    fig.legend(handles=handles, loc="lower center", ncol=min(5, len(handles)),
               fontsize=(fs or 8) + 0.5, frameon=False)
    return fig


def save_figure(ax_or_fig: Any, path: str) -> None:
    """Save the figure of an axes (or a figure) to ``path`` (format from the suffix)."""
    import matplotlib.pyplot as plt

    fig = ax_or_fig if hasattr(ax_or_fig, "savefig") else ax_or_fig.figure
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
