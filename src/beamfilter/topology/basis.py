"""The standard basis of the fundamental group (docs/homotopy-basis.md) and the ground truth it
gives (docs/simulate.md).

Every obstacle ``o`` has an anchor ``p_o`` (its ``anchor`` property, else its topmost vertex, ties
by smallest ``x``) and an *imaginary beam*, the upward vertical ray from ``p_o``. The class of a
loop in ``X`` is the reduced word of its crossings with those rays, in order along the loop:
crossing the ray of ``o`` in the ``-x`` direction (counterclockwise around ``p_o``) reads ``o``,
in the ``+x`` direction ``o^-1``.

Crossings are decided exactly from the polyline's vertices with a half-open convention on ``x``:
a point is on the *east* side of the ray's line when ``x >= a`` (``a`` the anchor's ``x``) and on
the *west* side when ``x < a``; a segment crosses the line when its ends are on different sides,
and it crosses the *ray* when, in addition, the line is met above the anchor. So a vertex lying
exactly on a ray counts as east of it: touching the ray and going back contributes nothing (or a
letter and its inverse, which cancel), and passing through it counts once. A vertical segment on
the line never crosses it. A path in ``X`` never enters an obstacle, so it cannot cross a part of
a ray inside one: no test for that is needed.

:func:`winding_by_angles` is an independent ground truth for the winding numbers: the signed
angle swept around each anchor, in turns.

Examples
--------
>>> from beamfilter.environment import Environment, Obstacle
>>> env = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)),
...                   obstacles=(Obstacle("o1", ((2, 2), (4, 2), (3, 4))),
...                              Obstacle("o2", ((6, 2), (8, 2), (7, 4)))))
>>> basis = HomotopyBasis.of(env)
>>> basis.to_json()
{'o1': [3.0, 4.0], 'o2': [7.0, 4.0]}
>>> loop = [(1, 1), (5, 1), (5, 5), (1, 5), (1, 1)]   # once counterclockwise around o1
>>> print(crossing_word(basis, loop))
o1
>>> winding_by_angles(basis, loop)
{'o1': 1, 'o2': 0}
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from beamfilter.environment import Environment, Point2, validate
from beamfilter.errors import InvalidEnvironmentError, PathError
from beamfilter.topology.freegroup import FreeWord

if TYPE_CHECKING:
    from beamfilter.geometry.decomposition import Decomposition
    from beamfilter.graph.region_graph import RegionGraph

__all__ = [
    "HomotopyBasis",
    "RayCrossing",
    "crossing_word",
    "ray_crossings",
    "true_class",
    "true_winding",
    "winding_around",
    "winding_by_angles",
]

# Segments are processed in blocks of this many so that the (segments x anchors) work arrays stay
# small however long the polyline is.
_BLOCK = 1 << 15


@dataclass(frozen=True, eq=False)
class HomotopyBasis:
    """The basis of docs/homotopy-basis.md: one generator per obstacle, read off an upward ray from
    its anchor.

    Parameters
    ----------
    generators
        Obstacle ids, in file order.
    anchors
        The anchor point of each generator.

    Raises
    ------
    InvalidEnvironmentError
        If the keys of ``anchors`` are not the generators, or two anchors have the same ``x``.

    Examples
    --------
    >>> b = HomotopyBasis(("o1", "o2"), {"o1": (0.0, 1.0), "o2": (2.0, 1.0)})
    >>> b.generators, b.to_json()
    (('o1', 'o2'), {'o1': [0.0, 1.0], 'o2': [2.0, 1.0]})
    >>> HomotopyBasis(("o1", "o2"), {"o1": (0.0, 1.0), "o2": (0.0, 3.0)})
    Traceback (most recent call last):
    ...
    beamfilter.errors.InvalidEnvironmentError: feature 'o2': anchor (0, 3) has the same x as \
