"""The noded linework of a plan, and the checks that make its topology exact.

Method
------
Every piece of linework — the wall's ring, the obstacles' rings and the beams — is noded once, by
GEOS (``unary_union``), and that one noding is what validation checks and what the decomposition
polygonizes, so a plan that validates decomposes, and the other way round.

Exactness comes from two rules, not from any trimming or angle-dependent distance:

1. **Contacts are shared coordinates.** Validation puts each beam end that touches something
   (within the snapping tolerance) *on* it by construction: onto a vertex when one is that
   close, else at its projection on the edge or beam, and that very point is then inserted as a
   vertex of the ring or beam it lies on. GEOS nodes shared coordinates exactly, whatever the
   angle between the beam and the edge, so a beam from an obstacle corner, a triangle apex, a
   reflex corner or to a wall corner is always a node of the arrangement (bug 1 of issue 9), and
   a beam meeting a wall at 0.5° is as good as one meeting it at 90° (bug 2).
2. **Everything else is at least the resolution apart.** The only coordinates GEOS computes are
   crossings of beams, correct to a few units in the last place (its intersection arithmetic is
   double-double). After noding, every vertex of the result (input vertices and crossing points)
   must be at least the resolution ``eps`` (``RESOLUTION`` times the plan's diameter) from every
   piece it is not an end of, and every piece at least ``eps`` long. Rounding moves points by
   about 1e-16 of the plan's size, seven orders of magnitude below ``eps`` (1e-9), so no
   rounding can change which pieces meet where: the noded topology *is* the exact topology of
   the plan. Pairs that fail are refused, naming both features; they are never merged or
   swapped (bug 3), and no sliver smaller than ``eps`` can appear.

Snap rounding on a fixed grid (GEOS OverlayNG with ``grid_size``) was the alternative. It moves
every vertex and crossing onto the grid — beam ends would no longer be the coordinates the user
gave — and silently merges features closer than a grid cell, which is exactly what must be
refused; it would need the same separation check on top. Exact rational arithmetic for every
crossing would be exact without the check, but needs a Python loop over every crossing of a
plan of thousands of beams; the two rules above give the same topology for every plan they
accept, in GEOS's vectorised code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from beamfilter.errors import InvalidEnvironmentError

__all__ = ["Noding", "node_linework", "polylines", "unique_values", "vertex_ids"]

Point2 = tuple[float, float]


@dataclass(frozen=True, eq=False)
class Noding:
    """The noded linework of a plan.

    ``pieces`` are the GEOS-noded pieces (LineStrings between nodes); ``feature[k]`` says whose
    piece ``k`` is: ``0`` the wall, ``1 … n_rings - 1`` the obstacles in order, ``n_rings + j``
    beam ``j``. ``source`` holds the plan's feature tuples the noding was made from, so that a
    plan edited after validation is noded afresh.
    """

    source: tuple[object, ...]
    pieces: np.ndarray
    feature: np.ndarray
    n_rings: int

    def beam_pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(k, 2, 2)`` coordinates of the beams' pieces and the beam index of each."""
        mask = self.feature >= self.n_rings
        coords = shapely.get_coordinates(self.pieces[mask]).reshape(-1, 2, 2)
        return coords, self.feature[mask] - self.n_rings


@dataclass(frozen=True)
class _Names:
    """How to name the features in messages."""

    rings: Sequence[str]  # ring ids, wall first
    ring_kinds: Sequence[str]  # "the wall", "obstacle"
    beams: Sequence[str]

    def of(self, f: int) -> tuple[str, str]:
        """(feature id, "beam 'b1'" / "obstacle 'o1'" / "the wall 'boundary'")."""
        n = len(self.rings)
        if f >= n:
            return self.beams[f - n], f"beam {self.beams[f - n]!r}"
        return self.rings[f], f"{self.ring_kinds[f]} {self.rings[f]!r}"


