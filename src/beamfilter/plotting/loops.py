"""Loops of homotopy classes on the plan, with the imaginary rays of the homotopy basis.

Each loop gets its own colour (a qualitative palette, so no two look alike), direction arrows
along its whole length (``o1`` and ``o1^-1`` differ by them alone), and is drawn shifted a little
to the left of its direction of travel, each loop by its own amount: a loop that goes out and
comes back along the same corridor (always the case by the basepoint) shows two strands side by
side, and loops sharing a stretch run next to each other instead of on top of each other. The
legend names the class of each colour; the rays are dashed and labelled by their obstacle clear of
the loops.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from shapely.geometry import LineString, Point

from beamfilter.environment import Point2
from beamfilter.plotting.labels import LabelPlacer, font_size, line_candidates, place_labels
from beamfilter.plotting.plan import add_legend, draw_plan, new_axes, place_plan_labels

if TYPE_CHECKING:
    from beamfilter.geometry.decomposition import Decomposition

__all__ = ["LOOP_COLOURS", "plot_loops"]

#: Colour-blind-safe qualitative colours (Okabe-Ito, without the beams' red and the yellow
#: that vanishes on the pale regions), then matplotlib's tab10.
LOOP_COLOURS = ("#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
                "#8c564b", "#7f7f7f", "#bcbd22", "#17becf")
RAY = "#555555"


def plot_loops(d: Decomposition, loops: Sequence[tuple[str, Sequence[Point2]]], *,
               anchors: Mapping[str, Point2], basepoint: Point2 | None = None,
               title: str | None = None, ax: Any = None) -> Any:
    """Draw ``loops`` (class name, polyline) on the plan with the rays from ``anchors``.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.topology.basis import HomotopyBasis
    >>> from beamfilter.topology.loops import class_loop
    >>> g = bf.examples.plan("fig1").graph
    >>> loop = class_loop(g, "o1", (1, 1))
    >>> basis = HomotopyBasis.of(g)
    >>> ax = plot_loops(g.decomposition, [("o1", loop)], anchors=basis.anchors, basepoint=(1, 1))
    >>> [t.get_text() for t in ax.get_legend().get_texts()][-1]
    'class o1'
    """
    from matplotlib.lines import Line2D

    ax = ax if ax is not None else new_axes()
    plan = draw_plan(d, ax)
    if title:
        ax.set_title(title, fontsize=9)
    top = ax.get_ylim()[1]
    size = plan.size
    rays: dict[str, LineString] = {}
    for g, (x, y) in anchors.items():
        ax.plot([x, x], [y, top], ls="--", lw=0.8, color=RAY, zorder=2)
        rays[g] = LineString([(x, y), (x, top)])
    n_labels = len(d.regions) + len(d.environment.beams) + 2 * len(anchors)
    fs = font_size(ax, n_labels)
    handles = list(plan.legend)
    blocked: list[Any] = []
    heads: list[Any] = []
    shift = 0.006 * size
    for k, (name, path) in enumerate(loops):
        colour = LOOP_COLOURS[k % len(LOOP_COLOURS)]
        pts = _left_offset(path, shift * (1 + 0.8 * k))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=colour, lw=1.5, zorder=9,
                alpha=0.9, gid="loop")
        line = LineString(pts) if len(pts) > 1 else LineString([pts[0], pts[0]])
        heads += _arrows(ax, line, colour, size)
        blocked.append(line)
        handles.append(Line2D([], [], color=colour, lw=1.5, marker=">", markersize=5,
                              label=f"class {name}"))
    if basepoint is not None:
        ax.plot([basepoint[0]], [basepoint[1]], "o", color="#222222", ms=6, zorder=10)
        blocked.append(Point(basepoint).buffer(0.012 * size))
        handles.insert(len(plan.legend), Line2D([], [], color="#222222", marker="o", ls="none",
                                                label="basepoint"))
    if anchors:
        handles.insert(len(plan.legend), Line2D([], [], color=RAY, ls="--",
                                                label="imaginary ray of an obstacle"))
    def block(placer: LabelPlacer) -> None:
        plan.block_plan(placer)
        placer.block(blocked)
        placer.block_patches(heads)

    def place(placer: LabelPlacer, fs: float) -> None:
        place_plan_labels(plan, placer, fs)
        for g, ray in rays.items():
            (x0, y0), (x1, y1) = ray.coords
            # near the top end of the ray first: the loops wind around the obstacles below
            upper = [((x0, y0 + 0.55 * (y1 - y0)), (x1, y1))]
            size_ = placer.size(g, fontsize=fs, fontstyle="italic")
            placer.place(g, line_candidates(upper, size_, gap=size / 300)
                         + line_candidates([((x0, y0), (x1, y1))], size_, gap=size / 300),
                         fontsize=fs, color=RAY, zorder=8, fontstyle="italic")

    plan.placer = place_labels(ax, fs, block, place)
    add_legend(ax, handles, max(fs - 0.5, 6.5))
    ax._beamfilter_plan = plan
    return ax


def _left_offset(path: Sequence[Point2], d: float) -> list[Point2]:
    """``path`` moved by ``d`` to the left of its direction of travel, its ends kept.

    Each inner vertex moves along the bisector of its two segments' left normals (a mitre,
    capped at 3 d at sharp turns); a vertex where the path turns straight back moves sideways.
    """
    pts = [(float(p[0]), float(p[1])) for p in path]
    pts = [p for k, p in enumerate(pts) if k == 0 or p != pts[k - 1]]
    if len(pts) < 3:
        return pts

    def normal(a: Point2, b: Point2) -> Point2:
        n = math.hypot(b[0] - a[0], b[1] - a[1]) or 1.0
        return (-(b[1] - a[1]) / n, (b[0] - a[0]) / n)

    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        n1, n2 = normal(pts[k - 1], pts[k]), normal(pts[k], pts[k + 1])
        mx, my = n1[0] + n2[0], n1[1] + n2[1]
        m = math.hypot(mx, my)
        if m < 1e-9:  # a U-turn: the two strands are parallel, step sideways
            out.append((pts[k][0] + d * n1[0], pts[k][1] + d * n1[1]))
            continue
        mx, my = mx / m, my / m
        cos_half = max(mx * n1[0] + my * n1[1], 1 / 3)
        out.append((pts[k][0] + d * mx / cos_half, pts[k][1] + d * my / cos_half))
    out.append(pts[-1])
    return out


def _arrows(ax: Any, line: LineString, colour: str, size: float) -> list[Any]:
    """Arrowheads along the whole loop: at least four, one every ~18% of the plan's size."""
    from matplotlib.patches import FancyArrowPatch

    length = line.length
    heads: list[Any] = []
    if length <= 0:
        return heads
    n = max(4, min(16, int(length / (0.18 * size))))
    for k in range(n):
        s = (k + 0.5) * length / n
        a = line.interpolate(s)
        b = line.interpolate(min(length, s + 0.01 * size))
        if a.distance(b) == 0:
            continue
        heads.append(ax.add_patch(FancyArrowPatch((a.x, a.y), (b.x, b.y), arrowstyle="-|>",
                                                  mutation_scale=10, color=colour, lw=0,
                                                  zorder=9.5, shrinkA=0, shrinkB=0)))
    return heads