the anchor (0, 1) of obstacle 'o1', so their imaginary rays overlap; give one of them an explicit \
"anchor" property with a different x
    """

    generators: tuple[str, ...]
    anchors: dict[str, Point2]

    def __post_init__(self) -> None:
        gens = tuple(self.generators)
        if len(set(gens)) != len(gens):
            raise InvalidEnvironmentError(None, f"generators {list(gens)!r} repeat a name")
        if set(self.anchors) != set(gens):
            raise InvalidEnvironmentError(
                None, f"anchors {sorted(self.anchors)!r} do not match generators {list(gens)!r}")
        anchors = {g: (float(self.anchors[g][0]), float(self.anchors[g][1])) for g in gens}
        object.__setattr__(self, "generators", gens)
        object.__setattr__(self, "anchors", anchors)
        _check_distinct_x(gens, anchors, 0.0)

    @classmethod
    def of(cls, source: Environment | Decomposition | RegionGraph) -> HomotopyBasis:
        """The basis of an environment (or of the environment of a decomposition or graph).

        Anchors whose ``x`` differ by no more than the environment's tolerance count as equal,
        since their rays would be numerically indistinguishable.

        Raises
        ------
        InvalidEnvironmentError
            Naming the obstacle, if two anchors have the same ``x``.

        Examples
        --------
        >>> from beamfilter.environment import Environment, Obstacle
        >>> square = Obstacle("o1", ((0, 0), (2, 0), (2, 2), (0, 2)))
        >>> triangle = Obstacle("o2", ((5, 0), (6, 0), (6, 1)), anchor=(5.5, 0.2))
        >>> env = Environment(obstacles=(square, triangle))
        >>> HomotopyBasis.of(env).to_json()
        {'o1': [0.0, 2.0], 'o2': [5.5, 0.2]}
        """
        env = _environment_of(source)
        gens = tuple(o.id for o in env.obstacles)
        anchors = {o.id: (float(o.anchor_point[0]), float(o.anchor_point[1]))
                   for o in env.obstacles}
        _check_distinct_x(gens, anchors, env.tolerance)
        return cls(gens, anchors)

    def to_json(self) -> dict[str, list[float]]:
        """``{"o1": [x, y], ...}`` in generator order (the ``"basis"`` of the CLI's JSON)."""
        return {g: [self.anchors[g][0], self.anchors[g][1]] for g in self.generators}

    def anchor(self, generator: str) -> Point2:
        """The anchor of ``generator``."""
        return self.anchors[generator]

    @cached_property
    def _xs(self) -> np.ndarray:
        return np.array([self.anchors[g][0] for g in self.generators], dtype=float)

    @cached_property
    def _ys(self) -> np.ndarray:
        return np.array([self.anchors[g][1] for g in self.generators], dtype=float)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HomotopyBasis):
            return NotImplemented
        return self.generators == other.generators and self.anchors == other.anchors

    def __hash__(self) -> int:
        return hash((self.generators, tuple(self.anchors[g] for g in self.generators)))

    def __repr__(self) -> str:
        return f"HomotopyBasis({self.to_json()!r})"


def _environment_of(source: Any) -> Environment:
    if isinstance(source, Environment):
        return validate(source)
    if hasattr(source, "decomposition"):
        return source.decomposition.environment
    if hasattr(source, "environment"):
        return source.environment
    raise TypeError(f"expected an Environment, Decomposition or RegionGraph, not {source!r}")


def _check_distinct_x(gens: Sequence[str], anchors: Mapping[str, Point2], tol: float) -> None:
    order = sorted(gens, key=lambda g: anchors[g][0])
    for g, h in itertools.pairwise(order):
        if anchors[h][0] - anchors[g][0] <= tol:
            first, second = sorted((g, h), key=gens.index)
            a, b = anchors[first], anchors[second]
            raise InvalidEnvironmentError(
                second,
                f"anchor ({b[0]:g}, {b[1]:g}) has the same x as the anchor ({a[0]:g}, {a[1]:g}) "
                f"of obstacle {first!r}, so their imaginary rays overlap; give one of them an "
                f'explicit "anchor" property with a different x')


@dataclass(frozen=True, slots=True, kw_only=True)
class RayCrossing:
    """One crossing of a polyline with an imaginary ray.

    ``segment`` is the index of the polyline segment (from vertex ``segment`` to
    ``segment + 1``), ``exponent`` is ``+1`` for a crossing in the ``-x`` direction and ``-1``
    for ``+x``.
    """

    point: Point2
    generator: str
    exponent: int
    segment: int