def node_linework(rings: Sequence[np.ndarray], ring_names: Sequence[str],
                  ring_kinds: Sequence[str], beams: Sequence[np.ndarray],
                  beam_names: Sequence[str], eps: float, source: tuple[object, ...],
                  *, contacts: dict[tuple[int, int], set[Point2]] | None = None) -> Noding:
    """Node rings and beam polylines together and check the result (see the module docstring).

    Parameters
    ----------
    rings
        Closed coordinate arrays (first vertex repeated last), the wall first; contact points of
        beam ends already inserted as vertices.
    beams
        Each beam as a polyline ``p, t1, …, q`` whose inner points are other beams' ends lying on
        it.
    eps
        The resolution (absolute).
    contacts
        ``(beam index, ring index) -> points`` where a beam end was put on a ring: the only places
        a beam may meet a ring.

    Raises
    ------
    InvalidEnvironmentError
        For a beam meeting a ring anywhere else, two features overlapping, or two features closer
        than ``eps`` without meeting; the message names both.
    """
    names = _Names(ring_names, ring_kinds, beam_names)
    n_rings = len(rings)
    inputs = [*rings, *beams]
    sizes = np.array([len(a) for a in inputs], dtype=np.int64)
    flat = _stacked(inputs)
    lines = shapely.linestrings(flat, indices=np.repeat(np.arange(len(inputs)), sizes))
    noded = shapely.unary_union(lines)
    pieces = shapely.get_parts(noded)
    big = max(float(np.abs(shapely.get_coordinates(lines)).max(initial=1.0)), 1.0)
    # matching a piece to its feature must absorb the rounding of computed crossing points
    tiny = max(1e-3 * eps, 64 * math.ulp(big))
    lengths = _check_short(pieces, lines, eps, names)
    coords = shapely.get_coordinates(pieces)
    counts = shapely.get_num_coordinates(pieces)
    offsets = np.r_[0, np.cumsum(counts)]
    start, end = coords[offsets[:-1]], coords[offsets[1:] - 1]
    _, node = vertex_ids(np.concatenate([start, end]))
    feature = _provenance_in_order(flat, sizes, n_rings, coords, offsets, lengths, node, tiny)
    quick = feature is not None
    if feature is None:
        feature = _provenance(pieces, lines, tiny, names)
    try:
        _check_ring_contacts(start, end, node, feature, n_rings, contacts or {}, names)
        _check_separation(pieces, feature, eps, names)
    except InvalidEnvironmentError:
        if quick:  # the geometric match would have found its own fault first: report that one
            _provenance(pieces, lines, tiny, names)
        raise
    return Noding(source=source, pieces=pieces, feature=feature, n_rings=n_rings)


