"""Pictures with matplotlib, imported lazily so that ``import beamfilter`` stays light.

- :mod:`~beamfilter.plotting.plan`: the floor plan and the filter's step panels;
- :mod:`~beamfilter.plotting.graph`: the region graph ``G`` drawn through its beam intervals;
- :mod:`~beamfilter.plotting.loops`: loops of homotopy classes with the imaginary rays;
- :mod:`~beamfilter.plotting.labels`: label placement clear of labels, beams and arrows.

Every function takes ``ax=None`` (a new figure when omitted) and returns the axes (or figure)
it drew on; every picture has a title and a legend of its marks.
"""

from __future__ import annotations

from beamfilter.plotting.graph import plot_graph
from beamfilter.plotting.loops import plot_loops
from beamfilter.plotting.plan import plot_environment, plot_steps, save_figure

__all__ = ["plot_environment", "plot_graph", "plot_loops", "plot_steps", "save_figure"]
