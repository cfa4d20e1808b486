"""The floor plan as SVG, drawn from the decomposition's polygons (no matplotlib needed).

Every region is a ``<path class="region" id="region-r3" data-region="r3">``; the dashboard and the
report highlight the possible regions by adding the class ``possible`` to those paths. Beams are
drawn with their labels; a directed beam gets an arrow showing its *positive* crossing direction
(from the right side of ``p → q`` to its left side, docs/environments.md). Unbounded
environments are clipped to a box around what was drawn, as in :mod:`beamfilter.plotting`.
"""

from __future__ import annotations

import math
from html import escape

import shapely
from shapely.geometry import Polygon

from beamfilter.geometry.decomposition import Decomposition

__all__ = ["plan_svg", "view_box"]

WIDTH = 1000.0


def view_box(d: Decomposition) -> tuple[float, float, float, float]:
    """``(xmin, ymin, xmax, ymax)`` of what to draw: the wall, or a box around everything."""
    env = d.environment
    if env.bounded:
        xmin, ymin, xmax, ymax = env.wall.bounds
        return (float(xmin), float(ymin), float(xmax), float(ymax))
    xs: list[float] = []
    ys: list[float] = []
    for o in env.obstacles:
        xs += [p[0] for p in o.polygon]
        ys += [p[1] for p in o.polygon]
    for iv in d.intervals:
        xs += [iv.start[0], iv.end[0]]
        ys += [iv.start[1], iv.end[1]]
    for r in d.regions:
        xs.append(r.sample[0])
        ys.append(r.sample[1])
    if not xs:
        return (-1.0, -1.0, 1.0, 1.0)
    # rays end on the far virtual wall: keep the box around the finite things plus a margin
    finite_x = [p[0] for o in env.obstacles for p in o.polygon] + [r.sample[0] for r in d.regions]
    finite_y = [p[1] for o in env.obstacles for p in o.polygon] + [r.sample[1] for r in d.regions]
    for b in env.beams:
        finite_x.append(b.p[0])
        finite_y.append(b.p[1])
    xs, ys = finite_x or xs, finite_y or ys
    pad = 0.3 * max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    return (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)


class _Frame:
    def __init__(self, box: tuple[float, float, float, float]) -> None:
        self.xmin, self.ymin, self.xmax, self.ymax = box
        span = max(self.xmax - self.xmin, 1e-12)
        self.scale = WIDTH / span
        self.height = max((self.ymax - self.ymin) * self.scale, 1.0)

    def xy(self, x: float, y: float) -> tuple[float, float]:
        return ((x - self.xmin) * self.scale, (self.ymax - y) * self.scale)

    def ring(self, coords: object) -> str:
        pts = [self.xy(float(x), float(y)) for x, y in list(coords)[:-1]]  # type: ignore[call-overload]
        if not pts:
            return ""
        head = f"M{pts[0][0]:.2f},{pts[0][1]:.2f}"
        return head + "".join(f"L{x:.2f},{y:.2f}" for x, y in pts[1:]) + "Z"

    def polygon(self, poly: object) -> str:
        parts = []
        for g in shapely.get_parts(poly):
            if not isinstance(g, Polygon) or g.is_empty:
                continue
            parts.append(self.ring(g.exterior.coords))
            parts.extend(self.ring(h.coords) for h in g.interiors)
        return "".join(parts)


