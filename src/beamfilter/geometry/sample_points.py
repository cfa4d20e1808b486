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
    beam crossing the region or ending inside it. Two cheap tries come first: the centroid
    (most faces of a beam arrangement are convex, and a convex face's centroid keeps a third of
    the largest disc's radius from its sides) and, for a triangle, its incentre (the centre of
    the largest disc itself). The rest get GEOS's maximum inscribed circle, vectorised, so all
    of them are done in one call, with a tolerance fitted to each face's width.
    """
    shape = shapes[crowded]
    centres = shapely.get_coordinates(shapely.centroid(shape))
    _keep_better(walls, crowded, centres,
                 shapely.contains_xy(shape, centres[:, 0], centres[:, 1]), samples, clear)
    plain = np.array([r not in slits for r in crowded.tolist()], dtype=bool)
    triangle = (plain & (shapely.get_num_coordinates(shape) == 4)
                & (shapely.get_num_interior_rings(shape) == 0))
    if triangle.any():
        corners = shapely.get_coordinates(shape[triangle]).reshape(-1, 4, 2)[:, :3]
        side = np.hypot(*(np.roll(corners, -1, axis=1) - np.roll(corners, 1, axis=1)).T).T
        incentres = (side[:, :, None] * corners).sum(axis=1) / side.sum(axis=1)[:, None]
        inside = shapely.contains_xy(shape[triangle], incentres[:, 0], incentres[:, 1])
        _keep_better(walls, crowded[triangle], incentres, inside, samples, clear)
    # a triangle's incentre is as roomy as its region allows
    rest = np.flatnonzero(~triangle & (clear[crowded] < want))
    if not len(rest):
        return
    shape = shape[rest].copy()
    for k, r in enumerate(crowded[rest].tolist()):
        part = shape[k]
        if r in slits:
            # the beams inside the region are slits: keep away from them as from its boundary
            lines = shapely.linestrings(slits[r])
            # (a thin slit's round caps do not matter: one segment per quarter circle)
            part = part.difference(shapely.union_all(shapely.buffer(lines, want * 1e-3,
                                                                    quad_segs=1)))
        if part.geom_type != "Polygon":  # a clipped or slit region in pieces: its largest
            part = max(shapely.get_parts(part), key=lambda g: g.area)
        shape[k] = part
    # a polygon of area A and perimeter P holding a disc of radius r has r <= 2 A / P, and a
    # convex one r >= A / P: that, an eighth of it, is the tolerance of the first try
    tolerance = np.clip(shapely.area(shape) / shapely.length(shape), want * 1e-6, want) / 8
    todo = np.arange(len(rest))
    for _ in range(2):
        which = crowded[rest[todo]]
        circles = shapely.maximum_inscribed_circle(shape[todo], tolerance[todo])
        centres = shapely.get_coordinates(shapely.get_point(circles, 0))
        _keep_better(walls, which, centres, np.ones(len(which), dtype=bool), samples, clear)
        # within the tolerance of the best radius: once that is at most half the clearance
        # found, the clearance is at least two thirds of the largest disc's radius
        todo = todo[(clear[which] < want) & (tolerance[todo] > clear[which] / 2)]
        if not len(todo):
            break
        tolerance[todo] = np.maximum(clear[crowded[rest[todo]]], want * 1e-6) / 8


def _keep_better(walls: Boundaries, which: np.ndarray, points: np.ndarray, valid: np.ndarray,
                 samples: np.ndarray, clear: np.ndarray) -> None:
    """Take ``points[k]`` as the sample of face ``which[k]`` where it is valid and roomier."""
    room = clearances(walls.subset(which), points)
    better = valid & (room > clear[which])
    samples[which[better]] = points[better]
    clear[which[better]] = room[better]
