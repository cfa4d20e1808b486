"""Sample points of regions: far from every beam, wall and obstacle (docs/environments.md).

GEOS's interior point of a face is kept when it is at least the wanted clearance from the
region's boundary and from the beams inside the region; elsewhere the centre of (nearly) the
largest disc inside the region is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

__all__ = ["Boundaries", "clearances", "roomier_samples"]


@dataclass(frozen=True)
class Boundaries:
    """Segments ``a → b`` and the face each one bounds (``face`` indexes ``n`` faces)."""

    a: np.ndarray
    b: np.ndarray
    face: np.ndarray
    n: int

    @classmethod
    def of(cls, a: np.ndarray, b: np.ndarray, face: np.ndarray, n: int) -> Boundaries:
        """The segments sorted by face, so that :meth:`subset` can slice them."""
        order = np.argsort(face, kind="stable")
        return cls(a[order], b[order], face[order], n)

    def subset(self, which: np.ndarray) -> Boundaries:
        """The segments of faces ``which`` (sorted by face), renumbered ``0 … len(which) - 1``."""
        lo = np.searchsorted(self.face, which, side="left")
        counts = np.searchsorted(self.face, which, side="right") - lo
        total = int(counts.sum())
        run = np.repeat(lo - np.r_[0, np.cumsum(counts)[:-1]], counts) + np.arange(total)
        return Boundaries(self.a[run], self.b[run], np.repeat(np.arange(len(which)), counts),
                          len(which))


def clearances(walls: Boundaries, points: np.ndarray) -> np.ndarray:
    """Distance from each face's point (``points[k]`` for face ``k``) to the face's segments."""
    clear = np.full(walls.n, np.inf)
    np.minimum.at(clear, walls.face, _segment_distance(points[walls.face], walls.a, walls.b))
    return clear


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Point-to-segment distances, row by row, in GEOS's own arithmetic (``Distance::
    pointToSegment``), so that a clearance is what ``shapely.distance`` would say."""
    d = b - a
    len2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    pa, pb = p - a, p - b
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (pa[:, 0] * d[:, 0] + pa[:, 1] * d[:, 1]) / len2
        s = ((a[:, 1] - p[:, 1]) * d[:, 0] - (a[:, 0] - p[:, 0]) * d[:, 1]) / len2
    to_a = np.sqrt(pa[:, 0] * pa[:, 0] + pa[:, 1] * pa[:, 1])
    to_b = np.sqrt(pb[:, 0] * pb[:, 0] + pb[:, 1] * pb[:, 1])
    inner = np.abs(s) * np.sqrt(len2)
    return np.where((len2 == 0) | (r <= 0.0), to_a, np.where(r >= 1.0, to_b, inner))


def roomier_samples(shapes: np.ndarray, walls: Boundaries, slits: dict[int, np.ndarray],
                    want: float, crowded: np.ndarray, samples: np.ndarray,
                    clear: np.ndarray) -> None:
    """Move crowded sample points (in place) to the centre of (nearly) the largest disc in their
    region: then at least ``min(want, r / 2)`` from its boundary and the beams inside it, for
    ``r`` the radius of the largest disc.

    ``slits[k]``: the ``(m, 2, 2)`` beam pieces inside face ``k``, which its polygon lacks.
    GEOS's interior point is the middle of the widest horizontal chord, which can lie close to a
    beam crossing the region or ending inside it; GEOS's maximum inscribed circle is vectorised,
    so all crowded regions are done in one call.
    """
    shape = shapes[crowded].copy()
    for k, r in enumerate(crowded.tolist()):
        part = shape[k]
        if r in slits:
            # the beams inside the region are slits: keep away from them as from its boundary
            lines = shapely.linestrings(slits[r])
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
        room = clearances(walls.subset(which), centres)
        better = room > clear[which]
        samples[which[better]] = centres[better]
        clear[which[better]] = room[better]
        todo = todo[clear[which] < want]
        if not len(todo):
            break
