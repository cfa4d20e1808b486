"""Where a polyline crosses the beams (docs/simulate.md): the exact one-segment-at-a-time reader.

:func:`polyline_crossings` reads the crossings of any polyline in ``X`` (a user's path, a drawn
loop, a simulated walk) in order along it, each with its interval, beam and direction, and
refuses every doubtful one (a path that leaves ``X``, runs along or grazes a beam, passes through
a beam's end or a crossing of two beams, or has a vertex on a beam). :class:`DecompositionRegions`
finds the interval of a beam at a point by a sorted lookup along each beam, and so the regions on
its two sides. ``CLEARANCE`` and ``MIN_ANGLE`` are the margins the simulator keeps so that none of
its walks is ever doubtful.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import shapely
from shapely.geometry import LineString

from beamfilter.caching import cached_on
from beamfilter.environment import Environment, Point2
from beamfilter.errors import BeamfilterError, PathError
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.observation import Observation

__all__ = ["CLEARANCE", "MIN_ANGLE", "Crossing", "DecompositionRegions", "beam_vertices",
           "polyline_crossings"]

#: Paths keep this many environment tolerances away from beam crossing points, beam ends, walls
#: and obstacles, and never cross a beam at a shallower angle than MIN_ANGLE radians.
CLEARANCE = 50.0
MIN_ANGLE = 1e-3


def beam_vertices(env: Environment) -> np.ndarray:
    """Every beam end and every crossing point of two beams, as a ``(k, 2)`` array."""
    beams = env.beams
    if not beams:
        return np.zeros((0, 2))
    p = np.array([b.p for b in beams], dtype=float)
    q = np.array([b.q for b in beams], dtype=float)
    tree = shapely.STRtree(shapely.linestrings(np.stack([p, q], axis=1)))
    i, j = tree.query(shapely.linestrings(np.stack([p, q], axis=1)))
    keep = i < j
    i, j = i[keep], j[keep]
    r, s = q[i] - p[i], q[j] - p[j]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    w = p[j] - p[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / den
        u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / den
    hit = (den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    crossings = p[i[hit]] + t[hit, None] * r[hit]
    return np.concatenate([p, q, crossings])


@dataclass(frozen=True, slots=True)
class Crossing:
    """One beam crossing along a path: where, which interval, and which way."""

    point: Point2
    interval: str
    beam: str
    observation: Observation
    forward: bool  # from the beam's right side to its left side



class DecompositionRegions:
    """The regions a decomposition gives: the intervals' sides, found by a sorted lookup.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> from beamfilter.geometry.decomposition import decompose
    >>> d = decompose(Environment(boundary=((0, 0), (4, 0), (4, 2), (0, 2)),
    ...                           beams=(Beam("a", (2, 0), (2, 2), label="a"),)))
    >>> truth = DecompositionRegions(d)
    >>> right, left = truth.sides(np.array([0]), np.array([[2.0, 1.0]]))
    >>> d.regions[int(right[0])].id, d.regions[int(left[0])].id, truth.region_at(1, 1)
    ('r2', 'r1', 0)
    """

    def __init__(self, d: Decomposition) -> None:
        self._d = d
        env = d.environment
        index = {b.id: k for k, b in enumerate(env.beams)}
        p = np.array([b.p for b in env.beams], dtype=float).reshape(-1, 2)
        q = np.array([b.q for b in env.beams], dtype=float).reshape(-1, 2)
        self._p, self._dir = p, q - p
        ivs = d.intervals
        beam = np.array([index[iv.beam] for iv in ivs], dtype=np.int64)
        start = np.array([iv.start for iv in ivs], dtype=float).reshape(-1, 2)
        key = beam * 4.0 + self._param(beam, start)
        order = np.argsort(key, kind="stable")
        self._keys = key[order]
        self._order = order
        self._right = np.array([iv.right for iv in ivs], dtype=np.int64)
        self._left = np.array([iv.left for iv in ivs], dtype=np.int64)
        self._ids = np.array([iv.id for iv in ivs], dtype=object)

    def _param(self, beams: np.ndarray, points: np.ndarray) -> np.ndarray:
        d = self._dir[beams]
        rel = points - self._p[beams]
        t = (rel * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300)
        return np.clip(t, 0.0, 1.0)

    def interval_at(self, beams: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Indices into ``d.intervals`` of the pieces of ``beams`` at ``points``."""
        if len(beams) == 0:
            return np.zeros(0, dtype=np.int64)
        if len(self._keys) == 0:
            raise BeamfilterError("the decomposition has no intervals to cross")
        key = beams * 4.0 + self._param(beams, points)
        pos = np.clip(np.searchsorted(self._keys, key, side="right") - 1, 0, len(self._keys) - 1)
        # a point before the first piece's start (by rounding) belongs to that first piece
        low = np.floor(self._keys[pos] / 4.0) < beams
        pos = np.where(low & (pos + 1 < len(self._keys)), pos + 1, pos)
        return self._order[pos]

    def interval_ids(self, beams: np.ndarray, points: np.ndarray) -> np.ndarray:
        return self._ids[self.interval_at(beams, points)]

    def region_at(self, x: float, y: float) -> int:
        return self._d.locate(x, y).index

    def sides(self, beams: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        iv = self.interval_at(beams, points)
        return self._right[iv], self._left[iv]



def polyline_crossings(d: Decomposition, path: Sequence[Point2]) -> tuple[Crossing, ...]:
    """The beam crossings of a polyline in ``X``, in order along it, read one segment at a time
    and refusing every doubtful one.

    Raises
    ------
    PathError
        If the polyline leaves ``X``, passes through a beam crossing point or end, or runs along
        a beam.
    """
    env = d.environment
    if len(path) >= 2 and not env.free_space.covers(LineString(path)):
        raise PathError("the path leaves the free space X")
    pts = np.array(path, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not env.beams:
        return ()
    a, b = pts[:-1], pts[1:]
    lookup = cached_on(d, DecompositionRegions)
    hits = _exact_hits(d, a, b)
    if len(hits.segment) == 0:
        return ()
    ids = lookup.interval_ids(hits.beam, hits.point)
    beams = env.beams
    out = []
    for k in range(len(hits.segment)):
        bm = beams[int(hits.beam[k])]
        fwd = bool(hits.forward[k])
        obs = Observation(bm.label, negative=bm.directed and not fwd)
        out.append(Crossing((float(hits.point[k, 0]), float(hits.point[k, 1])), str(ids[k]),
                            bm.id, obs, fwd))
    return tuple(out)


def _exact_hits(d: Decomposition, a: np.ndarray, b: np.ndarray) -> _Hits:
    """Crossings of user segments with the beams, in order, refusing every doubtful one."""
    env = d.environment
    tol = env.tolerance
    p, q = (np.array([getattr(bm, e) for bm in env.beams], dtype=float) for e in ("p", "q"))
    vd = b - a
    length = np.hypot(vd[:, 0], vd[:, 1])
    real = np.flatnonzero(length > 0)
    segs = shapely.linestrings(np.stack([a[real], b[real]], axis=1))
    si, bj = cached_on(d, _beam_tree).query(segs, predicate="intersects")
    si = real[si]
    order = np.lexsort((bj, si))
    si, bj = si[order], bj[order]
    r, s = vd[si], q[bj] - p[bj]
    w = p[bj] - a[si]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    slen = np.hypot(s[:, 0], s[:, 1])
    nodes = cached_on(d, _beam_nodes)
    keep_t: list[float] = []
    keep_pt: list[tuple[float, float]] = []
    for k in range(len(si)):
        beam = env.beams[int(bj[k])]
        if abs(den[k]) <= 1e-15 * length[si[k]] * slen[k]:
            raise PathError(f"the path runs along beam {beam.id!r}")
        t = (w[k, 0] * s[k, 1] - w[k, 1] * s[k, 0]) / den[k]
        u = (w[k, 0] * r[k, 1] - w[k, 1] * r[k, 0]) / den[k]
        t, u = min(1.0, max(0.0, t)), min(1.0, max(0.0, u))
        pt = (a[si[k], 0] + t * r[k, 0], a[si[k], 1] + t * r[k, 1])
        if float(np.abs(nodes[int(bj[k])] - u).min()) * slen[k] <= tol:
            raise PathError(f"the path passes through an end or crossing point of {beam.id!r}")
        if abs(den[k]) / (length[si[k]] * slen[k]) < MIN_ANGLE:
            raise PathError(f"the path grazes beam {beam.id!r}")
        if min(t, 1 - t) * length[si[k]] <= tol:
            # a vertex on a beam would count the crossing once per segment, or a touch
            raise PathError(f"a vertex of the path lies on beam {beam.id!r}")
        keep_t.append(t)
        keep_pt.append(pt)
    t_arr = np.array(keep_t)
    order = np.lexsort((t_arr, si)) if len(si) else np.zeros(0, dtype=np.int64)
    return _Hits(si[order], bj[order], np.array(keep_pt, dtype=float).reshape(-1, 2)[order],
                 (den < 0)[order])


def _beam_tree(d: Decomposition) -> shapely.STRtree:
    p, q = (np.array([getattr(bm, e) for bm in d.environment.beams], dtype=float).reshape(-1, 2)
            for e in ("p", "q"))
    return shapely.STRtree(shapely.linestrings(np.stack([p, q], axis=1)))


def _beam_nodes(d: Decomposition) -> list[np.ndarray]:
    """For each beam, the parameters along it of its ends and of its crossings with beams."""
    env = d.environment
    verts = beam_vertices(env)
    out = []
    for bm in env.beams:
        (px, py), (qx, qy) = bm.p, bm.q
        dx, dy = qx - px, qy - py
        ll = dx * dx + dy * dy
        t = ((verts[:, 0] - px) * dx + (verts[:, 1] - py) * dy) / ll
        off = np.abs((verts[:, 0] - px) * dy - (verts[:, 1] - py) * dx) / math.sqrt(ll)
        on = (off <= env.tolerance) & (t >= -1e-9) & (t <= 1 + 1e-9)
        out.append(np.concatenate([[0.0, 1.0], t[on]]))
    return out


class _Hits(NamedTuple):
    segment: np.ndarray
    beam: np.ndarray
    point: np.ndarray
    forward: np.ndarray