def _crossing_arrays(basis: HomotopyBasis,
                     polyline: Sequence[Point2]) -> tuple[np.ndarray, ...]:
    """Segment index, generator index, exponent and point (x, y) of every crossing, in order."""
    pts = np.asarray(polyline, dtype=float).reshape(-1, 2)
    empty_i = np.zeros(0, dtype=np.int64)
    empty_f = np.zeros(0, dtype=float)
    if len(pts) < 2 or not basis.generators:
        return empty_i, empty_i, empty_i, empty_f, empty_f
    ax, ay = basis._xs, basis._ys
    out: list[tuple[np.ndarray, ...]] = []
    for lo in range(0, len(pts) - 1, _BLOCK):
        hi = min(lo + _BLOCK, len(pts) - 1)
        x0, y0 = pts[lo:hi, 0], pts[lo:hi, 1]
        x1, y1 = pts[lo + 1:hi + 1, 0], pts[lo + 1:hi + 1, 1]
        east0 = x0[:, None] >= ax[None, :]
        east1 = x1[:, None] >= ax[None, :]
        seg, gen = np.nonzero(east0 != east1)
        if len(seg) == 0:
            continue
        dx = x1[seg] - x0[seg]  # never 0: the ends are on different sides
        t = (ax[gen] - x0[seg]) / dx
        y = y0[seg] + t * (y1[seg] - y0[seg])
        keep = y > ay[gen]
        seg, gen, t, y = seg[keep], gen[keep], t[keep], y[keep]
        # east -> west is the -x direction, counterclockwise around the anchor: the generator
        exp = np.where(east0[seg, gen], 1, -1)
        order = np.lexsort((t, seg))
        out.append((seg[order] + lo, gen[order], exp[order], ax[gen[order]], y[order]))
    if not out:
        return empty_i, empty_i, empty_i, empty_f, empty_f
    return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))


def ray_crossings(basis: HomotopyBasis, polyline: Sequence[Point2]) -> tuple[RayCrossing, ...]:
    """The crossings of a polyline with the imaginary rays, in order along it.

    Parameters
    ----------
    basis
        The basis whose rays to cross.
    polyline
        The vertices of the polyline (open; close it yourself for a loop).

    Returns
    -------
    tuple of RayCrossing
        In order along the polyline, with the half-open convention of the module docstring.

    Examples
    --------
    >>> b = HomotopyBasis(("o1",), {"o1": (0.0, 0.0)})
    >>> [(c.generator, c.exponent, c.point) for c in ray_crossings(b, [(1, 1), (-1, 1)])]
    [('o1', 1, (0.0, 1.0))]
    >>> ray_crossings(b, [(-1, 1), (0, 1), (-1, 2)])   # touching and going back
    (RayCrossing(point=(0.0, 1.0), generator='o1', exponent=-1, segment=0), \
RayCrossing(point=(0.0, 1.0), generator='o1', exponent=1, segment=1))
    """
    seg, gen, exp, xs, ys = _crossing_arrays(basis, polyline)
    gens = basis.generators
    return tuple(
        RayCrossing(point=(float(x), float(y)), generator=gens[g], exponent=int(e), segment=int(s))
        for s, g, e, x, y in zip(seg.tolist(), gen.tolist(), exp.tolist(), xs.tolist(),
                                 ys.tolist(), strict=True))


def crossing_word(basis: HomotopyBasis, polyline: Sequence[Point2]) -> FreeWord:
    """The reduced word of a polyline's crossings with the imaginary rays (docs/homotopy-basis.md).

    For a loop in ``X`` this is its homotopy class; for an open polyline it is the word the
    general method of Sec. 5.3 attaches to a sample path. The polyline is not closed
    automatically (see :func:`true_class`).

    Parameters
    ----------
    basis
        The basis.
    polyline
        Vertices of the polyline.

    Returns
    -------
    FreeWord
        Freely reduced.

    Examples
    --------
    >>> b = HomotopyBasis(("o1", "o2"), {"o1": (0.0, 0.0), "o2": (4.0, 0.0)})
    >>> # clockwise around both anchors, then counterclockwise around o1 only
    >>> loop = [(-1, -1), (-1, 1), (5, 1), (5, -1), (-1, -1), (1, -1), (1, 1), (-1, 1),
    ...         (-1, -1)]
    >>> print(crossing_word(b, loop))   # not o2^-1: the group is not commutative
    o1^-1 o2^-1 o1
    """
    _, gen, exp, _, _ = _crossing_arrays(basis, polyline)
    gens = basis.generators
    return FreeWord.from_letters(zip(map(gens.__getitem__, gen.tolist()), exp.tolist(),
                                     strict=True))


