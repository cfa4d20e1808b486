"""The walks of the ground-truth simulator: free by construction, on triangles of ``X``.

A :class:`Playfield` is built once per environment from the beams, walls and obstacles as the
environment states them (never from a decomposition): the free space shrunk by the clearance with
a hole around every beam end and beam crossing point (the *segment zone*: segments of a walk lie
inside it), the same minus a band around every beam (the *point zone*: a walk's vertices lie
inside it), and the :class:`~beamfilter.geometry.walk_mesh.Mesh` of triangles of the segment zone,
cut along the beams.

A walk is a Markov chain on the triangles (:func:`walk`). Each step goes to a random point of the
body's triangle, or of one of its edges inside its cell (the body is then in the triangle
across), or of a triangle that a straight segment from here reaches often: in the neighbouring
cell across a beam, or elsewhere in its own cell. The first two kinds of segment lie in one
triangle and are free by construction; the third is followed through the triangles in numpy,
which also yields its beam crossings. The chain is drawn from a table of moves, the points of all
steps at once, and the few refused segments (too short, grazing a beam, or leaving the triangles
it was drawn for) get new random points in a few vectorised rounds. A walk of ``n`` steps costs
time linear in ``n``, with no GEOS call per step.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from itertools import accumulate

import numpy as np
import shapely
from shapely.geometry import Polygon

from beamfilter.environment import Environment
from beamfilter.errors import BeamfilterError
from beamfilter.geometry.crossings import CLEARANCE, MIN_ANGLE, beam_vertices
from beamfilter.geometry.walk_mesh import BeamHits, Mesh, join_hits, moves_table, traced_moves

__all__ = ["Playfield", "path_home", "walk"]

#: Largest number of steps drawn at once (bounds the memory of a long walk).
_BLOCK = 1 << 20
#: Rounds of redrawing the points of refused segments before a block is cut short.
_ROUNDS = 40
#: Entries of the largest table of composed moves (see :func:`_chain`).
_TABLE = 1 << 20
#: Random choices per step: stay, three edges, two crossings into a neighbouring cell, two jumps
#: across the body's own cell.
_SLOTS = 8

#: Draws new points ``pts[idx]`` in place (those it may move) and says which it moved.
Redraw = Callable[[np.ndarray, np.random.Generator, np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class Playfield:
    """Where a simulated body may go in ``env``.

    ``box`` bounds the walk (the wall, or a box around the beams of an unbounded plane).
    """

    env: Environment
    box: tuple[float, float, float, float]

    @property
    def clearance(self) -> float:
        return CLEARANCE * self.env.tolerance

    @cached_property
    def beam_ends(self) -> tuple[np.ndarray, np.ndarray]:
        beams = self.env.beams
        p = np.array([b.p for b in beams], dtype=float).reshape(-1, 2)
        q = np.array([b.q for b in beams], dtype=float).reshape(-1, 2)
        return p, q

    @cached_property
    def beam_lines(self) -> np.ndarray:
        p, q = self.beam_ends
        return shapely.linestrings(np.stack([p, q], axis=1)) if len(p) else np.array([])

    @cached_property
    def beam_tree(self) -> shapely.STRtree:
        return shapely.STRtree(self.beam_lines)

    @cached_property
    def segment_zone(self) -> Polygon:
        """Free space (within the box) shrunk by the clearance, minus a hole around every beam
        vertex (see :func:`_holes`)."""
        # a mitred offset keeps at least the clearance with far fewer edges than a round one
        zone = self.env.free_space.buffer(-self.clearance, join_style="mitre")
        zone = zone.intersection(shapely.box(*self.box))
        holes = _holes(self)
        if len(holes):
            zone = zone.difference(shapely.union_all(holes))
        shapely.prepare(zone)
        return zone

    @cached_property
    def point_zone(self) -> Polygon:
        """Where a walk's vertices may lie: :attr:`segment_zone` minus a band around the beams."""
        zone = self.segment_zone
        if len(self.beam_lines):
            band = shapely.union_all(shapely.buffer(self.beam_lines, self.clearance, quad_segs=2))
            zone = zone.difference(band)
        shapely.prepare(zone)
        return zone

    def points_ok(self, xy: np.ndarray) -> np.ndarray:
        """Which points may be vertices of a walk."""
        return shapely.contains_xy(self.point_zone, xy[:, 0], xy[:, 1])

    @cached_property
    def mesh(self) -> Mesh:
        return Mesh.of(self.segment_zone, self.point_zone, *self.beam_ends, self.env.tolerance)

    @cached_property
    def cross(self) -> np.ndarray:
        """For each triangle, the triangles a walk may go to in one traced segment, across a beam
        or within its cell (drawn with a fixed seed: the same walk for the same seed)."""
        return traced_moves(self.mesh, np.random.default_rng(0), self.clearance, MIN_ANGLE)

    @cached_property
    def moves(self) -> tuple[np.ndarray, np.ndarray]:
        return moves_table(self.mesh, self.cross, _SLOTS)

    def points(self, tris: np.ndarray, kinds: np.ndarray,
               rng: np.random.Generator) -> np.ndarray:
        """The point each move ``kinds[k]`` (see :func:`~beamfilter.geometry.walk_mesh.moves_table`)
        from triangle ``tris[k]`` goes to."""
        mesh = self.mesh
        out = np.empty((len(tris), 2))
        room = np.where(kinds >= 4, self.cross[tris, np.maximum(kinds - 4, 0)], tris)
        inside = (kinds == 0) | (kinds >= 4)
        out[inside] = mesh.room_points(room[inside], rng)
        edge = ~inside
        out[edge] = mesh.edge_points(mesh.edge_of[tris[edge], kinds[edge] - 1], rng)
        return out

    def check(self, a: np.ndarray, b: np.ndarray, within: np.ndarray, goal: np.ndarray,
              traced: np.ndarray) -> tuple[np.ndarray, BeamHits]:
        """Which segments ``a[k] → b[k]`` (from triangle ``within[k]`` to ``goal[k]``) are refused,
        and their beam crossings. Only the ``traced`` ones can leave their triangle."""
        mesh = self.mesh
        bad = np.zeros(len(a), dtype=bool)
        idx = np.flatnonzero(traced)
        ok, h = mesh.trace(a[idx], b[idx], within[idx], goal[idx])
        bad[idx] = ~ok
        rest = np.flatnonzero(~traced)
        inner = mesh.crossings(a, b, *mesh.inner_pairs(rest, within[rest]))
        hits = join_hits((BeamHits(idx[h.segment], h.t, h.beam, h.point, h.forward), 0),
                         (inner, 0))
        bad |= mesh.refused(a, b, hits, self.clearance, MIN_ANGLE)
        return bad, hits


