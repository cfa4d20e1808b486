"""The free space cut along the beams into cells and triangles, for the simulator's walks
(docs/simulate.md), built from the environment alone.

The segment zone (free space shrunk by the clearance, with a hole around every beam end and
beam crossing; see :class:`beamfilter.simulate_walk.Playfield`) is cut along the beams into
*cells*, which no beam enters, and each cell into triangles (GEOS's constrained Delaunay
triangulation, through shapely). A segment between two points of one triangle stays in it (a
triangle is convex), so it is free and crosses no beam, by construction. A segment that goes from
one cell into the next is followed through the triangles it passes (:meth:`Mesh.trace`, in numpy
for all segments at once): it is free exactly when it never leaves through an outer edge, and the
beam edges it passes are its crossings, whose parameters are then computed from the beams
themselves.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

__all__ = ["BeamHits", "Mesh", "join_hits", "moves_table", "traced_moves"]

_EMPTY_I = np.zeros(0, dtype=np.int64)
#: Triangles a traced segment may pass before it is refused (bounds the tracing loop).
_MAX_PASSES = 64


@dataclass(frozen=True)
class BeamHits:
    """Crossings of segments with beams: segment index, parameter along the segment (0 at its
    start), beam index, crossing point, and whether it goes right-to-left."""

    segment: np.ndarray
    t: np.ndarray
    beam: np.ndarray
    point: np.ndarray
    forward: np.ndarray

    @staticmethod
    def none() -> BeamHits:
        return BeamHits(_EMPTY_I, np.zeros(0), _EMPTY_I, np.zeros((0, 2)), np.zeros(0, bool))

    def take(self, keep: np.ndarray, offset: int = 0) -> BeamHits:
        return BeamHits(self.segment[keep] + offset, self.t[keep], self.beam[keep],
                        self.point[keep], self.forward[keep])

    def ordered(self) -> BeamHits:
        """The crossings along the path: by segment, then along the segment."""
        # t is in [0, 1] and two crossings of one segment lie far apart (a walk keeps clear of
        # beam crossings), so one float key orders both at once, faster than a lexsort
        return self.take(np.argsort(self.segment + np.clip(self.t, 0.0, 0.999999), kind="stable"))


def join_hits(*parts: tuple[BeamHits, int]) -> BeamHits:
    """Crossings of consecutive pieces of one path, each with the offset of its first segment."""
    if not parts:
        return BeamHits.none()
    return BeamHits(np.concatenate([h.segment + o for h, o in parts]),
                    *(np.concatenate([getattr(h, f) for h, _ in parts])
                      for f in ("t", "beam", "point", "forward")))


def _keys(owner: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """``owner + cumulative share of weight within the owner`` (owners sorted), for drawing."""
    if not len(owner):
        return np.zeros(0)
    total = np.bincount(owner, weight)
    cum = np.cumsum(weight)
    start = np.concatenate([[0.0], np.cumsum(total)])[owner]
    share = (cum - start) / total[owner]
    share[np.append(owner[1:] != owner[:-1], True)] = 1.0
    return owner + share


def _last(owner: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, -1, dtype=np.int64)
    out[owner] = np.arange(len(owner))
    return out


def _beam_under(edges: np.ndarray, beams: np.ndarray, tolerance: float) -> np.ndarray:
    """For each edge ``(k, 2, 2)``, the beam it lies along (both ends within the tolerance of
    it), or ``-1``."""
    out = np.full(len(edges), -1, dtype=np.int64)
    if not len(edges) or not len(beams):
        return out
    ends = [shapely.points(edges[:, i]) for i in (0, 1)]
    ei, bj = shapely.STRtree(beams).query(shapely.linestrings(edges), predicate="dwithin",
                                          distance=tolerance)
    along = ((shapely.distance(ends[0][ei], beams[bj]) <= tolerance)
             & (shapely.distance(ends[1][ei], beams[bj]) <= tolerance))
    out[ei[along]] = bj[along]
    return out


def _sorted_parts(geoms: np.ndarray, kind: int) -> tuple[np.ndarray, np.ndarray]:
    """The non-empty parts of type ``kind`` (1 lines, 3 polygons) of ``geoms``, with the index
    of the geometry each came from, sorted by it."""
    parts, owner = shapely.get_parts(geoms, return_index=True)
    size = shapely.area(parts) if kind == 3 else shapely.length(parts)
    keep = (shapely.get_type_id(parts) == kind) & (size > 0)
    parts, owner = parts[keep], owner[keep]
    order = np.argsort(owner, kind="stable")
    return parts[order], owner[order]


@dataclass(frozen=True, eq=False)
class Mesh:
    """Triangles of the segment zone, with what a walk needs to move on them.

    Corners are counter-clockwise; edge ``j`` of triangle ``k`` runs from corner ``j`` to corner
    ``j + 1``. ``neighbour[k, j]`` is the triangle across edge ``j`` (``-1``: an outer edge),
    ``edge_of[k, j]`` the index of that edge among the edges inside a cell (``-1``: none) and
    ``gate_beam[k, j]`` the beam it lies along (``-1``: none). ``inner_ptr``/``inner_beam`` list
    the beams that enter each triangle's interior (beams with a free end). ``room`` and
    ``pieces`` are the triangles' and the inner edges' parts in the point zone, as small
    triangles and segments to draw uniform points from.
    """

    corners: np.ndarray
    cell: np.ndarray
    neighbour: np.ndarray
    edge_of: np.ndarray
    gate_beam: np.ndarray
    room: np.ndarray
    room_keys: np.ndarray
    room_last: np.ndarray
    pieces: np.ndarray
    piece_keys: np.ndarray
    piece_last: np.ndarray
    inner_ptr: np.ndarray
    inner_beam: np.ndarray
    beam_p: np.ndarray
    beam_s: np.ndarray
    tolerance: float
    tree: shapely.STRtree

    @staticmethod
    def of(segment_zone: shapely.Geometry, point_zone: shapely.Geometry, beam_p: np.ndarray,
           beam_q: np.ndarray, tolerance: float) -> Mesh:
        beams = (shapely.linestrings(np.stack([beam_p, beam_q], axis=1)) if len(beam_p)
                 else np.zeros(0, dtype=object))
        faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(
            shapely.union_all([segment_zone.boundary, *beams]))))
        faces = faces[shapely.contains_properly(segment_zone, shapely.point_on_surface(faces))]
        polys, cell = _sorted_parts(shapely.constrained_delaunay_triangles(faces), 3)
        n = len(polys)
        corners = shapely.get_coordinates(polys).reshape(n, 4, 2)[:, :3].copy()
        a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
        u, v = b - a, c - a
        cw = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] < 0
        corners[cw] = corners[cw][:, ::-1]
        # neighbours: GEOS copies the input vertices, so shared edges have identical coordinates
        where: dict[tuple[tuple[float, float], ...], list[tuple[int, int]]] = {}
        for k, tri in enumerate(corners.tolist()):
            for j in range(3):
                key = tuple(sorted((tuple(tri[j]), tuple(tri[(j + 1) % 3]))))
                where.setdefault(key, []).append((k, j))
        neighbour = np.full((n, 3), -1, dtype=np.int64)
        edge_of = np.full((n, 3), -1, dtype=np.int64)
        gate_beam = np.full((n, 3), -1, dtype=np.int64)
        shared = [(key, sides) for key, sides in where.items() if len(sides) == 2]
        on = _beam_under(np.array([key for key, _ in shared], dtype=float).reshape(-1, 2, 2),
                         beams, tolerance)
        inner: list[tuple[tuple[float, float], ...]] = []
        for (key, ((k1, j1), (k2, j2))), bm in zip(shared, on.tolist(), strict=True):
            neighbour[k1, j1], neighbour[k2, j2] = k2, k1
            if bm >= 0:  # along a beam: between two cells, or along a beam with a free end
                gate_beam[k1, j1] = gate_beam[k2, j2] = bm
            else:
                edge_of[k1, j1] = edge_of[k2, j2] = len(inner)
                inner.append(key)
        room, owner = _sorted_parts(shapely.intersection(polys, point_zone), 3)
        subs, sub_of = _sorted_parts(shapely.constrained_delaunay_triangles(room), 3)
        sub_owner = owner[sub_of]
        edges = shapely.linestrings(np.array(inner, dtype=float).reshape(-1, 2, 2))
        piece, e_owner = _sorted_parts(shapely.intersection(edges, point_zone), 1)
        seg = np.stack([shapely.get_coordinates(shapely.get_point(piece, i)) for i in (0, -1)],
                       axis=1).reshape(-1, 2, 2)
        # beams with a free end run into a cell (polygonize drops them): segments in the
        # triangles they enter are intersected with them
        if len(beams):
            ti, bj = shapely.STRtree(beams).query(polys, predicate="intersects")
            enters = shapely.relate_pattern(beams[bj], polys[ti], "T********")
            ti, bj = ti[enters], bj[enters]
            order = np.lexsort((bj, ti))
            ti, bj = ti[order], bj[order]
        else:
            ti, bj = _EMPTY_I, _EMPTY_I
        inner_ptr = np.concatenate([[0], np.cumsum(np.bincount(ti, minlength=n))])
        return Mesh(corners, cell, neighbour, edge_of, gate_beam,
                    shapely.get_coordinates(subs).reshape(-1, 4, 2)[:, :3].copy(),
                    _keys(sub_owner, shapely.area(subs)), _last(sub_owner, n),
                    seg, _keys(e_owner, shapely.length(piece)), _last(e_owner, len(inner)),
                    inner_ptr, bj.astype(np.int64), beam_p, beam_q - beam_p, tolerance,
                    shapely.STRtree(polys))

    @cached_property
    def edge_lines(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(nx, ny, offset)``, each ``(n, 3)``: point ``(x, y)`` is on the inner side of edge
        ``j`` of triangle ``k`` where ``nx[k, j] * x + ny[k, j] * y >= offset[k, j]`` (the
        inward normal, not of unit length)."""
        e = np.roll(self.corners, -1, axis=1) - self.corners
        nx, ny = -e[..., 1], e[..., 0]
        return nx, ny, nx * self.corners[..., 0] + ny * self.corners[..., 1]

    @property
    def has_room(self) -> np.ndarray:
        return self.room_last >= 0

    def edge_usable(self) -> np.ndarray:
        """``(n, 3)``: whether a walk may stop on edge ``j`` of triangle ``k``."""
        return (self.edge_of >= 0) & (self.piece_last[np.maximum(self.edge_of, 0)] >= 0)

    def locate(self, xy: np.ndarray) -> int:
        """A triangle that contains the point, or ``-1``."""
        found = self.tree.query(shapely.points(xy), predicate="covered_by")
        return int(found.min()) if len(found) else -1

    def room_points(self, tris: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One uniform point of each triangle's part in the point zone."""
        u = rng.random(len(tris))
        pick = np.minimum(np.searchsorted(self.room_keys, tris + u, side="right"),
                          self.room_last[tris])
        a, b, c = self.room[pick, 0], self.room[pick, 1], self.room[pick, 2]
        r = rng.random((len(tris), 2))
        flip = r.sum(axis=1) > 1
        r[flip] = 1 - r[flip]
        return a + r[:, :1] * (b - a) + r[:, 1:] * (c - a)

    def edge_points(self, edges: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One uniform point of each inner edge's part in the point zone."""
        u = rng.random(len(edges))
        pick = np.minimum(np.searchsorted(self.piece_keys, edges + u, side="right"),
                          self.piece_last[edges])
        a, b = self.pieces[pick, 0], self.pieces[pick, 1]
        return a + rng.uniform(1e-6, 1 - 1e-6, (len(edges), 1)) * (b - a)

    def trace(self, a: np.ndarray, b: np.ndarray, start: np.ndarray,
              goal: np.ndarray) -> tuple[np.ndarray, BeamHits]:
        """Follow segments ``a[k] → b[k]`` from triangle ``start[k]`` through the triangles.

        Returns which segments end in triangle ``goal[k]`` (any, where ``-1``) without leaving the
        mesh (and pass
        fewer than ``_MAX_PASSES`` triangles), and the beams crossed on the way: the beam edges
        passed, with the parameters computed from the beams themselves.
        """
        m = len(a)
        ok = np.zeros(m, dtype=bool)
        live = np.arange(m)
        here, to = start.copy(), goal.copy()
        ax, ay, bx, by = (c[:, None] for c in (a[:, 0], a[:, 1], b[:, 0], b[:, 1]))
        nx, ny, off = self.edge_lines
        rows: list[tuple[np.ndarray, np.ndarray]] = []
        for _ in range(_MAX_PASSES):
            if not len(live):
                break
            ex, ey, eo = nx[here], ny[here], off[here]
            side_a = ex * ax + ey * ay - eo
            side_b = ex * bx + ey * by - eo
            # where the segment leaves the triangle: first across an edge it moves out of (a
            # start on an edge, a rounding error outside it, leaves at once if it goes that way)
            leaving = side_b < 0
            out = leaving & (side_b < side_a)
            inside = ~leaving.any(axis=1)
            ok[live[inside & ((here == to) | (to < 0))]] = True
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(out, side_a / (side_a - side_b), np.inf)
            j = np.argmin(t, axis=1)
            across = self.neighbour[here, j]
            beam = self.gate_beam[here, j]
            go = ~inside & out.any(axis=1) & (across >= 0)
            crossing = go & (beam >= 0)
            rows.append((live[crossing], beam[crossing]))
            if self.inner_beam.size:
                rows.append(self.inner_pairs(live, here))
            live, here, to = live[go], across[go], to[go]
            ax, ay, bx, by = ax[go], ay[go], bx[go], by[go]
        seg = np.concatenate([r[0] for r in rows] + [_EMPTY_I])
        beam = np.concatenate([r[1] for r in rows] + [_EMPTY_I])
        keep = ok[seg]
        return ok, self.crossings(a, b, seg[keep], beam[keep])

    def inner_pairs(self, segments: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(segment, beam)`` for every beam that enters the interior of triangle ``tris[k]``
        of segment ``segments[k]`` (a beam with a free end, which no cell boundary follows)."""
        count = self.inner_ptr[tris + 1] - self.inner_ptr[tris]
        seg = np.repeat(segments, count)
        first = np.repeat(self.inner_ptr[tris] - np.cumsum(count) + count, count)
        return seg, self.inner_beam[first + np.arange(len(seg))]

    def crossings(self, a: np.ndarray, b: np.ndarray, seg: np.ndarray,
                  beam: np.ndarray) -> BeamHits:
        """The crossings of segments ``a[seg[k]] → b[seg[k]]`` with beams ``beam[k]`` (each pair
        once, where they meet), with the parameters computed from the beams themselves."""
        if len(seg):
            n_beams = len(self.beam_p)
            key = np.sort(seg * n_beams + beam)
            key = key[np.append(True, key[1:] != key[:-1])]
            seg, beam = key // n_beams, key % n_beams
        r, s = b[seg] - a[seg], self.beam_s[beam]
        w = self.beam_p[beam] - a[seg]
        den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / den
            u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / den
        hit = (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        seg, beam, t, den = seg[hit], beam[hit], t[hit], den[hit]
        point = a[seg] + t[:, None] * r[hit]
        # the beam's direction crosses the path's positively: the path goes from its right to left
        return BeamHits(seg, t, beam, point, den < 0)

    def refused(self, a: np.ndarray, b: np.ndarray, hits: BeamHits, clearance: float,
                min_angle: float) -> np.ndarray:
        """Segments a walk may not take although they are free: not longer than the clearance,
        or crossing a beam at an angle below ``min_angle`` or not clearly between their ends."""
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        bad = length <= clearance
        seg = hits.segment
        s = self.beam_s[hits.beam]
        den = d[seg, 0] * s[:, 1] - d[seg, 1] * s[:, 0]
        slen = np.hypot(s[:, 0], s[:, 1])
        grazing = ~(np.abs(den) >= min_angle * length[seg] * slen)
        t = hits.t
        at_end = ~(np.minimum(t, 1 - t) * length[seg] > self.tolerance)
        bad[seg[grazing | at_end]] = True
        return bad


def moves_table(mesh: Mesh, cross: np.ndarray, slots: int) -> tuple[np.ndarray, np.ndarray]:
    """The walk's moves from each triangle: ``kinds[k, m]`` is the move a body in triangle ``k``
    makes for the random choice ``m`` and ``moves[k, m]`` the triangle it is in after it.

    Kinds: ``0`` a point of the triangle's room, ``1 + j`` a point of edge ``j`` (inside the
    cell), ``4 + i`` a point of the room of triangle ``cross[k, i]`` (see :func:`traced_moves`;
    ``-1``: none). A choice that is not possible from ``k`` becomes one that is (``-1`` when
    none is: the body cannot move).
    """
    n = len(mesh.corners)
    width = 4 + cross.shape[1]
    can = np.zeros((n, width), dtype=bool)
    can[:, 0] = mesh.has_room
    can[:, 1:4] = mesh.edge_usable()
    can[:, 4:] = cross >= 0
    target = np.concatenate([np.arange(n)[:, None], mesh.neighbour, cross], axis=1)
    kinds = np.full((n, slots), -1, dtype=np.int64)
    moves = np.repeat(np.arange(n)[:, None], slots, axis=1)
    for k in range(n):
        alts = np.flatnonzero(can[k])
        if not len(alts):
            continue
        # a choice that is not possible becomes one of those that are, spread evenly
        pick = np.where(can[k, np.arange(slots) % width], np.arange(slots) % width,
                        alts[np.arange(slots) % len(alts)])
        kinds[k], moves[k] = pick, target[k, pick]
    return moves, kinds


def traced_moves(mesh: Mesh, rng: np.random.Generator, clearance: float, min_angle: float,
                 crossings: int = 2, jumps: int = 2, samples: int = 24,
                 success: float = 0.3) -> np.ndarray:
    """For each triangle, the triangles with room a walk may go to in one straight segment that
    is traced: ``crossings`` in a neighbouring cell across a beam, then ``jumps`` anywhere in the
    same cell (so that the walk roams the cell instead of staying by the beam); ``-1`` pads.

    A target is kept when a segment a walk may take gets there often: in at least ``success`` of
    ``samples`` random tries from points of the triangle's room, and as often from points of each
    of its usable edges. Among those, targets are drawn at random (the nearest would make the walk
    cross a beam and come straight back). Across beams, triangles within three steps of each side
    of a beam edge are paired, so that a walk can cross even where the triangles along the beam are
    slivers without room.
    """
    n = len(mesh.corners)
    near = [{k} for k in range(n)]
    same = (mesh.edge_of >= 0)
    for _ in range(3):
        grown = [set(s) for s in near]
        for k in range(n):
            for j in range(3):
                if same[k, j]:
                    grown[k] |= near[int(mesh.neighbour[k, j])]
        near = grown
    across: set[tuple[int, int]] = set()
    for k, j in zip(*np.nonzero(mesh.gate_beam >= 0), strict=True):
        other = int(mesh.neighbour[k, j])
        across.update((x, y) for x in near[int(k)] for y in near[other]
                      if mesh.has_room[y] and mesh.cell[x] != mesh.cell[y])
    roomy = np.flatnonzero(mesh.has_room)
    within: set[tuple[int, int]] = set()
    for k in range(n):
        mates = roomy[(mesh.cell[roomy] == mesh.cell[k]) & (roomy != k)]
        if len(mates) > 8:  # a random few of the cell's triangles
            mates = rng.choice(mates, 8, replace=False)
        within.update((k, int(y)) for y in mates.tolist())
    return np.concatenate([_reachable(mesh, across, crossings, rng, clearance, min_angle,
                                      samples, success),
                           _reachable(mesh, within, jumps, rng, clearance, min_angle, samples,
                                      success)], axis=1)


def _reachable(mesh: Mesh, pairs: set[tuple[int, int]], per_triangle: int,
               rng: np.random.Generator, clearance: float, min_angle: float, samples: int,
               success: float) -> np.ndarray:
    """Up to ``per_triangle`` targets of each triangle among ``pairs`` (source, target) that a
    walk's segment reaches often, drawn at random; ``-1`` pads."""
    n = len(mesh.corners)
    out = np.full((n, per_triangle), -1, dtype=np.int64)
    if not pairs or not per_triangle:
        return out
    src, dst = (np.array(v, dtype=np.int64) for v in zip(*sorted(pairs), strict=True))
    # a body in a triangle is at a point of its room or of one of its edges (it came across
    # it): the segment must get through often from each of these
    usable = np.concatenate([mesh.has_room[:, None], mesh.edge_usable()], axis=1)
    pair, start = np.nonzero(usable[src])
    s2, d2 = np.repeat(src[pair], samples), np.repeat(dst[pair], samples)
    kind = np.repeat(start, samples)
    a = np.empty((len(s2), 2))
    room = kind == 0
    a[room] = mesh.room_points(s2[room], rng)
    # an edge point is in the triangles on both sides; the walk reaches it from either
    a[~room] = mesh.edge_points(mesh.edge_of[s2[~room], kind[~room] - 1], rng)
    b = mesh.room_points(d2, rng)
    ok, hits = mesh.trace(a, b, s2, d2)
    ok &= ~mesh.refused(a, b, hits, clearance, min_angle)
    rate = np.ones(len(src))
    np.minimum.at(rate, pair, ok.reshape(-1, samples).mean(axis=1))
    order = np.lexsort((rng.random(len(src)), src))
    taken = np.zeros(n, dtype=np.int64)
    for i in order.tolist():
        k = int(src[i])
        if rate[i] >= success and taken[k] < per_triangle:
            out[k, taken[k]] = dst[i]
            taken[k] += 1
    return out