def plan_svg(d: Decomposition, *, possible: tuple[str, ...] | list[str] = (),
             element_id: str = "plan", title: str | None = None) -> str:
    """The SVG text of the floor plan with ``possible`` regions marked.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.plan import Plan
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> svg = plan_svg(Plan(env).decomposition, possible=["r2"])
    >>> svg.count('<path class="region'), 'class="region possible" id="region-r2"' in svg
    (2, True)
    """
    env = d.environment
    box = view_box(d)
    frame = _Frame(box)
    clip = shapely.box(*box)
    diag = math.hypot(box[2] - box[0], box[3] - box[1])
    font = max(12.0, min(28.0, WIDTH / 40))
    hl = set(possible)
    out: list[str] = [
        f'<svg xmlns="http://www.w3.org/2000/svg" id="{escape(element_id)}" class="plan" '
        f'viewBox="-20 -20 {WIDTH + 40:.2f} {frame.height + 40:.2f}" '
        f'role="img" aria-label="floor plan">',
    ]
    if title:
        out.append(f"<title>{escape(title)}</title>")
    out.append('<defs><marker id="arrow" viewBox="0 0 10 10" refX="8" refY="5" '
               'markerWidth="6" markerHeight="6" orient="auto-start-reverse">'
               '<path d="M0,0L10,5L0,10Z" class="arrowhead"/></marker></defs>')
    out.append('<g class="regions">')
    for r in d.regions:
        poly = r.polygon if env.bounded else r.polygon.intersection(clip)
        cls = "region possible" if r.id in hl else "region"
        out.append(f'<path class="{cls}" id="region-{r.id}" data-region="{r.id}" '
                   f'fill-rule="evenodd" d="{frame.polygon(poly)}"><title>{r.id}</title></path>')
    out.append("</g>")
    if env.bounded:
        out.append(f'<path class="wall" d="{frame.ring(env.wall.exterior.coords)}"/>')
    out.append('<g class="obstacles">')
    for o in env.obstacles:
        out.append(f'<path class="obstacle" id="obstacle-{escape(o.id)}" '
                   f'd="{frame.ring(o.shape.exterior.coords)}"><title>{escape(o.id)}</title>'
                   "</path>")
    out.append("</g>")
    out.append('<g class="beams">')
    for b in env.beams:
        seg = b.segment.intersection(clip) if not env.bounded else b.segment
        if seg.is_empty or seg.geom_type != "LineString":
            continue
        coords = list(seg.coords)
        (x0, y0), (x1, y1) = coords[0], coords[-1]
        p, q = frame.xy(x0, y0), frame.xy(x1, y1)
        cls = "beam directed" if b.directed else "beam"
        out.append(f'<line class="{cls}" id="beam-{escape(b.id)}" data-label="{escape(b.label)}" '
                   f'x1="{p[0]:.2f}" y1="{p[1]:.2f}" x2="{q[0]:.2f}" y2="{q[1]:.2f}">'
                   f"<title>{escape(b.id)}: {escape(b.label)}</title></line>")
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        ux, uy = b.direction
        nx, ny = -uy, ux  # the left side of p → q: where a positive crossing goes
        off = 0.025 * diag
        if b.directed:
            a0 = frame.xy(mx - 0.6 * off * nx, my - 0.6 * off * ny)
            a1 = frame.xy(mx + off * nx, my + off * ny)
            out.append(f'<line class="beam-arrow" x1="{a0[0]:.2f}" y1="{a0[1]:.2f}" '
                       f'x2="{a1[0]:.2f}" y2="{a1[1]:.2f}" marker-end="url(#arrow)"/>')
        t = frame.xy(mx + 0.3 * off * ux - 0.9 * off * nx, my + 0.3 * off * uy - 0.9 * off * ny)
        out.append(f'<text class="beam-label" x="{t[0]:.2f}" y="{t[1]:.2f}" '
                   f'font-size="{font:.1f}">{escape(b.label)}</text>')
    out.append("</g>")
    out.append('<g class="region-labels">')
    for r in d.regions:
        x, y = frame.xy(*r.sample)
        out.append(f'<text class="region-label" x="{x:.2f}" y="{y:.2f}" '
                   f'font-size="{0.8 * font:.1f}">{r.id}</text>')
    out.append("</g></svg>")
    return "".join(out)


#: The plan's default look; the dashboard and the report include it.
PLAN_CSS = """
.plan { width: 100%; height: auto; background: #fff; }
.plan .region { fill: #eef3f8; stroke: #c9d3de; stroke-width: 1; transition: fill .25s; }
.plan .region.possible { fill: #f4a259; }
.plan .region.impossible { fill: #f2b8b5; }
.plan .wall { fill: none; stroke: #333; stroke-width: 3; }
.plan .obstacle { fill: #7a7a7a; stroke: #555; stroke-width: 1; }
.plan .beam { stroke: #c0392b; stroke-width: 3; stroke-dasharray: 10 5; }
.plan .beam.directed { stroke-dasharray: none; }
.plan .beam-arrow { stroke: #c0392b; stroke-width: 2; }
.plan .arrowhead { fill: #c0392b; }
.plan .beam-label { fill: #922b21; font-family: sans-serif; font-weight: bold; }
.plan .region-label { fill: #334; font-family: sans-serif; text-anchor: middle;
  dominant-baseline: middle; pointer-events: none; }
"""