def _holes(playfield: Playfield) -> np.ndarray:
    """A polygon around each beam end and beam crossing point that segments keep out of.

    Its corners lie between the beams through the point, halfway or closer, at most a quarter
    turn apart, at radius ``4 * clearance``: so it contains the disc of the clearance, its corners
    stay well outside the band around the beams (the triangles beside a beam then have room for
    points off the band, which squares, with corners just beside the beam, would not leave), and
    no corner lies on a beam (where the beam leaves the hole GEOS computes one node, shared by
    the cells on both sides, rather than a corner a rounding error away from it).
    """
    verts = beam_vertices(playfield.env)
    if not len(verts):
        return np.zeros(0, dtype=object)
    tol, radius = playfield.env.tolerance, 4 * playfield.clearance
    p, q = playfield.beam_ends
    near_v, near_b = playfield.beam_tree.query(shapely.points(verts), predicate="dwithin",
                                               distance=tol)
    out = []
    for k, v in enumerate(verts):
        angles = []
        for b in near_b[near_v == k].tolist():
            for other in (p[b], q[b]):
                if math.dist(other, v) > tol:  # the beam goes on from v towards ``other``
                    angles.append(math.atan2(other[1] - v[1], other[0] - v[0]))
        rays = sorted({round(a, 12) for a in angles}) or [0.0]
        corners = []
        for j, a in enumerate(rays):
            gap = (rays[(j + 1) % len(rays)] - a) % (2 * math.pi) or 2 * math.pi
            parts = max(1, math.ceil(gap / (math.pi / 2) - 1e-9))
            corners += [a + gap * (i + 0.5) / parts for i in range(parts)]
        out.append(shapely.Polygon([(v[0] + radius * math.cos(a), v[1] + radius * math.sin(a))
                                    for a in corners]))
    return np.array(out, dtype=object)


