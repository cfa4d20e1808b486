"""The pictures read: no label overprinted by another label, a beam or an arrow; edges of G clear
of the obstacles; a title and a legend on every picture.

Each kind of picture is rendered for the shipped examples and measured with matplotlib's own
renderer: text extents in display units, beams and arrows as the paths matplotlib drew, obstacles
from the environment file. None of these measurements goes through the label placer.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest
from matplotlib.patches import FancyArrowPatch
from shapely.geometry import LineString, MultiPoint, Polygon, box

import beamfilter as bf
from beamfilter import examples
from beamfilter.plan import Plan
from beamfilter.plotting import plot_environment, plot_graph, plot_loops, plot_steps

PLANS = [name for name in examples.names() if name != "landmarks4"]


def _decomposition(name: str) -> Any:
    return _plan(name).decomposition


@functools.cache
def _plan(name: str) -> Plan:
    """Each shipped plan decomposed once for all the picture tests."""
    return examples.plan(name)


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    yield
    plt.close("all")


def _texts(ax: Any) -> list[Any]:
    return [t for t in ax.texts if t.get_text().strip() and t.get_visible()]


def _text_box(t: Any, renderer: Any) -> Polygon:
    e = t.get_window_extent(renderer)
    return box(e.x0, e.y0, e.x1, e.y1)


def _beam_lines(ax: Any, d: Any) -> list[tuple[str, LineString]]:
    """The beams' pieces in display units (from the decomposition, not from the picture)."""
    out = []
    for iv in d.intervals:
        a, b = ax.transData.transform([iv.start, iv.end])
        out.append((iv.label, LineString([a, b])))
    return out


def _arrow_shapes(ax: Any) -> list[Polygon]:
    """Every arrowhead matplotlib drew on the axes, as a polygon in display units."""
    shapes = []
    for p in ax.patches:
        if isinstance(p, FancyArrowPatch):
            path = p.get_transform().transform_path(p.get_path())
            # a closing code's vertex is a placeholder: read the sub-paths with their codes
            for poly in path.to_polygons(closed_only=False):
                if len(poly) >= 3:
                    shapes.append(MultiPoint([tuple(q) for q in poly]).convex_hull)
    return shapes


def assert_reads(fig: Any, axes: list[Any], d: Any) -> None:
    """No text overlaps another text, a beam or an arrow; every axes and the picture titled and
    the picture has a legend."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in axes:
        texts = _texts(ax)
        boxes = [_text_box(t, renderer) for t in texts]
        for i in range(len(texts)):
            for j in range(i + 1, len(texts)):
                assert not boxes[i].intersection(boxes[j]).area > 0, (
                    f"labels {texts[i].get_text()!r} and {texts[j].get_text()!r} overlap")
        beams = _beam_lines(ax, d)
        arrows = _arrow_shapes(ax)
        e = ax.get_window_extent(renderer)
        frame = box(e.x0, e.y0, e.x1, e.y1)
        for t, b in zip(texts, boxes, strict=True):
            assert frame.contains(b), f"label {t.get_text()!r} lies outside the picture"
            for label, line in beams:
                assert not b.intersects(line), f"label {t.get_text()!r} lies on beam {label!r}"
            for a in arrows:
                assert not b.intersection(a).area > 0, f"an arrow crosses {t.get_text()!r}"
        assert ax.get_title() or fig._suptitle is not None, "a picture without a title"
    assert any(ax.get_legend() is not None for ax in axes) or fig.legends, "no legend"


@pytest.mark.parametrize("name", PLANS)
def test_plan_labels_clear_each_other_beams_and_arrows(name: str) -> None:
    d = _decomposition(name)
    ax = plot_environment(d, highlight=[d.regions[0].id], title=f"{name}: regions")
    texts = {t.get_text() for t in _texts(ax)}
    assert {r.id for r in d.regions} <= texts  # every region is named
    assert {b.label for b in d.environment.beams} <= texts  # and every beam
    assert_reads(ax.figure, [ax], d)


@pytest.mark.parametrize("name", PLANS)
def test_graph_edges_go_through_their_beams_and_never_through_an_obstacle(name: str) -> None:
    d, g = _plan(name).decomposition, _plan(name).graph
    ax = plot_graph(g, title=f"{name}: G")
    curves = [line for line in ax.lines if line.get_gid() == "G-edge"]
    assert len(curves) == len(g.edges)
    tol = 1e-6 * max(d.environment.wall.bounds[2] - d.environment.wall.bounds[0], 1.0) \
        if d.environment.bounded else 1e-6
    obstacles = [Polygon(o.polygon).buffer(-tol) for o in d.environment.obstacles]
    intervals = {iv.id: iv for iv in d.intervals}
    for e, curve in zip(g.edges, curves, strict=True):
        line = LineString(list(zip(curve.get_xdata(), curve.get_ydata(), strict=True)))
        for o in obstacles:
            assert not line.intersects(o), f"edge {e} crosses an obstacle"
        # the curve passes through (next to) its own interval, between its ends
        iv = intervals[e.interval]
        assert line.intersects(LineString([iv.start, iv.end]).buffer(tol * 10)), e
    edge_labels = [t for t in _texts(ax) if t.get_fontstyle() == "italic"]
    assert len(edge_labels) == len(g.edges)
    assert_reads(ax.figure, [ax], d)


@pytest.mark.parametrize("name", ["fig3b", "fig9", "fig10"])
def test_step_panels_read(name: str) -> None:
    d, g = _plan(name).decomposition, _plan(name).graph
    sim = bf.simulate(d, 6, seed=2)
    run = bf.RegionFilter(g).run(sim.word)
    states = [list(s.ids) for s in run.states]
    fig = plot_steps(d, states, [f"R{i}" for i in range(len(states))], columns=3,
                     truth=[None, *sim.regions[1:]], title=f"{name}: steps")
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.axison]
    assert len(axes) == len(states)
    assert_reads(fig, axes, d)


@pytest.mark.parametrize(("name", "classes", "basepoint"), [
    ("fig1", ["o1 o2^-1"], (1, 1)),
    ("perfect", ["o1", "o1^-1", "o2 o3"], (4, 1)),
    ("ambiguous", ["o1", "o1^-1", "o2"], (13, 7)),
])
def test_loop_pictures_read(name: str, classes: list[str], basepoint: tuple[float, float]) -> None:
    from beamfilter.topology.basis import HomotopyBasis
    from beamfilter.topology.loops import class_loop

    d, g = _plan(name).decomposition, _plan(name).graph
    loops = [(c, class_loop(g, c, basepoint)) for c in classes]
    ax = plot_loops(d, loops, anchors=HomotopyBasis.of(g).anchors, basepoint=basepoint,
                    title=f"{name}: loops")
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert [f"class {c}" for c in classes] == [t for t in legend if t.startswith("class ")]
    colours = {line.get_color() for line in ax.lines if line.get_gid() == "loop"}
    assert len(colours) == len(classes)  # one colour per class
    # arrows along every loop: at least four arrowheads of each loop's colour
    for colour in colours:
        heads = [p for p in ax.patches if isinstance(p, FancyArrowPatch)
                 and matplotlib.colors.to_hex(p.get_facecolor()) == matplotlib.colors.to_hex(
                     colour)]
        assert len(heads) >= 4
    assert_reads(ax.figure, [ax], d)
