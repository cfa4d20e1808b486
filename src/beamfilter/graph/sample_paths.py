"""Sample paths: an embedding of the region graph ``G`` in the free space (paper Sec. 5.3,
docs/homotopy-basis.md).

For every edge ``e`` of ``G``, :func:`edge_paths` gives a polyline from the sample point of region
``e.source`` to the sample point of ``e.target`` that stays inside those two regions and crosses
exactly one beam, exactly once: ``e``'s own interval, at its midpoint, in ``e``'s direction. The
crossing words of these paths with the imaginary rays of docs/homotopy-basis.md are what the general
method maps walks of ``G`` to. :func:`walk_path` joins them, with the paths inside one region of
:mod:`beamfilter.geometry.region_paths`, into the picture of a walk (the paper's Fig. 22b).

The path of the edge going back over the same interval is the same polyline reversed, so the two
edges' crossing words are inverse to each other. Results are kept per graph
(:func:`~beamfilter.caching.cached_on`).
"""

from __future__ import annotations

from collections.abc import Sequence

from beamfilter.caching import cached_on
from beamfilter.environment import Point2
from beamfilter.errors import PathError
from beamfilter.geometry.region_paths import interval_path, sample_connector
from beamfilter.graph.region_graph import RegionGraph

__all__ = ["edge_paths", "walk_path"]


def edge_paths(graph: RegionGraph) -> tuple[tuple[Point2, ...], ...]:
    """One sample path per edge of ``G``, in the order of ``graph.edges``.

    Each path starts at the sample point of the edge's source region, ends at the sample point of
    its target region, stays inside those two regions and crosses exactly the edge's interval,
    once, at its midpoint, from the source side to the target side.

    Parameters
    ----------
    graph
        The region graph.

    Returns
    -------
    tuple of polylines
        ``paths[k]`` belongs to ``graph.edges[k]``.

    Raises
    ------
    SamplePathError
        If some region's points can only be joined through a passage narrower than the
        environment's tolerance.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate import polyline_crossings
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> d = decompose(env)
    >>> g = region_graph(d)
    >>> paths = edge_paths(g)
    >>> paths[0][0] == d.regions[g.edges[0].source].sample
    True
    >>> [str(c.observation) for c in polyline_crossings(d, paths[0])]
    ['a']
    >>> paths[1] == paths[0][::-1]
    True
    """
    return cached_on(graph, _edge_paths)


def _edge_paths(graph: RegionGraph) -> tuple[tuple[Point2, ...], ...]:
    d = graph.decomposition
    by_interval = {iv.id: iv for iv in d.intervals}
    out = []
    for e in graph.edges:
        right_to_left = interval_path(d, by_interval[e.interval])
        out.append(right_to_left if e.forward else right_to_left[::-1])
    return tuple(out)


def walk_path(graph: RegionGraph, edge_indices: Sequence[int], start: Point2 | None = None,
              end: Point2 | None = None) -> tuple[Point2, ...]:
    """The polyline of a walk of ``G``: the sample paths of its edges, joined end to end.

    With ``start`` the path begins there (joined to the first region's sample point inside that
    region), with ``end`` it finishes there; otherwise it begins and ends at sample points.

    Parameters
    ----------
    graph
        The region graph.
    edge_indices
        Indices into ``graph.edges``; each edge must start where the previous one ends.
    start, end
        Optional end points, in the walk's first and last region.

    Returns
    -------
    tuple of points

    Raises
    ------
    PathError
        If consecutive edges do not meet, or an empty walk has ``start`` and ``end`` in different
        regions.
    LocationError
        If ``start`` or ``end`` is not in the walk's first or last region.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> from beamfilter.graph.region_graph import region_graph
    >>> from beamfilter.simulate import polyline_crossings
    >>> env = Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                   beams=(Beam("a", (2, 0), (2, 2), label="a", directed=True),))
    >>> d = decompose(env)
    >>> g = region_graph(d)
    >>> path = walk_path(g, [1, 0], start=(1, 0.5), end=(1, 1.5))   # r1 -> r2 -> r1
    >>> [str(c.observation) for c in polyline_crossings(d, path)], path[0], path[-1]
    (["a'", 'a'], (1.0, 0.5), (1.0, 1.5))
    """
    d = graph.decomposition
    edges = [graph.edges[int(k)] for k in edge_indices]
    for k in range(1, len(edges)):
        if edges[k - 1].target != edges[k].source:
            raise PathError(
                f"edge {edge_indices[k]} starts in {graph.region_ids[edges[k].source]} but edge "
                f"{edge_indices[k - 1]} ends in {graph.region_ids[edges[k - 1].target]}",
                where="walk")
    if not edges:
        if start is None and end is None:
            return ()
        if start is None or end is None:
            point = _point(start if start is not None else end)  # type: ignore[arg-type]
            return (point,)
        s, t = _point(start), _point(end)
        r = d.locate(*s).index
        if d.locate(*t).index != r:
            raise PathError(f"an empty walk cannot go from {s} to {t}: different regions",
                            where="walk")
        # through the sample point, as the classes are computed (the direct path may wind
        # differently in a region that is not simply connected)
        return _join([sample_connector(d, r, s), sample_connector(d, r, t, leaving=True)])
    paths = edge_paths(graph)
    pieces: list[tuple[Point2, ...]] = []
    if start is not None:
        pieces.append(sample_connector(d, edges[0].source, _point(start)))
    pieces.extend(paths[int(k)] for k in edge_indices)
    if end is not None:
        pieces.append(sample_connector(d, edges[-1].target, _point(end), leaving=True))
    return _join(pieces)


def _join(pieces: Sequence[Sequence[Point2]]) -> tuple[Point2, ...]:
    out: list[Point2] = list(pieces[0]) if pieces else []
    for piece in pieces[1:]:
        out.extend(piece[1:] if out and piece and piece[0] == out[-1] else piece)
    return tuple(out)


def _point(p: Sequence[float]) -> Point2:
    return (float(p[0]), float(p[1]))
