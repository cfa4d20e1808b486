"""The geometry layer: the free space ``X`` cut into regions by the beams, exactly.

It owns the decomposition (:mod:`~beamfilter.geometry.decomposition`: ``decompose(env)`` ->
regions, beam intervals, point location), the exact noding and snapping of beams and walls that
the environment's validation uses (:mod:`~beamfilter.geometry.noding`,
:mod:`~beamfilter.geometry.snapping`), the sample point of each region
(:mod:`~beamfilter.geometry.sample_points`), paths inside one region and the stubs that cross one
interval (:mod:`~beamfilter.geometry.region_paths`), and paths through a triangulated polygon
(:mod:`~beamfilter.geometry.triangulation`). It sits just above the model
(:mod:`beamfilter.environment`) and imports nothing above it: the region graph, the filters and
everything else read it (CONTRIBUTING.md).
"""
