"""``goal ddd``: what it takes to make the existing beams distinguishable and directed.

- Beams that share a label get labels of their own: the first beam (in file order) keeps the
  label, the others get fresh ones (a new sensor id each: re-wiring, no new hardware).
- An undirected beam that is not half of a declared pair gets a second undirected beam beside it,
  parallel, declared as its ``pair`` (paper Fig. 4): the two act as one directed beam.
- Beams that cross or end on each other are not disjoint; no added beam changes that, so the
  advice names them and leaves them.

The result is checked: with every pair read as one directed beam
(:func:`beamfilter.filters.paired.paired_environment`), every beam must be directed and every
label used once.
"""

from __future__ import annotations

import math

import shapely
from shapely.geometry import LineString, Point

from beamfilter.advise.geometry import Mounts
from beamfilter.advise.plan import AddedBeam, Advice, fresh_names, with_beams
from beamfilter.environment import Beam, Environment, Point2, validate
from beamfilter.errors import GoalImpossibleError, InvalidEnvironmentError

__all__ = ["PAIR_GAP", "advise_ddd", "crossing_beams", "ddd_gaps"]

#: Distance between the two beams of an added pair, as a fraction of the plan's diameter.
PAIR_GAP = 0.006


def crossing_beams(env: Environment) -> list[tuple[str, str]]:
    """Pairs of beam ids that cross or touch (in file order)."""
    env = validate(env)
    segs = [b.segment for b in env.beams]
    if len(segs) < 2:
        return []
    tree = shapely.STRtree(segs)
    left, right = tree.query(segs, predicate="dwithin", distance=4 * env.tolerance)
    out = []
    for i, j in sorted({(min(a, b), max(a, b)) for a, b in zip(left.tolist(), right.tolist(),
                                                              strict=True) if a != b}):
        bi, bj = env.beams[i], env.beams[j]
        if bi.pair == bj.id or bj.pair == bi.id:
            continue
        out.append((bi.id, bj.id))
    return out


def ddd_gaps(env: Environment) -> str | None:
    """Why the beams, pairs read as directed beams, are not distinguishable and directed."""
    from beamfilter.filters.paired import paired_environment

    virtual = paired_environment(validate(env))
    seen: dict[str, str] = {}
    for b in virtual.beams:
        if not b.directed:
            return f"beam {b.id!r} is undirected"
        if b.label in seen:
            return f"beams {seen[b.label]!r} and {b.id!r} share the label {b.label!r}"
        seen[b.label] = b.id
    return None


def advise_ddd(env: Environment) -> Advice:
    """Own labels for beams that share one, a pair beside each undirected beam.

    Examples
    --------
    >>> import beamfilter as bf
    >>> advice = advise_ddd(bf.examples.plan("fig7").environment)
    >>> [(a.beam.pair, a.beam.directed) for a in advice.added], advice.achieved
    ([('b', False)], 'distinguishable and directed (not disjoint)')
    """
    env = validate(env)
    crossing = crossing_beams(env)
    disjoint_note = tuple(f"beams {a!r} and {b!r} cross or touch: the beams are not disjoint, "
                          "which no added beam can fix (move one of them)" for a, b in crossing)
    if ddd_gaps(env) is None:
        return Advice("ddd", with_beams(env, ()), already_met=True,
                      achieved=_achieved(crossing), notes=disjoint_note)
    first_of: dict[str, str] = {}
    shared = []
    for b in env.beams:
        if b.label in first_of:
            shared.append(b.id)
        else:
            first_of[b.label] = b.id
    names = iter(fresh_names(env, 2 * len(env.beams) + 2))
    relabel = {bid: next(names) for bid in shared}
    mounts = Mounts(env)
    added: list[AddedBeam] = []
    current = with_beams(env, (), relabel=relabel)
    for b in env.beams:
        if b.directed or b.pair is not None:
            continue
        name = next(names)
        made = None
        for side in (1.0, -1.0):
            copy = _beside(mounts, b, side * PAIR_GAP * env.diameter)
            if copy is None:
                continue
            given = env.original.beam(b.id) if env.original is not None else b
            if given.ray:  # a ray's partner is a ray too, beside it all the way to infinity
                ux, uy = b.direction
                copy = (copy[0], (copy[0][0] + ux, copy[0][1] + uy))
            beam = Beam(name, copy[0], copy[1], label=name, directed=False, pair=b.id,
                        ray=given.ray)
            try:
                trial = validate(with_beams(current, (beam,)))
            except InvalidEnvironmentError:
                continue
            made, current = beam, with_beams(trial, ())
            break
        if made is None:
            raise GoalImpossibleError(None, f"beam {b.id!r} is undirected and there is no room "
                                            "beside it for a second beam to pair it with")
        added.append(AddedBeam(made, f"pairs with {b.id} (undirected): crossing {b.id} then "
                                     f"{made.id} reads as one directed crossing (paper Fig. 4)",
                               (b.id, b.id)))
    plan = with_beams(env, tuple(a.beam for a in added), relabel=relabel)
    problem = ddd_gaps(plan)
    achieved = _achieved(crossing) if problem is None else f"not ddd: {problem}"
    notes = tuple(f"beam {bid!r} shared the label {env.beam(bid).label!r} with "
                  f"{first_of[env.beam(bid).label]!r}: it gets its own label {new!r}"
                  for bid, new in relabel.items()) + disjoint_note
    return Advice("ddd", plan, tuple(added), relabeled=relabel, achieved=achieved, notes=notes)


def _achieved(crossing: list[tuple[str, str]]) -> str:
    return "distinguishable and directed" + ("" if not crossing else " (not disjoint)")


def _beside(mounts: Mounts, b: Beam, offset: float) -> tuple[Point2, Point2] | None:
    """The beam moved sideways by ``offset``, its mounted ends reaching what the original's reach
    (along its own line), its free ends beside the original's."""
    ux, uy = b.direction
    nx, ny = -uy * offset, ux * offset
    p2 = (b.p[0] + nx, b.p[1] + ny)
    q2 = (b.q[0] + nx, b.q[1] + ny)
    far = 4 * mounts.env.diameter
    line = LineString([(p2[0] - far * ux, p2[1] - far * uy), (q2[0] + far * ux, q2[1] + far * uy)])
    inside = line.intersection(mounts.region)
    mid = Point((p2[0] + q2[0]) / 2, (p2[1] + q2[1]) / 2)
    piece = next((g for g in shapely.get_parts(inside) if g.distance(mid) <= mounts.tol), None)
    if piece is None or piece.geom_type != "LineString":
        return None
    a, z = piece.coords[0], piece.coords[-1]
    # order the piece's ends along the beam
    if (z[0] - a[0]) * ux + (z[1] - a[1]) * uy < 0:
        a, z = z, a
    start = (a[0], a[1]) if mounts.mount_at(b.p) else p2
    end = (z[0], z[1]) if mounts.mount_at(b.q) else q2
    if math.dist(start, end) <= 0:
        return None
    return start, end