def polylines(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """LineStrings from coordinate arrays of any lengths, built in one call."""
    if not len(arrays):
        return np.array([], dtype=object)
    index = np.repeat(np.arange(len(arrays)), [len(a) for a in arrays])
    return shapely.linestrings(_stacked(arrays), indices=index)


def _stacked(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """The coordinate arrays one after the other, as one ``(n, 2)`` float array."""
    if not len(arrays):
        return np.zeros((0, 2))
    return np.asarray(np.concatenate(arrays), dtype=float).reshape(-1, 2)


def unique_values(a: np.ndarray) -> np.ndarray:
    """The distinct values of ``a``, sorted.

    ``np.unique`` without indices goes through a hash table, which on arrays of a million
    values is tens of times slower here than sorting.
    """
    s = np.sort(np.ravel(a))
    return s[np.r_[True, s[1:] != s[:-1]]] if len(s) else s


def vertex_ids(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For points ``(k, 2)``: an index of one row of each distinct point, in the order of the
    points (``x``, then ``y``), and each row's number among them.

    Equal coordinates are equal points (``-0.0`` is ``0.0``); one complex number per point makes
    the sort one-dimensional, much faster than ``np.unique(axis=0)``.
    """
    keys = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
    order = np.argsort(keys)
    ordered = keys[order]
    new = np.r_[True, ordered[1:] != ordered[:-1]] if len(keys) else np.zeros(0, dtype=bool)
    ids = np.empty(len(keys), dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return order[new], ids


def segments(lines: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every segment of the lines: start and end coordinates and the index of its line."""
    coords, owner = shapely.get_coordinates(lines, return_index=True)
    same = owner[:-1] == owner[1:]
    return coords[:-1][same], coords[1:][same], owner[:-1][same]


def close_pairs(points: np.ndarray, a: np.ndarray, b: np.ndarray,
                radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (point, segment ``a → b``) closer than ``radius``, with their distances.

    Candidates come from a bounding-box query (boxes around the points), distances from numpy:
    several times faster than GEOS's ``dwithin`` predicate on a large plan.
    """
    if not len(points) or not len(a):
        empty = np.array([], dtype=np.int64)
        return empty, empty, np.array([], dtype=float)
    tree = shapely.STRtree(shapely.linestrings(np.stack([a, b], axis=1)))
    x, y = points[:, 0], points[:, 1]
    pi, si = tree.query(shapely.box(x - radius, y - radius, x + radius, y + radius))
    d = point_segment_distance(points[pi], a[si], b[si])
    keep = d < radius
    return pi[keep], si[keep], d[keep]


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points ``p`` to segments ``a → b`` (row by row)."""
    d = b - a
    length2 = (d * d).sum(axis=1)
    t = np.clip(((p - a) * d).sum(axis=1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * d - p).T)


def _provenance_in_order(flat: np.ndarray, sizes: np.ndarray, n_rings: int, coords: np.ndarray,
                         offsets: np.ndarray, lengths: np.ndarray, node: np.ndarray,
                         tiny: float) -> np.ndarray | None:
    """The feature of each piece, read off the order GEOS gives them, or ``None`` where that
    order is not the one checked here.

    GEOS (OverlayNG) hands the noded pieces back feature by feature in input order, each
    feature's pieces in order along it. That is not a documented promise, so it is only used
    as a guess, which is then checked in full: each feature's pieces form one chain from its
    first to its last vertex, a ring's pieces are its very coordinates in order, a beam's are
    straight, on the beam and in order from ``p`` to ``q``, and no two straight pieces join the
    same two points. A guess that passes is the geometric match of :func:`_provenance`; one
    that fails (or a plan refused later) goes to that match, which also names what overlaps.
    """
    n, n_features = len(lengths), len(sizes)
    if n < n_features or (sizes < 2).any():
        return None
    firsts_xy = flat[np.cumsum(sizes) - sizes]
    lasts_xy = flat[np.cumsum(sizes) - 1]
    step = np.hypot(*np.diff(flat, axis=0).T)
    step[np.cumsum(sizes)[:-1] - 1] = 0.0  # from one feature's last vertex to the next's first
    along = np.r_[0.0, np.cumsum(step)]
    ends = along[np.cumsum(sizes) - 1]
    # the feature whose stretch of the running length holds each piece's middle
    middle = np.cumsum(lengths) - lengths / 2
    feature = np.minimum(np.searchsorted(ends, middle), n_features - 1).astype(np.int64)
    first = np.flatnonzero(np.r_[True, feature[1:] != feature[:-1]])
    if len(first) != n_features or (feature[first] != np.arange(n_features)).any():
        return None
    last = np.r_[first[1:] - 1, n - 1]
    start, end = coords[offsets[:-1]], coords[offsets[1:] - 1]
    if not ((start[first] == firsts_xy).all() and (end[last] == lasts_xy).all()):
        return None
    joined = np.ones(n - 1, dtype=bool)
    joined[first[1:] - 1] = False
    if not (end[:-1][joined] == start[1:][joined]).all():
        return None
    # two straight pieces between the same two points would be one piece on two features (the
    # rings, checked apart from each other before, have no other pieces in common)
    straight = np.flatnonzero(np.diff(offsets) == 2)
    ns, ne = node[:n][straight], node[n:][straight]
    pair = np.minimum(ns, ne) * (int(node.max()) + 1) + np.maximum(ns, ne)
    if len(unique_values(pair)) != len(straight):
        return None
    # rings: the pieces' coordinates, each joint once, are the rings' own
    r_end = int(offsets[first[n_rings]]) if n_rings < n_features else len(coords)
    ring_rows = np.ones(r_end, dtype=bool)
    ring_rows[offsets[1:first[n_rings] if n_rings < n_features else n]] = False
    ring_rows[offsets[first[:n_rings]]] = True
    ring_xy = coords[:r_end][ring_rows]
    if ring_xy.shape != flat[:int(sizes[:n_rings].sum())].shape or not (
            ring_xy == flat[:len(ring_xy)]).all():
        return None
    # beams: straight pieces on the beam, in order from p to q
    beam = np.flatnonzero(feature >= n_rings)
    if (np.diff(offsets)[beam] != 2).any():
        return None
    p, q = firsts_xy[feature[beam]], lasts_xy[feature[beam]]
    if (point_segment_distance((start[beam] + end[beam]) / 2, p, q) >= tiny).any():
        return None
    u = q - p
    t0 = ((start[beam] - p) * u).sum(axis=1)
    t1 = ((end[beam] - p) * u).sum(axis=1)
    if (t1 <= t0).any():
        return None
    return feature


def _provenance(pieces: np.ndarray, lines: np.ndarray, tiny: float, names: _Names) -> np.ndarray:
    """The feature each piece lies on, from the middle of its first segment."""
    first = shapely.get_coordinates(pieces, return_index=False)
    counts = shapely.get_num_coordinates(pieces)
    offsets = np.r_[0, np.cumsum(counts)[:-1]]
    mid_xy = (first[offsets] + first[offsets + 1]) / 2
    seg_a, seg_b, owner = segments(lines)
    pi, si, _ = close_pairs(mid_xy, seg_a, seg_b, tiny)
    pairs = unique_values(pi.astype(np.int64) * len(lines) + owner[si])
    pi, fi = pairs // len(lines), pairs % len(lines)
    mids = shapely.points(mid_xy)
    feature = np.full(len(pieces), -1, dtype=np.int64)
    dup = np.flatnonzero(pi[1:] == pi[:-1])
    if len(dup):
        k = int(dup[0])
        f0, f1 = int(fi[k]), int(fi[k + 1])
        fid, what = names.of(f1)
        _, other = names.of(f0)
        xy = shapely.get_coordinates(mids[pi[k]])[0]
        both_beams = f0 >= len(names.rings) and f1 >= len(names.rings)
        verb = "overlaps" if both_beams else "runs along"
        raise InvalidEnvironmentError(
            fid, f"{what} {verb} {other} along a piece of line, near ({xy[0]:g}, {xy[1]:g})")
    feature[pi] = fi
    if (feature < 0).any():  # pragma: no cover - GEOS returned a piece on no input line
        raise InvalidEnvironmentError(None, "internal error: a noded piece lies on no feature")
    return feature


def _check_short(pieces: np.ndarray, lines: np.ndarray, eps: float,
                 names: _Names) -> np.ndarray:
    """No piece shorter than the resolution: its ends would be distinct points closer than it.
    Returns the pieces' lengths."""
    lengths = np.asarray(shapely.length(pieces), dtype=float)
    short = np.flatnonzero(lengths < eps)
    if not len(short):
        return lengths
    k = int(short[0])
    near = shapely.STRtree(lines).query(pieces[k], predicate="dwithin", distance=eps)
    parts = [names.of(int(f)) for f in sorted(near.tolist())]
    (x0, y0), (x1, y1) = shapely.get_coordinates(pieces[k])[[0, -1]]
    whats = " and ".join(w for _, w in parts)
    raise InvalidEnvironmentError(
        parts[-1][0], f"{whats} meet at distinct points {math.dist((x0, y0), (x1, y1)):.3g} apart "
                      f"near ({x0:g}, {y0:g}), closer than the resolution {eps:.3g}: make them "
                      f"meet at one point or move them apart")


def _check_ring_contacts(start: np.ndarray, end: np.ndarray, node: np.ndarray,
                         feature: np.ndarray, n_rings: int,
                         contacts: dict[tuple[int, int], set[Point2]], names: _Names) -> None:
    """Beams may meet rings only where validation put a beam end on the ring (``node``: the
    vertex numbers of the pieces' starts, then of their ends)."""
    pts = np.concatenate([start, end])
    feat = np.concatenate([feature, feature])
    ring_nodes = unique_values(node[feat < n_rings])
    on_ring = np.isin(node, ring_nodes)
    beam_rows = np.flatnonzero(on_ring & (feat >= n_rings))
    if not len(beam_rows):
        return
    rings_at: dict[int, set[int]] = {}
    for r in np.flatnonzero(on_ring & (feat < n_rings)).tolist():
        rings_at.setdefault(int(node[r]), set()).add(int(feat[r]))
    bad: list[tuple[int, int, Point2]] = []
    for r in beam_rows.tolist():
        b = int(feat[r]) - n_rings
        xy = (float(pts[r, 0]), float(pts[r, 1]))
        for ring in rings_at[int(node[r])]:
            if xy not in contacts.get((b, ring), ()):
                bad.append((b, ring, xy))
    if bad:
        b, ring, xy = min(bad)
        fid, what = names.of(n_rings + b)
        _, rwhat = names.of(ring)
        raise InvalidEnvironmentError(fid, f"{what} meets {rwhat} between its ends, at "
                                           f"({xy[0]:g}, {xy[1]:g})")


def _check_separation(pieces: np.ndarray, feature: np.ndarray, eps: float,
                      names: _Names) -> None:
    """Every vertex is an end of each piece within ``eps`` of it, or at least ``eps`` away."""
    coords, owner = shapely.get_coordinates(pieces, return_index=True)
    first, vid = vertex_ids(coords)
    a, b, seg_piece = segments(pieces)
    pv, ps, dist = close_pairs(coords[first], a, b, eps)
    pp = seg_piece[ps]
    if not len(pv):
        return
    # a vertex of the piece itself (its ends, or a ring's own corner) is incident to it
    n_vertices = len(first)
    incident = unique_values(owner.astype(np.int64) * n_vertices + vid)
    pair = pp.astype(np.int64) * n_vertices + pv
    pos = np.clip(np.searchsorted(incident, pair), 0, len(incident) - 1)
    near = np.flatnonzero(incident[pos] != pair)
    if not len(near):
        return
    # report the pair a reader meets first: lowest features first
    wanted = set(pv[near].tolist())
    feats_at: dict[int, set[int]] = {}
    for v, o in zip(vid.tolist(), owner.tolist(), strict=True):
        if v in wanted:
            feats_at.setdefault(v, set()).add(int(feature[o]))
    rows = sorted(near.tolist(), key=lambda k: (int(feature[pp[k]]), sorted(feats_at[int(pv[k])])))
    k = rows[0]
    v, p = int(pv[k]), int(pp[k])
    xy = coords[first[v]]
    fid, what = names.of(int(feature[p]))
    raise InvalidEnvironmentError(
        fid, f"{what} comes within {float(dist[k]):.3g} of {_describe(feats_at[v], names)} at "
             f"({xy[0]:g}, {xy[1]:g}), closer than the resolution {eps:.3g}: make them meet "
             f"or move them apart")


def _describe(features: set[int], names: _Names) -> str:
    parts = [names.of(f)[1] for f in sorted(features)]
    beams = [f for f in features if f >= len(names.rings)]
    if len(parts) == 1:
        return f"a point of {parts[0]}"
    if len(beams) == len(features):
        return "the crossing of " + " and ".join(parts)
    return "where " + " and ".join(parts) + " meet"
