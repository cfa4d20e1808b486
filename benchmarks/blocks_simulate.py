"""THE SECOND PEER OF benchmarks/bench_simulate.py, NOT PART OF THE LIBRARY: the walks of the
ground-truth simulator of issue 11's first round (blocks of random proposals checked in bulk by
GEOS and numpy, unreachable ones dropped in vectorised rounds), kept verbatim from
``src/beamfilter/simulate_walk.py`` as it was (``beam_vertices``, unchanged, is the library's),
plus :func:`simulate`, which turns its walk into a :class:`~beamfilter.simulate.SimulatedPath`
the way that round's ``simulate`` did.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Polygon

from beamfilter.environment import Environment
from beamfilter.errors import BeamfilterError
from beamfilter.geometry.crossings import DecompositionRegions, beam_vertices
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.simulate import SimulatedPath

__all__ = ["BeamHits", "Playfield", "beam_vertices", "join_hits", "path_home", "walk"]

#: Paths keep this many environment tolerances away from beam crossing points, beam ends, walls
#: and obstacles, and never cross a beam at a shallower angle than MIN_ANGLE radians.
CLEARANCE = 50.0
MIN_ANGLE = 1e-3

#: Rounds of dropping unreachable proposals per block before the block is cut short.
_ROUNDS = 64
#: Largest block of proposals drawn at once (bounds the memory of a long walk).
_BLOCK = 1 << 16
#: Share of proposals that are uniform points of the playground rather than jumps.
_FRESH = 0.5
#: Failed tries to leave a point before it is given up (a walk backs out of a corner).
_TRIES = 6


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


def join_hits(a: BeamHits, b: BeamHits, offset: int) -> BeamHits:
    return BeamHits(np.concatenate([a.segment, b.segment + offset]), np.concatenate([a.t, b.t]),
                    np.concatenate([a.beam, b.beam]), np.concatenate([a.point, b.point]),
                    np.concatenate([a.forward, b.forward]))


def _proposals(rng: np.random.Generator, here: np.ndarray, n: int, mean: float,
               box: tuple[float, float, float, float]) -> np.ndarray:
    """``n`` proposals: each a uniform point of the box (half the time, so the body roams instead
    of staying in a corner) or an exponential jump in a random direction from the one before."""
    fresh = rng.random(n) < _FRESH
    uniform = rng.uniform(box[:2], box[2:], size=(n, 2))
    length = rng.exponential(mean, n)
    theta = rng.uniform(0.0, 2 * math.pi, n)
    jump = np.column_stack([length * np.cos(theta), length * np.sin(theta)])
    jump[fresh] = 0.0
    total = np.cumsum(jump, axis=0)
    last = np.maximum.accumulate(np.where(fresh, np.arange(n), -1))
    base = np.where((last >= 0)[:, None], uniform[np.maximum(last, 0)], here)
    since = total - np.where((last >= 0)[:, None], total[np.maximum(last, 0)], 0.0)
    return base + since


def walk(playfield: Playfield, start: np.ndarray, steps: int, mean: float,
          rng: np.random.Generator) -> tuple[np.ndarray, BeamHits]:
    """A walk of up to ``steps`` segments from ``start``, with its beam crossings in order."""
    pieces = [start[None, :]]
    found: list[BeamHits] = []
    done, rate, idle = 0, 0.0, 0
    here = start
    while done < steps and idle < 20:
        want = steps - done
        # a small first block measures how many proposals survive, so later ones fit the need
        n = 256 if rate == 0 else int(min(_BLOCK, max(64, 1.1 * want / rate + 16)))
        block, hits = _block(playfield, here, _proposals(rng, here, n, mean, playfield.box))
        kept = len(block) - 1
        rate = max(0.01, kept / n) if kept else max(0.01, rate / 2)
        idle = 0 if kept else idle + 1
        got = min(kept, want)
        if got == 0:
            continue
        keep = hits.segment < got
        found.append(BeamHits(hits.segment[keep] + done, hits.t[keep], hits.beam[keep],
                              hits.point[keep], hits.forward[keep]))
        pieces.append(block[1:got + 1])
        here = block[got]
        done += got
    path = np.concatenate(pieces)
    empty = np.zeros(0, dtype=np.int64)
    if not found:
        return path, BeamHits(empty, np.zeros(0), empty, np.zeros((0, 2)), empty.astype(bool))
    return path, BeamHits(*(np.concatenate([getattr(h, f) for h in found])
                            for f in ("segment", "t", "beam", "point", "forward")))


def _block(playfield: Playfield, here: np.ndarray,
           proposals: np.ndarray) -> tuple[np.ndarray, BeamHits]:
    """The proposals a body can walk through in order from ``here``, dropping unreachable ones.

    Each round checks the pair of consecutive kept points at every unchecked position and drops
    the far end of each pair that fails; a checked pair is never broken again (only far ends of
    failed pairs are dropped), so the kept points form a walk once no unchecked pair is left.
    When few positions are left, each tries a window of its next proposals at once, which ends
    the long tail of a point in a dead end in a few rounds.
    """
    chain = np.concatenate([here[None, :], proposals[playfield.points_ok(proposals)]])
    kept = np.arange(len(chain))
    checked = np.zeros(max(len(kept) - 1, 0), dtype=bool)
    tries = np.zeros(len(kept), dtype=np.int64)
    rows: list[tuple[np.ndarray, ...]] = []
    for _ in range(_ROUNDS):
        todo = np.flatnonzero(~checked)
        if len(todo) == 0:
            break
        width = max(1, min(32, 256 // len(todo)))
        offsets = np.arange(1, width + 1)
        first = todo[:, None]
        ends = np.minimum(first + offsets[None, :], len(kept) - 1)
        a, b = kept[np.broadcast_to(first, ends.shape)].ravel(), kept[ends].ravel()
        ok, hits = playfield.check(chain[a], chain[b])
        rows.append((a[hits.segment], b[hits.segment], hits.t, hits.beam, hits.point,
                     hits.forward))
        ok = ok.reshape(ends.shape) & (first + offsets[None, :] < len(kept))
        drop = np.zeros(len(kept), dtype=bool)
        if width == 1:
            checked[todo[ok[:, 0]]] = True
            bad = np.zeros(len(kept), dtype=bool)
            bad[todo[~ok[:, 0]]] = True
            # in a run of failed pairs only every other one counts: once the far end of one goes,
            # the next pair (which starts there) is moot, and its own far end may well be fine
            idx = np.arange(len(kept))
            run = np.maximum.accumulate(np.where(bad & ~np.roll(bad, 1), idx, 0))
            failed = idx[bad & ((idx - run) % 2 == 0)]
            tries[failed] += 1
            # a point that sees none of many proposals is in a corner: it goes itself (the pair
            # before it is then new), rather than letting it eat the rest of the block
            stuck = failed[(tries[failed] >= _TRIES) & (failed > 0)]
            drop[failed + 1] = True
            drop[stuck + 1] = False
            drop[stuck] = True
            checked[stuck - 1] = False
        else:
            # in order, so that a position dropped by an earlier one is not resolved itself
            for i, row in zip(todo.tolist(), ok, strict=True):
                if drop[i]:
                    continue
                hit = np.flatnonzero(row)
                o = int(hit[0]) + 1 if len(hit) else width + 1
                checked[i] = len(hit) > 0
                tries[i] += o - 1
                if not len(hit) and i > 0 and tries[i] >= _TRIES:
                    drop[i] = True
                    before = i - 1
                    while before > 0 and drop[before]:
                        before -= 1
                    checked[before] = False  # its pair ended at the point that goes
                    continue
                drop[i + 1:min(i + o, len(kept))] = True
        # a checked position's next kept point only goes when that position is unmarked above,
        # so the marks carry over to the points that stay
        stay = ~drop
        kept, checked = kept[stay], np.append(checked, False)[stay][:-1]
        tries = tries[stay]
    todo = np.flatnonzero(~checked)
    if len(todo):  # cut the block where the rounds ran out
        kept = kept[:todo[0] + 1]
    nxt = np.full(len(chain), -1, dtype=np.int64)
    nxt[kept[:-1]] = kept[1:]
    position = np.full(len(chain), -1, dtype=np.int64)
    position[kept] = np.arange(len(kept))
    if rows:
        a, b, t, beam, point, fwd = (np.concatenate(c) for c in zip(*rows, strict=True))
        real = nxt[a] == b
        a, t, beam, point, fwd = a[real], t[real], beam[real], point[real], fwd[real]
        seg = position[a]
        order = np.lexsort((beam, t, seg))
        seg, t, beam, point, fwd = seg[order], t[order], beam[order], point[order], fwd[order]
        # a pair can be checked twice (a window saw it before the point after its start went)
        first = np.ones(len(seg), dtype=bool)
        first[1:] = (seg[1:] != seg[:-1]) | (t[1:] != t[:-1]) | (beam[1:] != beam[:-1])
        hits = BeamHits(seg[first], t[first], beam[first], point[first], fwd[first])
    else:
        empty = np.zeros(0, dtype=np.int64)
        hits = BeamHits(empty, np.zeros(0), empty, np.zeros((0, 2)), empty.astype(bool))
    return chain[kept], hits


def path_home(playfield: Playfield, here: np.ndarray, home: np.ndarray,
               rng: np.random.Generator, mean: float,
               trail: np.ndarray | None = None) -> tuple[np.ndarray, BeamHits]:
    """Segments back to ``home``: direct if possible, else through random waypoints.

    When random waypoints do not find the way (narrow doorways of a house), the walk's own
    ``trail`` (its points, ending at ``here``) is retraced to its latest point that sees
    ``home`` directly: a retraced segment was already taken, so that way home always exists.
    """
    tail: list[np.ndarray] = []
    found: list[BeamHits] = []
    for _ in range(200 if trail is not None else 500):
        ok, hits = playfield.check(here[None, :], home[None, :])
        if ok[0]:
            found.append(BeamHits(hits.segment + len(tail), hits.t, hits.beam, hits.point,
                                  hits.forward))
            tail.append(home)
            hits = BeamHits(*(np.concatenate([getattr(h, f) for h in found])
                              for f in ("segment", "t", "beam", "point", "forward")))
            order = np.lexsort((hits.t, hits.segment))
            return np.array(tail), BeamHits(hits.segment[order], hits.t[order],
                                            hits.beam[order], hits.point[order],
                                            hits.forward[order])
        length = rng.exponential(mean)
        theta = rng.uniform(0, 2 * math.pi)
        cand = here + length * np.array([math.cos(theta), math.sin(theta)])
        if not playfield.points_ok(cand[None, :])[0]:
            continue
        ok, hits = playfield.check(here[None, :], cand[None, :])
        if ok[0]:
            found.append(BeamHits(hits.segment + len(tail), hits.t, hits.beam, hits.point,
                                  hits.forward))
            tail.append(cand)
            here = cand
    if trail is not None and len(trail) > 1:
        return _retrace_home(playfield, trail, home)
    raise BeamfilterError("could not close the path back to its start")


def _retrace_home(playfield: Playfield, trail: np.ndarray,
                  home: np.ndarray) -> tuple[np.ndarray, BeamHits]:
    """Back along ``trail`` to its latest point that sees ``home``, then straight home."""
    n = len(trail)
    sees, _ = playfield.check(trail, np.repeat(home[None, :], n, axis=0))
    sees[0] = False  # trail[0] is home itself
    seeing = np.flatnonzero(sees)
    stop = int(seeing[-1]) if len(seeing) else 0
    back = trail[stop:n - 1][::-1]          # the points retraced, newest first
    starts = np.vstack([trail[n - 1:n], back])  # each segment's start
    ends = np.vstack([back, home[None, :]]) if stop > 0 else back
    starts = starts[:len(ends)]
    ok, hits = playfield.check(starts, ends)
    if not ok.all():
        raise BeamfilterError("could not close the path back to its start")
    order = np.lexsort((hits.t, hits.segment))
    return ends, BeamHits(hits.segment[order], hits.t[order], hits.beam[order],
                          hits.point[order], hits.forward[order])



def simulate(d: Decomposition, steps: int, *, seed: int | None = None) -> SimulatedPath:
    """A walk of ``steps`` segments from a random start, as the first round simulated it."""
    simulate_module = sys.modules["beamfilter.simulate"]
    rng = np.random.default_rng(seed)
    playfield = Playfield(d.environment, simulate_module._playground(d))
    start = simulate_module.random_free_point(d, rng)
    x0, y0, x1, y1 = playfield.box
    path, hits = walk(playfield, np.array(start, dtype=float), steps, max(x1 - x0, y1 - y0) / 5,
                      rng)
    lookup = DecompositionRegions(d)
    return simulate_module._result(d, lookup, lookup, path, hits)