def true_class(basis: HomotopyBasis, path: Sequence[Point2]) -> FreeWord:
    """The homotopy class of a path as a loop: closed by the straight segment back to its start.

    This is docs/homotopy-basis.md's rule for open paths from ``x_0`` to ``x_1``; for a closed path
    (last point equal to the first) it is :func:`crossing_word`. The closing segment is read like
    any other part of the path; if it passes through an obstacle, the result depends on which side
    of that obstacle's anchor it passes, as for any loop that is not in ``X``.

    Examples
    --------
    >>> b = HomotopyBasis(("o1",), {"o1": (0.0, 0.0)})
    >>> print(true_class(b, [(1, -1), (1, 1), (-1, 1), (-1, -1)]))
    o1
    """
    pts = [(float(p[0]), float(p[1])) for p in path]
    if len(pts) >= 2 and pts[-1] != pts[0]:
        pts.append(pts[0])
    return crossing_word(basis, pts)


def winding_by_angles(basis: HomotopyBasis, closed_polyline: Sequence[Point2]) -> dict[str, int]:
    """Winding numbers around every anchor, from the signed angle the polyline sweeps.

    Independent of the rays: the ground truth the exponent sums of :func:`crossing_word` are
    checked against. The polyline is closed with a straight segment if it is not closed already.

    Parameters
    ----------
    basis
        The basis (only its anchors are used).
    closed_polyline
        The loop's vertices; it must not pass through an anchor.

    Returns
    -------
    dict of str to int
        Counterclockwise turns around each anchor, in generator order.

    Raises
    ------
    PathError
        If the loop passes through an anchor.

    Examples
    --------
    >>> b = HomotopyBasis(("o1", "o2"), {"o1": (0.0, 0.0), "o2": (4.0, 0.0)})
    >>> square = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    >>> winding_by_angles(b, square + square)
    {'o1': 2, 'o2': 0}
    """
    return winding_around({g: basis.anchors[g] for g in basis.generators}, closed_polyline)


def winding_around(points: Mapping[str, Point2],
                   closed_polyline: Sequence[Point2]) -> dict[str, int]:
    """Counterclockwise turns of a closed polyline around each of some named points.

    Like :func:`winding_by_angles` but for any points, which need not form a valid basis (for
    example two anchors with the same ``x``): winding numbers around obstacles do not depend on
    where in the obstacle the point is.

    Raises
    ------
    PathError
        If the loop passes through one of the points.

    Examples
    --------
    >>> winding_around({"p": (0, 0), "q": (0, 5)}, [(-1, -1), (1, -1), (1, 1), (-1, 1)])
    {'p': 1, 'q': 0}
    """
    pts = np.asarray(closed_polyline, dtype=float).reshape(-1, 2)
    result = dict.fromkeys(points, 0)
    if len(pts) < 2:
        return result
    if not np.array_equal(pts[0], pts[-1]):
        pts = np.vstack([pts, pts[:1]])
    for g, (px, py) in points.items():
        vx = pts[:, 0] - float(px)
        vy = pts[:, 1] - float(py)
        if bool(np.any((vx == 0) & (vy == 0))):
            raise PathError(f"the loop passes through the anchor of {g!r}")
        cross = vx[:-1] * vy[1:] - vy[:-1] * vx[1:]
        dot = vx[:-1] * vx[1:] + vy[:-1] * vy[1:]
        if bool(np.any((cross == 0) & (dot < 0))):
            raise PathError(f"the loop passes through the anchor of {g!r}")
        turns = float(np.arctan2(cross, dot).sum()) / (2 * math.pi)
        n = round(turns)
        if abs(turns - n) > 1e-6:  # pragma: no cover - only with a point almost on the loop
            raise PathError(f"the loop passes through the anchor of {g!r} "
                             f"(it sweeps {turns:.6f} turns around it)")
        result[g] = int(n)
    return result


true_winding = winding_by_angles