def _chain(moves: np.ndarray, start: int, choice: np.ndarray) -> np.ndarray:
    """The triangles of a walk from ``start`` making moves ``choice`` (``len(choice) + 1``).

    The chain is sequential, and a Python loop over 10^6 steps alone would take most of the time
    budget, so the moves are composed ``k`` at a time: a table gives the triangle after each of
    the ``slots**m`` sequences of ``m <= k`` moves from each triangle, the loop runs over groups
    of ``k`` steps, and the triangles inside each group are read from the tables at once.
    """
    n_tri, slots = moves.shape
    n = len(choice)
    k = max(1, min(8, int(math.log(_TABLE / max(n_tri, 1), slots))))
    after = [np.arange(n_tri)[None, :]]  # after[m][code, t]: t after the m moves of code
    for _ in range(k):
        after.append(moves[after[-1]].transpose(0, 2, 1).reshape(-1, n_tri))
    groups = n // k
    codes = choice[:groups * k].reshape(groups, k) @ (slots ** np.arange(k - 1, -1, -1))
    get = memoryview(after[k].ravel()).__getitem__  # type: ignore[arg-type]
    heads = np.fromiter(accumulate((codes * n_tri).tolist(), lambda t, c: get(c + t),
                                   initial=start), dtype=np.int64, count=groups + 1)
    out = np.empty(n + 1, dtype=np.int64)
    out[0:groups * k + 1:k] = heads
    for m in range(1, k):
        out[m:groups * k:k] = after[m][codes // slots ** (k - m), heads[:-1]]
    t = int(heads[-1])
    for j in range(groups * k, n):
        t = int(moves[t, choice[j]])
        out[j + 1] = t
    return out


def _settle(playfield: Playfield, pts: np.ndarray, tris: np.ndarray, traced: np.ndarray,
            redraw: Redraw, rng: np.random.Generator,
            goals: np.ndarray | None = None) -> tuple[int, BeamHits]:
    """Redraw points of refused segments until every segment may be taken.

    ``pts`` are the points of a path (changed in place), point ``k`` lies in triangle ``tris[k]``,
    segment ``k`` is traced through the mesh where ``traced[k]``, and ``redraw(idx, rng, pts)``
    draws new points for the indices ``idx`` it may move (the start, for one, is fixed) and says
    which those were. A traced segment must end in the triangle of its end point, or in
    ``goals[k]`` when given (``-1``: any). Returns the number of segments that may be taken (all,
    or up to the first that could not be mended) and their crossings in order.
    """
    n = len(traced)
    ends = tris[1:] if goals is None else goals

    def check(idx: np.ndarray) -> tuple[np.ndarray, BeamHits]:
        bad, h = playfield.check(pts[idx], pts[idx + 1], tris[idx], ends[idx], traced[idx])
        return bad, BeamHits(idx[h.segment], h.t, h.beam, h.point, h.forward)

    bad, hits = check(np.arange(n))
    touched = np.zeros(n, dtype=bool)
    for rnd in range(_ROUNDS):
        legs = np.flatnonzero(bad)
        if len(legs) == 0:
            break
        # mostly the far end is redrawn; every other round the near end, in case it is the cause;
        # a leg still refused after a few rounds may be held by the points before it (each
        # segment into a triangle from another cell only sees part of it), so these follow
        back = 0 if rnd < 8 else 1 + (rnd - 8) // 4
        idx = legs + 1 if rnd % 2 == 0 else np.where(legs > 0, legs, legs + 1)
        idx = np.unique(np.concatenate([idx] + [legs - i for i in range(back)]))
        idx = idx[idx >= 0]
        idx = idx[redraw(idx, rng, pts)]
        again = np.unique(np.concatenate([idx - 1, idx]))
        again = again[(again >= 0) & (again < n)]
        touched[again] = True
        bad[again], _ = check(again)
    legs = np.flatnonzero(bad)
    ok = int(legs[0]) if len(legs) else n
    if touched.any():
        _, fresh = check(np.flatnonzero(touched))
        hits = join_hits((hits.take(~touched[hits.segment]), 0), (fresh, 0))
    return ok, hits.take(hits.segment < ok).ordered()


def _block(playfield: Playfield, here: np.ndarray, tri0: int, n: int,
           rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, BeamHits]:
    """Up to ``n`` steps from ``here`` (in triangle ``tri0``): points, triangles, crossings."""
    moves, kinds_of = playfield.moves
    choice = rng.integers(0, _SLOTS, n)
    tris = _chain(moves, tri0, choice)
    kinds = kinds_of[tris[:-1], choice]
    stuck = np.flatnonzero(kinds < 0)
    if len(stuck):  # a triangle the body cannot leave (boxed in): the walk ends there
        n = int(stuck[0])
        tris, kinds = tris[:n + 1], kinds[:n]
    pts = np.empty((n + 1, 2))
    pts[0] = here
    pts[1:] = playfield.points(tris[:-1], kinds, rng)

    def redraw(idx: np.ndarray, rng: np.random.Generator, pts: np.ndarray) -> np.ndarray:
        keep = idx > 0
        j = idx[keep]
        pts[j] = playfield.points(tris[j - 1], kinds[j - 1], rng)
        return keep

    ok, hits = _settle(playfield, pts, tris, kinds >= 4, redraw, rng)
    return pts[:ok + 1], tris[:ok + 1], hits


def walk(playfield: Playfield, start: np.ndarray, steps: int,
         rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, BeamHits]:
    """A walk of up to ``steps`` segments from ``start``: its points, the triangle of each, and
    its beam crossings in order.

    Raises
    ------
    BeamfilterError
        If ``start`` is not in the segment zone (too near a wall, an obstacle or a beam vertex).
    """
    t0 = playfield.mesh.locate(start)
    if t0 < 0:
        raise BeamfilterError(
            f"the start point {tuple(start.tolist())} is within {4 * CLEARANCE:g} tolerances of a "
            "wall, an obstacle, a beam end or a beam crossing: no walk may start there")
    pieces, states, found = [start[None, :]], [np.array([t0])], []
    done, idle, size = 0, 0, _BLOCK
    while done < steps and idle < 20:
        want = min(size, steps - done)
        pts, tris, hits = _block(playfield, pieces[-1][-1], int(states[-1][-1]), want, rng)
        got = len(pts) - 1
        # a block cut short wasted the steps after the cut: the next one is only a little longer
        # than this one got, so that rare cuts cost little and frequent ones do not add up
        size = _BLOCK if got == want else max(256, 2 * got)
        idle = 0 if got else idle + 1
        if got:
            found.append((hits, done))
            pieces.append(pts[1:])
            states.append(tris[1:])
            done += got
    return np.concatenate(pieces), np.concatenate(states), join_hits(*found)


def path_home(playfield: Playfield, trail: np.ndarray, trail_tris: np.ndarray, home: np.ndarray,
              rng: np.random.Generator) -> tuple[np.ndarray, BeamHits]:
    """Segments from the end of a walk (points ``trail``, in triangles ``trail_tris``) back to
    ``home``: along a shortest chain of moves (breadth first), then to a point of home's triangle
    and home. Returns the points after the walk's last and their crossings.

    Moves that cross into another cell or jump across one need not have a move back, so the walk
    may end where no chain of moves leads home; it then first retraces its own trail (segments
    it has already taken, so free) to its latest point from which one does.
    """
    moves, kinds_of = playfield.moves
    goal = playfield.mesh.locate(home)
    reach = _reaching(moves, kinds_of, goal)
    last = len(trail) - 1
    stop = max(i for i in range(last + 1) if int(trail_tris[i]) in reach) if last else 0
    # the points retraced (newest first) and the chain of moves from the last of them
    retraced = list(range(last - 1, stop - 1, -1))
    start = int(trail_tris[stop])
    back: dict[int, tuple[int, int]] = {start: (-1, -1)}
    queue = deque([start])
    while queue and goal not in back:
        k = queue.popleft()
        for nxt, kind in zip(moves[k].tolist(), kinds_of[k].tolist(), strict=True):
            if kind > 0 and nxt not in back:
                back[nxt] = (k, kind)
                queue.append(nxt)
    if goal not in back:
        return _retrace(playfield, trail, trail_tris, rng)
    way: list[tuple[int, int]] = []  # (triangle the step starts in, kind of move)
    k = goal
    while k != start:
        prev, kind = back[k]
        way.append((prev, kind))
        k = prev
    way.reverse()
    if way and way[0][1] >= 4 and playfield.mesh.has_room[start]:
        # a traced move reaches its target often from the triangle, not from every point of
        # it: first a step inside the triangle, to a point that can be drawn again
        way.insert(0, (start, 0))
    if playfield.mesh.has_room[goal]:
        way.append((goal, 0))
    r = len(retraced)
    kinds = np.array([w[1] for w in way], dtype=np.int64)
    pts = np.empty((1 + r + len(way) + 1, 2))
    pts[0], pts[-1] = trail[last], home
    pts[1:1 + r] = trail[retraced]
    if len(way):
        pts[1 + r:-1] = playfield.points(np.array([w[0] for w in way], dtype=np.int64), kinds,
                                         rng)
    # the triangle of each point: a move's point lies where the next move starts
    tris = np.array([int(trail_tris[last])] + [int(trail_tris[i]) for i in retraced]
                    + [w[0] for w in way][1:] + ([goal] if way else []) + [goal],
                    dtype=np.int64)
    traced = np.concatenate([np.ones(r, dtype=bool), kinds >= 4, [False]])

    def redraw(idx: np.ndarray, rng: np.random.Generator, pts: np.ndarray) -> np.ndarray:
        keep = (idx > r) & (idx <= r + len(way))
        j = idx[keep] - r
        pts[idx[keep]] = playfield.points(np.array([way[i - 1][0] for i in j.tolist()],
                                                   dtype=np.int64), kinds[j - 1], rng)
        return keep

    # a retraced segment was taken the other way: it may end on an edge, in either triangle
    goals = np.concatenate([np.full(r, -1, dtype=np.int64), tris[1 + r:]])
    ok, hits = _settle(playfield, pts, tris, traced, redraw, rng, goals)
    if ok < len(traced):
        return _retrace(playfield, trail, trail_tris, rng)
    return pts[1:], hits


def _retrace(playfield: Playfield, trail: np.ndarray, trail_tris: np.ndarray,
             rng: np.random.Generator) -> tuple[np.ndarray, BeamHits]:
    """Home along the walk's whole trail, newest point first: the fallback of :func:`path_home`
    when no chain of moves can be settled (the walk starts at home, and every segment of the
    trail was taken already, so each is free the other way too)."""
    last = len(trail) - 1
    pts = np.array(trail[::-1], dtype=float)
    tris = np.array(trail_tris[::-1], dtype=np.int64)
    traced = np.ones(last, dtype=bool)

    def fixed(idx: np.ndarray, rng: np.random.Generator, pts: np.ndarray) -> np.ndarray:
        return np.zeros(len(idx), dtype=bool)  # the trail's points stay where they were

    ok, hits = _settle(playfield, pts, tris, traced, fixed, rng,
                       np.full(last, -1, dtype=np.int64))
    if ok < last:
        raise BeamfilterError("could not close the path back to its start")
    return pts[1:], hits


def _reaching(moves: np.ndarray, kinds: np.ndarray, goal: int) -> set[int]:
    """The triangles from which some chain of moves leads to ``goal``."""
    into: dict[int, list[int]] = {}
    for k in range(len(moves)):
        for nxt, kind in zip(moves[k].tolist(), kinds[k].tolist(), strict=True):
            if kind > 0:
                into.setdefault(nxt, []).append(k)
    seen, queue = {goal}, deque([goal])
    while queue:
        for k in into.get(queue.popleft(), []):
            if k not in seen:
                seen.add(k)
                queue.append(k)
    return seen
