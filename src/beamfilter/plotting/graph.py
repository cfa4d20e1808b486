"""``G`` drawn on the floor plan: each edge through the crossing point of its beam interval.

The curve of an edge is its sample path (:func:`beamfilter.graph.sample_paths.edge_paths`):
from the source region's sample point to the middle of the edge's interval, across it, on to the
target's sample point, inside those two regions, so it never crosses an obstacle or another beam.
The two edges over one interval share that curve (one reversed); each edge's label sits on the
half of the curve in its target region ("entering this side over the beam reads y").
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from shapely.geometry import LineString, Point
from shapely.ops import substring

from beamfilter.environment import Point2
from beamfilter.plotting.labels import (
    LabelPlacer,
    font_size,
    line_candidates,
    place_labels,
    region_candidates,
    visible_part,
)
from beamfilter.plotting.plan import (
    REGION_TEXT,
    add_legend,
    draw_plan,
    new_axes,
    place_plan_labels,
)

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["EDGE", "plot_graph"]

EDGE = "#2d6a4f"


def plot_graph(g: RegionGraph, *, ax: Any = None, title: str | None = None) -> Any:
    """Draw ``G`` on top of the floor plan: a node per region at its sample point, each edge a
    curve through its beam interval with an arrowhead in the target region and its observation.

    Every edge curve is stored as a line with ``gid="G-edge"`` (the picture tests check that none
    crosses an obstacle).

    Examples
    --------
    >>> import beamfilter as bf
    >>> g = bf.examples.plan("fig7").graph
    >>> ax = plot_graph(g, title="fig7: G")
    >>> sum(1 for line in ax.lines if line.get_gid() == "G-edge") == len(g.edges)
    True
    """
    from matplotlib.lines import Line2D

    from beamfilter.graph.sample_paths import edge_paths

    d = g.decomposition
    ax = ax if ax is not None else new_axes()
    plan = draw_plan(d, ax)
    if title:
        ax.set_title(title, fontsize=9)
    paths = edge_paths(g)
    n_labels = len(d.regions) + len(d.environment.beams) + len(g.edges)
    fs = font_size(ax, n_labels)
    lines: list[LineString] = []
    heads: list[Any] = []
    for path in paths:
        line = LineString(path) if len(path) > 1 else LineString([path[0], path[0]])
        lines.append(line)
        ax.plot([p[0] for p in path], [p[1] for p in path], color=EDGE, lw=0.9, alpha=0.8,
                zorder=11, gid="G-edge")
        head = _arrowhead(ax, line, 0.78, plan.size)
        if head is not None:
            heads.append(head)
    for r in d.regions:
        ax.plot([r.sample[0]], [r.sample[1]], "o", ms=4.5, mfc="white", mec=EDGE, mew=1.2,
                zorder=13)
    nodes = [Point(r.sample).buffer(0.008 * plan.size) for r in d.regions]

    def block(placer: LabelPlacer) -> None:
        plan.block_plan(placer)
        placer.block(lines, soft=True)
        placer.block_patches(heads)
        placer.block(nodes)

    def place(placer: LabelPlacer, fs: float) -> None:
        # region ids first: they must stay by their node
        for r in sorted(d.regions, key=lambda r: r.area if r.bounded else float("inf")):
            w, h = placer.size(r.id, fontsize=fs, fontweight="bold")
            poly = visible_part(r.polygon, placer.view)
            cands = _around(r.sample, w, h) + region_candidates(
                poly, r.sample, max(min(w, h) / 2, plan.size / 200))
            placer.place(r.id, cands, within=poly, leader_to=r.sample, fontsize=fs,
                         color=REGION_TEXT, zorder=14, fontweight="bold")
        place_plan_labels(plan, placer, fs, region_labels=False)
        for e, line, iv_mid in zip(g.edges, lines, _midpoints(g), strict=True):
            size = placer.size(str(e.observation), fontsize=fs - 0.5, fontstyle="italic")
            whole = list(zip(line.coords[:-1], line.coords[1:], strict=True))
            cands = (line_candidates(_target_half(line, iv_mid), size, gap=plan.size / 400)
                     + line_candidates(whole, size, gap=plan.size / 400))
            placer.place(str(e.observation), cands, fontsize=fs - 0.5, color=EDGE, zorder=12,
                         fontstyle="italic")

    plan.placer = place_labels(ax, fs, block, place)
    handles = [
        *plan.legend,
        Line2D([], [], color=EDGE, marker="o", mfc="white", ls="none", label="region (node)"),
        Line2D([], [], color=EDGE, lw=0.9, marker=">", markersize=5,
               label="edge of G (label: observation read)"),
    ]
    add_legend(ax, handles, max(fs - 0.5, 6.5))
    ax._beamfilter_plan = plan
    return ax


def _midpoints(g: RegionGraph) -> list[Point2]:
    by_id = {iv.id: iv for iv in g.decomposition.intervals}
    return [by_id[e.interval].midpoint for e in g.edges]


def _target_half(line: LineString, crossing: Point2) -> list[tuple[Point2, Point2]]:
    """The segments of ``line`` between its crossing point and its end (the target side)."""
    t = line.project(Point(crossing))
    length = line.length
    part = substring(line, t + 0.12 * (length - t), t + 0.85 * (length - t))
    coords = list(part.coords) if part.geom_type == "LineString" else [crossing, crossing]
    segs = [(coords[k], coords[k + 1]) for k in range(len(coords) - 1)]
    return segs or [(crossing, tuple(line.coords)[-1])]


def _around(p: Point2, w: float, h: float) -> list[Point2]:
    """Positions beside a node: right, left, above, below, then the diagonals."""
    dx, dy = 0.5 * w + 0.6 * h, 0.9 * h
    return [(p[0] + dx, p[1]), (p[0] - dx, p[1]), (p[0], p[1] + dy), (p[0], p[1] - dy),
            (p[0] + dx, p[1] + dy), (p[0] - dx, p[1] + dy), (p[0] + dx, p[1] - dy),
            (p[0] - dx, p[1] - dy)]


def _arrowhead(ax: Any, line: LineString, at: float, size: float) -> Any:
    """An arrowhead on ``line`` at fraction ``at`` of its length, pointing along it."""
    from matplotlib.patches import FancyArrowPatch

    if line.length <= 0:
        return None
    a = line.interpolate(at * line.length)
    b = line.interpolate(min(line.length, at * line.length + 0.01 * size))
    return ax.add_patch(FancyArrowPatch((a.x, a.y), (b.x, b.y), arrowstyle="-|>",
                                        mutation_scale=8, color=EDGE, lw=0, zorder=11.5,
                                        shrinkA=0, shrinkB=0))
