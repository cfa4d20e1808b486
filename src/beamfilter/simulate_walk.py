"""The geometry of the ground-truth simulator: where a random body may walk, in bulk.

A :class:`Playfield` is built once per environment from the beams, walls and obstacles as the
environment states them (never from a decomposition): the free space shrunk by the clearance with
a square cut around every beam end and beam crossing point (segments of a walk must lie inside it),
the same minus a band around every beam (where a walk's vertices may lie), and a spatial index of
the beams. :meth:`Playfield.check` then tests many candidate segments in a few vectorised GEOS and
numpy calls and returns their beam crossings, which is what makes the simulator linear in the
number of steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Polygon

from beamfilter.environment import Environment

__all__ = ["BeamHits", "Playfield", "beam_vertices"]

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


@dataclass(frozen=True)
class BeamHits:
    """Crossings of checked segments with beams: segment index, parameter along the segment
    (0 at its start), beam index, crossing point, and whether it goes right-to-left."""

    segment: np.ndarray
    t: np.ndarray
    beam: np.ndarray
    point: np.ndarray
    forward: np.ndarray


@dataclass(frozen=True, eq=False)
class Playfield:
    """Where a simulated body may go in ``env``, and its beam crossings, for many segments at once.

    ``box`` bounds the walk (the wall, or a box around the beams of an unbounded plane).
    """

    env: Environment
    box: tuple[float, float, float, float]

    @property
    def clearance(self) -> float:
        return CLEARANCE * self.env.tolerance

    @cached_property
    def _beam_ends(self) -> tuple[np.ndarray, np.ndarray]:
        beams = self.env.beams
        p = np.array([b.p for b in beams], dtype=float).reshape(-1, 2)
        q = np.array([b.q for b in beams], dtype=float).reshape(-1, 2)
        return p, q

    @cached_property
    def _beam_lines(self) -> np.ndarray:
        p, q = self._beam_ends
        return shapely.linestrings(np.stack([p, q], axis=1)) if len(p) else np.array([])

    @cached_property
    def beam_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self._beam_lines)

    @cached_property
    def segment_zone(self) -> Polygon:
        """Free space shrunk by the clearance, minus a square around every beam vertex."""
        c = self.clearance
        # mitred and square offsets keep at least the clearance with far fewer edges than round
        # ones, and the cost of each test grows with the edges
        zone = self.env.free_space.buffer(-c, join_style="mitre")
        verts = beam_vertices(self.env)
        if len(verts):
            squares = shapely.buffer(shapely.points(verts), c, cap_style="square")
            zone = zone.difference(shapely.union_all(squares))
        shapely.prepare(zone)
        return zone

    @cached_property
    def point_zone(self) -> Polygon:
        """Where a walk's vertices may lie: :attr:`segment_zone` minus a band around the beams."""
        zone = self.segment_zone
        if len(self._beam_lines):
            band = shapely.union_all(shapely.buffer(self._beam_lines, self.clearance, quad_segs=2))
            zone = zone.difference(band)
        shapely.prepare(zone)
        return zone

    def points_ok(self, xy: np.ndarray) -> np.ndarray:
        """Which points may be vertices of a walk."""
        x0, y0, x1, y1 = self.box
        x, y = xy[:, 0], xy[:, 1]
        ok = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        if ok.any():
            ok[ok] = shapely.contains_xy(self.point_zone, x[ok], y[ok])
        return ok

    def check(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, BeamHits]:
        """Which segments ``a[k] → b[k]`` a walk may take, and the beam crossings of those.

        A segment may be taken when it is longer than the clearance, lies in
        :attr:`segment_zone` (so it keeps the clearance from walls, obstacles, beam ends and
        crossing points) and crosses every beam it meets at an angle of at least
        ``MIN_ANGLE``, away from its own ends by more than the tolerance.
        """
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        ok = length > self.clearance
        idx = np.flatnonzero(ok)
        empty = np.zeros(0, dtype=np.int64)
        if len(idx) == 0:
            return ok, BeamHits(empty, np.zeros(0), empty, np.zeros((0, 2)), empty.astype(bool))
        segs = shapely.linestrings(np.stack([a[idx], b[idx]], axis=1))
        ok[idx] = shapely.contains_properly(self.segment_zone, segs)
        if not len(self._beam_lines):
            return ok, BeamHits(empty, np.zeros(0), empty, np.zeros((0, 2)), empty.astype(bool))
        si, bj = self.beam_tree.query(segs)
        si = idx[si]
        keep = ok[si]
        si, bj = si[keep], bj[keep]
        p, q = self._beam_ends
        r, s = d[si], q[bj] - p[bj]
        w = p[bj] - a[si]
        den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / den
            u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / den
        slen = np.hypot(s[:, 0], s[:, 1])
        grazing = np.abs(den) < MIN_ANGLE * length[si] * slen
        hit = ~grazing & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        tol = self.env.tolerance
        at_end = hit & (np.minimum(t, 1 - t) * length[si] <= tol)
        # a nearly parallel beam whose box overlaps may run along the segment: refuse it, which
        # only ever discards a candidate
        bad = np.unique(si[grazing | at_end])
        ok[bad] = False
        hit &= ok[si]
        si, bj, t, den = si[hit], bj[hit], t[hit], den[hit]
        point = a[si] + t[:, None] * d[si]
        # the beam's direction crosses the path's positively: the path goes from its right to left
        return ok, BeamHits(si, t, bj, point, den < 0)

