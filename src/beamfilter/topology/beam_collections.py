"""Which beam collections the perfect and forest methods apply to (docs/homotopy-basis.md).

Both methods need a *sufficient DDD* collection: every beam directed, every label on exactly one
beam, no beam crossing or ending on another, and no region enclosing an obstacle. A *perfect*
collection (the paper's Prop. 5.1) is the special case of one beam per obstacle, each joining its
obstacle to the outer wall (or running to infinity). :func:`ddd_problem` and
:func:`perfect_problem` say in words why a collection is not of the kind (``None`` when it is).
"""

from __future__ import annotations

from shapely.geometry import Point

from beamfilter.environment import Environment, Point2
from beamfilter.geometry.decomposition import Decomposition, Interval, decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph

__all__ = [
    "ddd_problem",
    "end_contacts",
    "intervals_by_label",
    "is_perfect",
    "is_sufficient_ddd",
    "perfect_problem",
]


def _graph_of(source: Environment | Decomposition | RegionGraph) -> RegionGraph:
    if isinstance(source, RegionGraph):
        return source
    if isinstance(source, Decomposition):
        return region_graph(source)
    if isinstance(source, Environment):
        return region_graph(decompose(source))
    raise TypeError(f"expected an Environment, Decomposition or RegionGraph, not {source!r}")


def intervals_by_label(g: RegionGraph) -> dict[str, list[Interval]]:
    """Each label's intervals (the pieces of its beams between crossings), in graph order."""
    out: dict[str, list[Interval]] = {}
    for iv in g.decomposition.intervals:
        out.setdefault(iv.label, []).append(iv)
    return out


def ddd_problem(source: Environment | Decomposition | RegionGraph) -> str | None:
    """Why the beams are not a sufficient DDD collection, or ``None`` when they are.

    Examples
    --------
    >>> import beamfilter as bf
    >>> ddd_problem(bf.examples.plan("fig7").environment)
    "beam 'b' is undirected"
    >>> print(ddd_problem(bf.examples.plan("sufficient_tree").environment))
    None
    """
    g = _graph_of(source)
    problem = _beams_problem(g)
    if problem is not None:
        return problem
    for r in g.decomposition.regions:
        if r.encloses:
            return (f"region {r.id} encloses obstacle(s) {', '.join(r.encloses)}, so the "
                    "collection is not sufficient")
    return None


def _beams_problem(g: RegionGraph) -> str | None:
    """Why the beams are not disjoint, distinguishable and directed, or ``None``."""
    env = g.decomposition.environment
    by_label = intervals_by_label(g)
    for b in env.beams:
        if not b.directed:
            return f"beam {b.id!r} is undirected"
    seen: dict[str, str] = {}
    for b in env.beams:
        if b.label in seen:
            return f"beams {seen[b.label]!r} and {b.id!r} share the label {b.label!r}"
        seen[b.label] = b.id
    for b in env.beams:
        pieces = by_label.get(b.label, [])
        if len(pieces) != 1:
            return (f"beam {b.id!r} is cut into {len(pieces)} intervals by other beams "
                    "(the beams are not disjoint)")
    return None


def is_sufficient_ddd(source: Environment | Decomposition | RegionGraph) -> bool:
    """Whether the beams are a sufficient collection of DDD beams (Props. 5.2–5.3 apply).

    Examples
    --------
    >>> import beamfilter as bf
    >>> is_sufficient_ddd(bf.examples.plan("sufficient_tree").environment)
    True
    >>> is_sufficient_ddd(bf.examples.plan("insufficient").environment)
    False
    """
    return ddd_problem(source) is None


def end_contacts(env: Environment, point: Point2) -> list[str]:
    """What a beam end touches: obstacle ids and ``"wall"`` (the virtual one when unbounded)."""
    pt = Point(point)
    tol = 4 * env.tolerance
    out = [o.id for o in env.obstacles if o.shape.exterior.distance(pt) <= tol]
    if env.wall.exterior.distance(pt) <= tol:
        out.append("wall")
    return out


def perfect_problem(source: Environment | Decomposition | RegionGraph) -> str | None:
    """Why the beams are not a perfect collection (Prop. 5.1), or ``None`` when they are.

    Perfect: DDD beams, exactly one per obstacle, each joining its obstacle to the outer wall (or
    a ray to infinity).

    Examples
    --------
    >>> import beamfilter as bf
    >>> print(perfect_problem(bf.examples.plan("perfect").environment))
    None
    >>> perfect_problem(bf.examples.plan("sufficient_tree").environment)
    "beam 'b' joins o1 and o2, not an obstacle and the wall"
    """
    g = _graph_of(source)
    problem = _beams_problem(g)
    if problem is not None:
        return problem
    env = g.decomposition.environment
    owner: dict[str, str] = {}
    for b in env.beams:
        ends = [end_contacts(env, b.p), end_contacts(env, b.q)]
        kinds = sorted(("wall" in e, tuple(x for x in e if x != "wall")) for e in ends)
        if not (len(kinds[0][1]) == 1 and not kinds[0][0] and kinds[1] == (True, ())):
            what = " and ".join(" ".join(e) if e else "nothing" for e in ends)
            return f"beam {b.id!r} joins {what}, not an obstacle and the wall"
        oid = kinds[0][1][0]
        if oid in owner:
            return f"obstacle {oid!r} has two beams, {owner[oid]!r} and {b.id!r}"
        owner[oid] = b.id
    for o in env.obstacles:
        if o.id not in owner:
            return f"obstacle {o.id!r} has no beam to the wall"
    if len(g.decomposition.regions) != 1:  # pragma: no cover - implied by the checks above
        return f"the beams leave {len(g.decomposition.regions)} regions, not one"
    return ddd_problem(g)  # sufficiency, implied too


def is_perfect(source: Environment | Decomposition | RegionGraph) -> bool:
    """Whether the beams are a perfect collection (Prop. 5.1).

    Examples
    --------
    >>> import beamfilter as bf
    >>> is_perfect(bf.examples.plan("perfect").environment)
    True
    >>> is_perfect(bf.examples.plan("sufficient_tree").environment)
    False
    """
    return perfect_problem(source) is None
