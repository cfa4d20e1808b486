"""Sample points of regions: far from every beam, wall and obstacle (docs/environments.md).

GEOS's interior point of a face is kept when it is at least the wanted clearance from the
region's boundary and from the beams inside the region; elsewhere the centre of (nearly) the
largest disc inside the region is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import shapely

if TYPE_CHECKING:
    from beamfilter.geometry.decomposition import Interval

__all__ = ["clearances", "roomier_samples"]


def clearances(edges: np.ndarray, points: np.ndarray,
                inner: dict[int, list[Interval]]) -> np.ndarray:
    """Distance from each region's point to the region's boundary and the beams inside it."""
    clear = np.asarray(shapely.distance(points, edges), dtype=float)
    rows = [(r, iv) for r, ivs in inner.items() for iv in ivs]
    if rows:
        owner = np.array([r for r, _ in rows])
        segs = shapely.linestrings(np.array([[iv.start, iv.end] for _, iv in rows], dtype=float))
        np.minimum.at(clear, owner, shapely.distance(points[owner], segs))
    return clear


def roomier_samples(shapes: np.ndarray, edges: np.ndarray, inner: dict[int, list[Interval]],
                     want: float, crowded: np.ndarray, samples: np.ndarray,
                     clear: np.ndarray) -> None:
    """Move crowded sample points (in place) to the centre of (nearly) the largest disc in their
    region: then at least ``min(want, r / 2)`` from its boundary and the beams inside it, for
    ``r`` the radius of the largest disc.

    GEOS's interior point is the middle of the widest horizontal chord, which can lie close to a
    beam crossing the region or ending inside it; GEOS's maximum inscribed circle is vectorised,
    so all crowded regions are done in one call.
    """
    shape = shapes[crowded].copy()
    for k, r in enumerate(crowded.tolist()):
        part = shape[k]
        cuts = inner.get(r, [])
        if cuts:
            # the beams inside the region are slits: keep away from them as from its boundary
            lines = shapely.linestrings(np.array([[iv.start, iv.end] for iv in cuts],
                                                 dtype=float))
            part = part.difference(shapely.union_all(shapely.buffer(lines, want * 1e-3)))
        if part.geom_type != "Polygon":  # a clipped or slit region in pieces: its largest
            part = max(shapely.get_parts(part), key=lambda g: g.area)
        shape[k] = part
    todo = np.arange(len(crowded))
    for attempt in range(2):
        # a second, finer try only where the first found no disc of radius ``want``
        which = crowded[todo]
        tolerance = want / 8 if attempt == 0 else np.maximum(clear[which], want * 1e-6) / 8
        circles = shapely.maximum_inscribed_circle(shape[todo], tolerance)
        centres = shapely.get_coordinates(shapely.get_point(circles, 0))
        room = clearances(edges[which], shapely.points(centres),
                           {k: inner.get(r, []) for k, r in enumerate(which.tolist())})
        better = room > clear[which]
        samples[which[better]] = centres[better]
        clear[which[better]] = room[better]
        todo = todo[clear[which] < want]
        if not len(todo):
            break
