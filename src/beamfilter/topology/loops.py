"""Drawing a loop of a given homotopy class in the free space (no sensor word needed).

:func:`class_loop` shrinks the free space by a clearance, cuts it along thin strips around the
imaginary rays of the basis (docs/homotopy-basis.md) and searches, breadth first over pieces and
reduced words, a closed sequence of ray crossings reading each generator. The pictures of
docs/homotopy.md are drawn with it.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from beamfilter.environment import Point2
from beamfilter.errors import HomotopySetError
from beamfilter.topology.basis import HomotopyBasis, crossing_word
from beamfilter.topology.freegroup import FreeWord, as_free_word

if TYPE_CHECKING:
    from beamfilter.graph.region_graph import RegionGraph

__all__ = ["class_loop"]


def class_loop(graph: RegionGraph, klass: FreeWord | str | Sequence[str],
               basepoint: Sequence[float], basis: HomotopyBasis | None = None,
               ) -> tuple[Point2, ...]:
    """A loop at ``basepoint`` in the free space whose class is ``klass`` (no sensor word needed).

    ``X`` is open, so the loop keeps a clearance ``c`` from every obstacle and the wall: the
    free space is shrunk by ``c`` and then cut along thin strips around the imaginary rays into
    pieces. Inside a piece any path has the empty crossing word, and stepping across a ray
    between two pieces reads one letter. For each generator, a shortest closed sequence of
    crossings from the basepoint's piece that reads exactly that generator is searched (breadth
    first, over pieces and reduced words); its loop is drawn through the pieces (shortest paths
    inside each), and the loop of a word is the concatenation of its letters' loops (reversed for
    an inverse letter). ``c`` starts at the sample paths' clearance
    (:data:`beamfilter.geometry.region_paths.TOP_CLEARANCE` times the environment's diameter, and
    at most half the basepoint's distance to the boundary of ``X``) and is halved, down to the
    simulator's :data:`beamfilter.simulate.CLEARANCE` tolerances, while shrinking would close a
    passage between obstacles (the shrunk space must have one hole per obstacle) or no loop is
    found. The result is checked: it lies in ``X`` and its crossing word is ``klass``.

    Raises
    ------
    HomotopySetError
        If no such loop is found within the search limits (draw the class from a sensor word
        instead: :meth:`~beamfilter.topology.results.HomotopyResult.representative_path`), or
        the basepoint lies on a ray.

    Examples
    --------
    >>> import beamfilter as bf
    >>> from beamfilter.topology.basis import crossing_word
    >>> from shapely.geometry import LineString
    >>> g = bf.examples.plan("fig1").graph
    >>> loop = class_loop(g, "o1 o2^-1", (1, 1))
    >>> loop[0] == loop[-1] == (1.0, 1.0), str(crossing_word(HomotopyBasis.of(g), loop))
    (True, 'o1 o2^-1')
    >>> env = g.decomposition.environment
    >>> round(env.free_space.boundary.distance(LineString(loop)), 2)   # 1% of the diameter
    0.16
    """
    from shapely.geometry import LineString, Point

    from beamfilter.errors import PathError
    from beamfilter.geometry.region_paths import TOP_CLEARANCE
    from beamfilter.simulate import CLEARANCE, polyline_crossings

    b = basis if basis is not None else HomotopyBasis.of(graph)
    w = as_free_word(klass)
    x0 = (float(basepoint[0]), float(basepoint[1]))
    d = graph.decomposition
    d.locate(*x0)
    env = d.environment
    room = float(env.free_space.boundary.distance(Point(x0)))
    clearance = min(TOP_CLEARANCE * env.diameter, room / 2)
    lowest = min(CLEARANCE * env.tolerance, clearance)
    fallback: tuple[Point2, ...] | None = None
    while clearance >= lowest:
        cut = _CutSpace.shrunk(d, b, clearance, x0)
        if cut is not None:
            home = cut.piece_of(x0)
            try:
                loop = cut.off_beams(cut.loop(home, x0, w))
            except _NoLoopFound:
                pass
            else:
                if crossing_word(b, loop) != w or (  # pragma: no cover - guards the construction
                        len(loop) > 1 and not env.free_space.contains(LineString(loop))):
                    raise HomotopySetError(f"could not draw a loop of class {w}")
                try:
                    polyline_crossings(d, loop)
                except PathError:
                    # the loop touches a beam end or runs too close along a beam, so it reads
                    # no clear sensor word: another clearance draws it elsewhere
                    fallback = fallback or loop
                else:
                    return loop
        clearance /= 2
    if fallback is not None:  # a loop of the class in X all the same
        return fallback
    raise HomotopySetError(
        f"found no loop of class {w} from the basepoint within the search limits (the free "
        "space cut along the imaginary rays is too intricate here, or its passages too narrow)")


class _NoLoopFound(Exception):
    """The search of :meth:`_CutSpace.generator_loop` gave up (try a smaller clearance)."""


class _CutSpace:
    """The free space shrunk by a clearance and cut along thin strips around the imaginary rays."""

    #: Search limits of :meth:`generator_loop`: longest intermediate word, states visited.
    MAX_WORD = 12
    MAX_STATES = 200_000

    @classmethod
    def shrunk(cls, d: Any, basis: HomotopyBasis, clearance: float,
               x0: Point2) -> _CutSpace | None:
        """The cut space at ``clearance``, or ``None`` if shrinking the free space by it changes
        its topology around ``x0`` (closes a passage between obstacles or to the wall)."""
        import shapely
        from shapely.geometry import Point

        env = d.environment
        here = Point(x0)
        parts = [p for p in shapely.get_parts(env.free_space.buffer(-clearance))
                 if p.contains(here)]
        # holes of the shrunk space are grown obstacles, each holding at least one obstacle: as
        # many holes as obstacles means none merged, so loops there are loops of X, class for class
        if len(parts) != 1 or len(parts[0].interiors) != len(env.obstacles):
            return None
        return cls(d, basis, parts[0])

    def __init__(self, d: Any, basis: HomotopyBasis, free: Any) -> None:
        import shapely
        from shapely.geometry import LineString

        from beamfilter.simulate import CLEARANCE

        env = d.environment
        self.d = d
        self.basis = basis
        top = env.wall.bounds[3] + env.diameter
        self.width = max(50 * env.tolerance, 2e-4 * env.diameter)
        self.beam_clearance = CLEARANCE * env.tolerance
        self.vertices = shapely.points(d.vertices)
        self.rays = {g: LineString([basis.anchors[g], (basis.anchors[g][0], top)])
                     for g in basis.generators}
        strips = [r.buffer(self.width, cap_style="flat") for r in self.rays.values()]
        cut = free.difference(shapely.union_all(strips)) if strips else free
        self.pieces = [p for p in shapely.get_parts(cut) if p.area > 0]
        self.tree = shapely.STRtree(self.pieces)
        self.free = free
        self._triangulations: dict[int, Any] = {}
        self._crossings: list[tuple[int, int, int, Point2, Point2]] | None = None

    def piece_of(self, p: Point2) -> int:
        from shapely.geometry import Point

        hits = self.tree.query(Point(p), predicate="within")
        if len(hits) == 0:
            raise HomotopySetError(f"the point ({p[0]:g}, {p[1]:g}) lies on an imaginary ray; "
                                   "move it a little")
        return int(hits[0])

    def crossings(self) -> list[tuple[int, int, int, Point2, Point2]]:
        """``(from piece, to piece, letter, from point, to point)`` for every crossing site.

        Letters are ``2j`` (generator ``j``, read crossing westwards) and ``2j + 1``; several
        heights per ray piece, since the pieces beside a ray change where other rays start.
        """
        if self._crossings is not None:
            return self._crossings
        import shapely

        anchor_ys = sorted(a[1] for a in self.basis.anchors.values())
        out: list[tuple[int, int, int, Point2, Point2]] = []
        for j, g in enumerate(self.basis.generators):
            ray = self.rays[g]
            ax = ray.coords[0][0]
            for part in shapely.get_parts(ray.intersection(self.free)):
                ys = sorted(c[1] for c in part.coords)
                lo, hi = ys[0], ys[-1]
                cuts = [lo] + [y for y in anchor_ys if lo < y < hi] + [hi]
                # the first site just above where the ray enters the space keeps small loops
                # small; the others are alternatives, used when a beam is in the way
                spans = [(lo, hi, (0.02, 0.05, 0.1))] + [
                    (u, v, (0.5, 0.4, 0.6)) for u, v in itertools.pairwise(cuts)]
                for u, v, fractions in spans:
                    for f in fractions:
                        site = self._site(ax, u + f * (v - u))
                        if site is not None:
                            east, west, pe, pw = site
                            out.append((pe, pw, 2 * j, east, west))
                            out.append((pw, pe, 2 * j + 1, west, east))
                            break
        self._crossings = out
        return out

    def _site(self, ax: float, y: float) -> tuple[Point2, Point2, int, int] | None:
        """The two ends of a crossing of the ray at ``x = ax`` at height ``y`` and their pieces,
        or ``None`` if that crossing would leave the space or come near a beam."""
        import shapely
        from shapely.geometry import LineString, Point

        from beamfilter.errors import PathError
        from beamfilter.simulate import polyline_crossings

        east, west = (ax + 3 * self.width, y), (ax - 3 * self.width, y)
        pe = self.tree.query(Point(east), predicate="within")
        pw = self.tree.query(Point(west), predicate="within")
        if not (len(pe) and len(pw)):
            return None
        seg = LineString([west, east])
        if not self.free.contains(seg):
            return None
        # crossing a beam on the way is fine (the sensor word does not matter here), but not
        # near a beam end or crossing point, along a beam or at a grazing angle
        if len(self.vertices) and bool(shapely.dwithin(self.vertices, seg,
                                                       self.beam_clearance).any()):
            return None
        try:
            polyline_crossings(self.d, [west, east])
        except PathError:
            return None
        return east, west, int(pe[0]), int(pw[0])

    def off_beams(self, loop: Sequence[Point2]) -> tuple[Point2, ...]:
        """``loop`` with every vertex that lies on a beam (within twice the environment's
        tolerance) moved a little off it, inside the shrunk space: shortest paths bend at corners
        of the pieces, and a beam through such a corner would put a vertex on it, where a path
        reads no clear sensor word (the simulator refuses it)."""
        import math

        import shapely

        tree = self.d.interval_tree
        margin = 2 * self.d.environment.tolerance

        def near_beam(p: Point2) -> bool:
            return bool(len(tree.query(shapely.Point(p), predicate="dwithin", distance=margin)))

        out = list(loop)
        for k in range(1, len(out) - 1):
            if not near_beam(out[k]):
                continue
            a, (vx, vy), b = out[k - 1], out[k], out[k + 1]
            for r in (2 * margin, 4 * margin, 8 * margin, 16 * margin):
                moved = [(vx + r * math.cos(t), vy + r * math.sin(t))
                         for t in (i * math.pi / 8 for i in range(16))]
                fits = [q for q in moved if not near_beam(q)
                        and self.free.covers(shapely.LineString([a, q, b]))]
                if fits:
                    out[k] = fits[0]
                    break
        return tuple(out)

    def path(self, piece: int, a: Point2, b: Point2) -> list[Point2]:
        """A shortest path from ``a`` to ``b`` inside one piece."""
        from shapely.geometry import LineString

        from beamfilter.geometry.triangulation import TriangulatedPolygon

        polygon = self.pieces[piece]
        if polygon.covers(LineString([a, b])):
            return [a, b]
        if piece not in self._triangulations:
            self._triangulations[piece] = TriangulatedPolygon(polygon)
        for candidate in self._triangulations[piece].paths(a, b):
            if polygon.covers(LineString(candidate)):
                return list(candidate)
        raise _NoLoopFound(f"no path inside a piece from {a} to {b}")  # pragma: no cover

    def loop(self, home: int, x0: Point2, word: FreeWord) -> tuple[Point2, ...]:
        """The loop of ``word`` at ``x0``: its letters' loops end to end."""
        loops: dict[str, list[Point2]] = {}
        out: list[Point2] = [x0]
        for g, e in word.letters:
            if g not in loops:
                loops[g] = self.generator_loop(home, x0, g)
            piece = loops[g] if e > 0 else loops[g][::-1]
            out.extend(piece[1:])
        return tuple(out)

    def generator_loop(self, home: int, x0: Point2, generator: str) -> list[Point2]:
        """A loop from ``x0`` (in piece ``home``) whose crossing word is ``generator``."""
        from collections import deque

        target = (2 * self.basis.generators.index(generator),)
        by_piece: dict[int, list[int]] = {}
        sites = self.crossings()
        for k, site in enumerate(sites):
            by_piece.setdefault(site[0], []).append(k)
        start: tuple[int, tuple[int, ...]] = (home, ())
        back: dict[tuple[int, tuple[int, ...]], tuple[Any, int] | None] = {start: None}
        queue = deque([start])
        goal = (home, target)
        while queue and goal not in back and len(back) < self.MAX_STATES:
            piece, word = queue.popleft()
            for k in by_piece.get(piece, ()):
                _, nxt, letter, _, _ = sites[k]
                red = word[:-1] if word and word[-1] == letter ^ 1 else (*word, letter)
                state = (nxt, red)
                if len(red) <= self.MAX_WORD and state not in back:
                    back[state] = ((piece, word), k)
                    queue.append(state)
        if goal not in back:
            raise _NoLoopFound(generator)
        used: list[int] = []
        state = goal
        while back[state] is not None:
            prev, k = back[state]  # type: ignore[misc]
            used.append(k)
            state = prev
        used.reverse()
        out: list[Point2] = [x0]
        here = home
        for k in used:
            _, nxt, _, a, bpt = sites[k]
            out.extend(self.path(here, out[-1], a)[1:])
            out.append(bpt)
            here = nxt
        out.extend(self.path(here, out[-1], x0)[1:])
        return out
