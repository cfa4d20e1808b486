"""Label placement: every label of a picture clear of the other labels, the beams and the arrows.

Written by hand rather than with adjustText: adjustText repels labels iteratively and ends where
the forces balance, which leaves overlaps with line segments in crowded plans (the star of beams
of Figs. 9/10), and the pictures promise none. Here each label tries candidate positions in order
of preference (inside its region, along its beam) and takes the first whose box touches nothing
already drawn; the geometry tests are exact (shapely), so a placed label provably clears what it
was told to avoid. When no candidate is clear, the one with the fewest collisions wins, and a
region label placed outside its region gets a leader line to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from beamfilter.environment import Point2
from beamfilter.errors import PictureError

__all__ = ["LabelPlacer", "font_size", "line_candidates", "patch_shapes", "place_labels",
           "region_candidates", "text_boxes_overlap", "visible_part"]

#: Space kept around a label's text, in pixels.
PAD_PX = 1.5


def font_size(ax: Any, n_labels: int) -> float:
    """A font size for an axes: larger on a large axes, smaller when many labels share it."""
    fig = ax.figure
    pos = ax.get_position()
    width_in = pos.width * fig.get_figwidth()
    height_in = pos.height * fig.get_figheight()
    by_size = 2.1 * math.sqrt(width_in * height_in)
    by_crowd = 60.0 / math.sqrt(max(n_labels, 1))
    return float(min(10.0, max(6.0, min(by_size, by_crowd + 2.0))))


class LabelPlacer:
    """Places texts on one axes so that none touches a blocked geometry or another label.

    The axes' limits and aspect must be final (and the figure's layout fixed) before the first
    label is placed, because text sizes are converted to data units once.
    """

    def __init__(self, ax: Any) -> None:
        self.ax = ax
        ax.apply_aspect()
        self.renderer = ax.figure.canvas.get_renderer()
        inv = ax.transData.inverted()
        (x0, y0), (x1, y1) = inv.transform([(0.0, 0.0), (1.0, 1.0)])
        self.per_px = (abs(x1 - x0), abs(y1 - y0))
        (vx0, vx1), (vy0, vy1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        #: The visible part of the axes: a label must lie inside it.
        self.view = shapely.box(vx0, vy0, vx1, vy1)
        self.hard: list[BaseGeometry] = []
        self.soft: list[BaseGeometry] = []
        self.texts: list[Any] = []
        #: Every artist the placer drew (texts and leader lines), to undo a try.
        self.artists: list[Any] = []
        #: Labels that found no clear place.
        self.collisions = 0

    def block(self, geometry: BaseGeometry | Iterable[BaseGeometry], *, soft: bool = False) -> None:
        """Keep labels off ``geometry`` (``soft``: only when a clear place exists)."""
        items = [geometry] if isinstance(geometry, BaseGeometry) else list(geometry)
        (self.soft if soft else self.hard).extend(g for g in items if not g.is_empty)

    def block_patches(self, patches: Iterable[Any]) -> None:
        """Keep labels off patches as matplotlib draws them (arrowheads are sized in points, not
        in data units, so their shape is only known once the layout is)."""
        inv = self.ax.transData.inverted()
        for p in patches:
            self.hard += [shape for shape in patch_shapes(p, inv.transform) if not shape.is_empty]

    def size(self, text: str, **kw: Any) -> tuple[float, float]:
        """Width and height of ``text`` in data units (padding included)."""
        probe = self.ax.text(0, 0, text, **kw)
        ext = probe.get_window_extent(self.renderer)
        probe.remove()
        return ((ext.width + 2 * PAD_PX) * self.per_px[0],
                (ext.height + 2 * PAD_PX) * self.per_px[1])

    def box(self, center: Point2, size: tuple[float, float]) -> Polygon:
        w, h = size
        return shapely.box(center[0] - w / 2, center[1] - h / 2, center[0] + w / 2,
                           center[1] + h / 2)

    def place(self, text: str, candidates: Sequence[Point2], *,
              within: BaseGeometry | None = None, leader_to: Point2 | None = None,
              leader_color: str = "#555555", **kw: Any) -> Any:
        """Draw ``text`` at the best of ``candidates`` (centres, in order of preference).

        ``within``: a candidate whose box leaves this area counts as worse than any clear one
        inside it, and gets a leader line to ``leader_to`` when chosen.
        """
        size = self.size(text, ha="center", va="center", **kw)
        hard = np.array(self.hard, dtype=object)
        soft = np.array(self.soft, dtype=object)
        best: tuple[float, Point2, Polygon] | None = None
        for rank, c in enumerate(candidates):
            b = self.box(c, size)
            cost = 0.0 if self.view.contains(b) else 1000.0
            if len(hard):
                cost += 100.0 * float(np.count_nonzero(shapely.intersects(b, hard)))
            outside = within is not None and not within.contains(b)
            if outside:
                cost += 10.0
            if cost < 100.0 and len(soft):
                cost += 1.0 * float(np.count_nonzero(shapely.intersects(b, soft)))
            cost += rank * 1e-6
            if best is None or cost < best[0]:
                best = (cost, c, b)
            if cost < 1e-3:
                break
        if best is None:
            raise PictureError(f"no candidate position for label {text!r}")
        cost, c, b = best
        if cost >= 1000.0:
            raise PictureError(f"no place inside the picture for label {text!r}")
        if cost >= 100.0:
            self.collisions += 1
        artist = self.ax.text(c[0], c[1], text, ha="center", va="center", **kw)
        self.hard.append(b)
        self.texts.append(artist)
        self.artists.append(artist)
        if within is not None and leader_to is not None and not within.contains(b):
            end = _nearest_on_box(b, leader_to)
            self.artists += self.ax.plot([end[0], leader_to[0]], [end[1], leader_to[1]], lw=0.6,
                                         color=leader_color, zorder=kw.get("zorder", 8) - 0.5)
            self.hard.append(LineString([end, leader_to]))
        return artist


def place_labels(ax: Any, fontsize: float, block: Callable[[LabelPlacer], None],
                 place: Callable[[LabelPlacer, float], None], tries: int = 4) -> LabelPlacer:
    """Run ``place`` with a fresh placer (``block`` tells it what to avoid); while some label
    found no clear place, undo and try again with a font 12% smaller (at least 5 pt)."""
    for attempt in range(tries):
        placer = LabelPlacer(ax)
        block(placer)
        place(placer, fontsize)
        if placer.collisions == 0 or attempt == tries - 1 or fontsize <= 5.0:
            return placer
        for artist in placer.artists:
            artist.remove()
        fontsize = max(5.0, fontsize * 0.88)
    raise AssertionError("unreachable")


def visible_part(polygon: Polygon, view: Polygon) -> Polygon:
    """The largest piece of ``polygon`` inside ``view`` (an unbounded plan's regions reach far
    beyond the picture); ``polygon`` itself when nothing of it shows."""
    part = polygon.intersection(view)
    pieces = [g for g in getattr(part, "geoms", [part]) if g.geom_type == "Polygon"]
    return max(pieces, key=lambda g: g.area) if pieces else polygon


def region_candidates(polygon: Polygon, preferred: Point2, step: float,
                      limit: int = 1200) -> list[Point2]:
    """Points inside ``polygon`` (its pole of inaccessibility first, then a grid by distance),
    then rings around it outside."""
    from shapely.ops import polylabel

    try:
        pole = polylabel(polygon, tolerance=step / 4)
        first: list[Point2] = [(pole.x, pole.y)]
    except Exception:  # a degenerate polygon: fall back on the given point
        first = []
    first.append(preferred)
    minx, miny, maxx, maxy = polygon.bounds
    xs = np.arange(minx + step / 2, maxx, step)
    ys = np.arange(miny + step / 2, maxy, step)
    grid = [(float(x), float(y)) for x in xs for y in ys]
    if grid:
        pts = shapely.points(np.array(grid))
        inside = [grid[k] for k in np.flatnonzero(shapely.contains(polygon, pts))]
    else:
        inside = []
    centre = first[0]
    inside.sort(key=lambda p: math.hypot(p[0] - centre[0], p[1] - centre[1]))
    out = first + inside[: max(0, limit - 24)]
    for k in range(1, 6):  # outside: rings of growing radius around the centre
        r = step * 2.5 * k
        out += [(centre[0] + r * math.cos(a), centre[1] + r * math.sin(a))
                for a in np.linspace(0, 2 * math.pi, 8 + 4 * k, endpoint=False)]
    return out


def line_candidates(segments: Sequence[tuple[Point2, Point2]], size: tuple[float, float],
                    gap: float) -> list[Point2]:
    """Centres beside a polyline of segments: near the middle first, both sides, then farther."""
    w, h = size
    out: list[Point2] = []
    ts = sorted(np.linspace(0.04, 0.96, 24), key=lambda t: abs(t - 0.5))
    order = sorted(range(len(segments)), key=lambda k: -_length(segments[k]))
    for scale in (1.0, 1.7, 2.5, 3.5):
        for k in order:
            (ax_, ay), (bx, by) = segments[k]
            length = _length(segments[k]) or 1.0
            ux, uy = (bx - ax_) / length, (by - ay) / length
            nx, ny = -uy, ux
            d = (abs(nx) * w + abs(ny) * h) / 2 + gap
            for t in ts:
                px, py = ax_ + t * (bx - ax_), ay + t * (by - ay)
                for side in (1, -1):
                    out.append((px + side * scale * d * nx, py + side * scale * d * ny))
    # last: on the line's extension beyond either end (on the obstacle or wall it ends at)
    (ax_, ay), (bx, by) = segments[order[0]]
    length = _length(segments[order[0]]) or 1.0
    ux, uy = (bx - ax_) / length, (by - ay) / length
    along = (abs(ux) * w + abs(uy) * h) / 2 + gap
    for far in (1.0, 1.6, 2.4):
        for (ex, ey), sign in (((bx, by), 1), ((ax_, ay), -1)):
            out.append((ex + sign * far * along * ux, ey + sign * far * along * uy))
    return out


def patch_shapes(patch: Any, transform: Callable[[Any], Any] | None = None) -> list[BaseGeometry]:
    """The pieces of a patch as matplotlib draws them (display units, or ``transform``-ed): the
    convex hull of each sub-path, its vertices read with their codes (a closing code's vertex is
    a placeholder, not a point)."""
    path = patch.get_transform().transform_path(patch.get_path())
    out: list[BaseGeometry] = []
    for poly in path.to_polygons(closed_only=False):
        pts = transform(poly) if transform is not None else poly
        if len(pts) >= 3:
            out.append(shapely.MultiPoint([tuple(q) for q in pts]).convex_hull)
        elif len(pts) == 2:
            out.append(LineString([tuple(q) for q in pts]))
    return out


def text_boxes_overlap(a: Any, b: Any) -> bool:
    """Do two matplotlib bounding boxes (display units) overlap with positive area?"""
    return bool(a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1)


def _length(seg: tuple[Point2, Point2]) -> float:
    return math.hypot(seg[1][0] - seg[0][0], seg[1][1] - seg[0][1])


def _nearest_on_box(box: Polygon, p: Point2) -> Point2:
    q = box.exterior.interpolate(box.exterior.project(Point(p)))
    return (q.x, q.y)
