"""The graph layer: the region graph ``G`` and what is built on it before any filter runs.

It owns :mod:`~beamfilter.graph.region_graph` (``region_graph(decomposition)``: the labelled
multigraph over the regions, with its edges as integer arrays for the kernels),
:mod:`~beamfilter.graph.products` (the configuration spaces of several bodies, labelled or not,
as integer codes) and :mod:`~beamfilter.graph.sample_paths` (``G`` embedded in the free space: a
polyline per edge, and the polyline of a walk). It imports only the geometry below it; the
filters and the topology above read it (CONTRIBUTING.md).
"""
