"""``goal sufficient``: the fewest new beams that make every region simply connected, shortest.

Components (obstacles chained by beams count as one, the wall's component is the root) are the
vertices of a complete graph; an edge between two components is weighted by the shortest free
segment between their mounts (obstacles, or the wall). A minimum spanning tree of that graph
(scipy's) gives the beams: one per enclosed component, least total length. docs/advise.md states
why this is optimal and where it is a heuristic.

Every beam is checked on the decomposition of the plan it makes: a beam whose plan does not lose
a hole is tried again with its ends nudged off vertices; the answer says "sufficient" only when
the final decomposition has every region simply connected.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree
from shapely.geometry import LineString, Point, Polygon

from beamfilter.advise.geometry import Component, Mounts, components, free_segment, nudged
from beamfilter.advise.plan import AddedBeam, Advice, fresh_names, with_beams
from beamfilter.environment import Beam, Environment, Point2, validate
from beamfilter.errors import GoalImpossibleError, InvalidEnvironmentError
from beamfilter.geometry.decomposition import Decomposition, decompose

__all__ = ["advise_sufficient", "enclosed_components", "holes"]

Progress = Callable[[int, int], None]


def holes(d: Decomposition) -> int:
    """How many holes the regions have in all (0: every region simply connected)."""
    return sum(r.hole_count for r in d.regions)


def enclosed_components(env: Environment) -> list[Component]:
    """The components a new beam must join to the wall: not joined yet, and making a hole."""
    return [c for c in components(validate(env))
            if not c.wall and (c.obstacles or c.encloses_face)]


def _mount_names(c: Component) -> list[str]:
    """Where a new beam may end on a component: the wall, its obstacles; on a loop of beams
    touching nothing (no obstacle to mount on), one of those beams."""
    if not c.wall and not c.obstacles:
        return [f"beam:{b}" for b in c.beams]
    return (["wall"] if c.wall else []) + list(c.obstacles)


def advise_sufficient(env: Environment, *, progress: Progress | None = None) -> Advice:
    """The fewest beams, of least total length, that make every region simply connected.

    Examples
    --------
    >>> import beamfilter as bf
    >>> advice = advise_sufficient(bf.examples.plan("insufficient").environment)
    >>> [(a.joins, round(a.length, 3)) for a in advice.added], advice.achieved
    ([(('o2', 'wall'), 2.0)], 'sufficient')
    """
    env = validate(env)
    before = decompose(env)
    comps = components(env)
    root = comps[0] if comps and comps[0].wall else Component((), (), True)
    todo = enclosed_components(env)
    if not todo and holes(before) == 0:
        return Advice("sufficient", with_beams(env, ()), already_met=True,
                      achieved="sufficient")
    notes: list[str] = []
    floating = [c for c in todo if not c.obstacles]
    for c in floating:
        notes.append(f"beams {', '.join(c.beams)} close a loop touching nothing; the new beam "
                     "for them ends on one of them")
    nodes = [root, *todo]
    mounts = Mounts(env)
    n = len(nodes)
    segs: dict[tuple[int, int], tuple[Point2, Point2]] = {}
    weights = np.zeros((n, n))
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    for step, (i, j) in enumerate(pairs):
        seg = free_segment(mounts, _mount_names(nodes[j]), _mount_names(nodes[i]))
        if seg is not None:
            segs[(i, j)] = seg
            weights[i, j] = math.dist(*seg)
        if progress is not None:
            progress(step + 1, len(pairs))
    tree = minimum_spanning_tree(csr_matrix(weights)).toarray()
    sym = (tree + tree.T) > 0
    order, parent = breadth_first_order(csr_matrix(sym.astype(float)), 0, directed=False)
    if len(order) < n:
        stuck = next(k for k in range(n) if k not in set(order.tolist()))
        name = (nodes[stuck].obstacles or (None,))[0]
        raise GoalImpossibleError(name, f"no straight segment through free space joins "
                                        f"{nodes[stuck].name} to the wall or to an obstacle "
                                        "that could reach it")
    where = {o: r.id for r in before.regions for o in r.encloses}
    names = fresh_names(env, n - 1)
    added: list[AddedBeam] = []
    exact = True
    current = env
    current_holes = holes(before)
    for child in order.tolist()[1:]:
        par = int(parent[child])
        key = (min(par, child), max(par, child))
        p, q = segs[key]
        if key[0] == child:  # stored from child to parent's mounts the other way round
            p, q = q, p
        # p on the child, q towards the wall: a counterclockwise loop around the child crosses
        # positively (the orientation of docs/environments.md)
        p, q = _oriented(mounts, (p, q), nodes[child])
        if _already_joined(current, nodes[child], nodes[par]):
            notes.append(f"{nodes[child].name} got joined by an earlier beam crossing its beams")
            exact = False
            continue
        name = names[len(added)]
        ray = (not env.bounded) and mounts.mount_at(q) == "wall"
        chosen = None
        tries = _variants(mounts, p, q)
        direct = free_segment(mounts, _mount_names(nodes[child]), ["wall"])
        if direct is not None:
            tries += [v for v in _variants(mounts, *_oriented(mounts, direct, nodes[child]))
                      if v not in tries]
        for variant, (vp, vq) in enumerate(tries):
            ray = (not env.bounded) and mounts.mount_at(vq) == "wall"
            beam = Beam(name, vp, vq, label=name, directed=True, ray=ray)
            tried = _try(current, beam)
            if tried is not None and holes(tried[1]) < current_holes:
                chosen, current, current_holes = beam, tried[0], holes(tried[1])
                if variant:
                    exact = False
                    notes.append(f"beam {name}: the shortest segment did not decompose as "
                                 "it should; an end was moved off a vertex or the beam runs "
                                 "straight to the wall instead")
                break
        if chosen is None:
            notes.append(f"no beam for {nodes[child].name} made the decomposition lose a hole")
            exact = False
            continue
        region = where.get((nodes[child].obstacles or ("",))[0])
        inside = f" (enclosed by {region})" if region else ""
        target = "the wall" if nodes[par].wall else f"{nodes[par].name}, itself joined to the wall"
        child_mount = mounts.mount_at(chosen.p) or nodes[child].name
        parent_mount = mounts.mount_at(chosen.q) or nodes[par].name
        added.append(AddedBeam(chosen, f"joins {nodes[child].name}{inside} to {target}",
                               (child_mount, parent_mount)))
        if key not in _clean(segs, mounts, nodes, key):
            exact = False
    extra = _repair(current, mounts, added=added, notes=notes)
    if extra is not None:
        current, exact = extra, False
    final = decompose(current)
    achieved = "sufficient" if holes(final) == 0 else _still(final)
    return Advice("sufficient", with_beams(env, tuple(a.beam for a in added)), tuple(added),
                  achieved=achieved, exact=exact and not floating, notes=tuple(notes))


def _try(current: Environment, beam: Beam) -> tuple[Environment, Decomposition] | None:
    """The plan with ``beam`` added and its decomposition, or ``None`` if it is invalid."""
    try:
        trial = validate(with_beams(current, (beam,)))
        return trial, decompose(trial)
    except InvalidEnvironmentError:
        return None


def _repair(current: Environment, mounts: Mounts, *, added: list[AddedBeam],
            notes: list[str]) -> Environment | None:
    """Beams for holes the decomposition still sees after the forest.

    The decomposition counts two holes of a region that touch at a single point (a pinched chain
    of beams) as two; joining one of them to the wall leaves the other. Each such hole (an
    obstacle, or a loop of beams around no obstacle) gets its own shortest free beam to the wall
    or an obstacle outside that region, checked on the decomposition like the others.
    """
    d = decompose(current)
    if holes(d) == 0:
        return None
    changed = False
    for _ in range(holes(d) + len(current.obstacles) + 1):
        bad = [r for r in d.regions if not r.simply_connected]
        if not bad:
            break
        region = bad[0]
        inside = set(region.encloses)
        outside: list[str | LineString] = [
            "wall", *(o.id for o in current.obstacles if o.id not in inside)]
        targets: list[tuple[str, str | LineString]] = [(oid, oid) for oid in region.encloses]
        shapes = [o.shape for o in current.obstacles]
        for ring in region.polygon.interiors:
            hole = Polygon(ring)
            if not any(hole.contains(s.representative_point()) for s in shapes):
                targets.append(("a loop of beams", LineString(ring.coords)))
        progress = False
        # each target to each mount outside, shortest first: a beam the decomposition does not
        # take (it happens where beams cross near each other) gives way to the next
        options: list[tuple[float, int, str, str | LineString, tuple[Point2, Point2]]] = []
        for what, target in targets:
            for out in outside:
                seg = free_segment(mounts, [target], [out])
                if seg is not None:
                    options.append((math.dist(*seg), len(options), what, target, seg))
        options.sort()
        for _, _, what, target, seg in options[:12]:
            p, q = seg
            ring = mounts.ring_of(target)
            if ring.distance(Point(p)) > ring.distance(Point(q)):
                p, q = q, p
            name = fresh_names(current, 1)[0]
            tries = _variants(mounts, p, q)
            if isinstance(target, LineString):
                # a corner of a loop of beams is a crossing point: end on a beam, beside it
                off = nudged(ring, p, q, 0.25)
                tries = [(off, q), *tries] if mounts.is_free(off, q) else tries
            for vp, vq in tries:
                ray = (not current.bounded) and mounts.mount_at(vq) == "wall"
                beam = Beam(name, vp, vq, label=name, directed=True, ray=ray)
                tried = _try(current, beam)
                if tried is not None and holes(tried[1]) < holes(d):
                    on = mounts.mount_at(vq) or "wall"
                    to = "the wall" if on == "wall" else on
                    added.append(AddedBeam(beam, f"joins {what} (still enclosed by {region.id} "
                                                 f"in the decomposition) to {to}", (what, on)))
                    notes.append(f"beam {name} is extra: the decomposition still counted {what} "
                                 f"as enclosed by {region.id} after the spanning forest")
                    current, d, progress, changed = tried[0], tried[1], True, True
                    break
            if progress:
                break
        if not progress:
            break
    return current if changed else None


def _clean(segs: dict[tuple[int, int], tuple[Point2, Point2]], mounts: Mounts,
           nodes: list[Component], key: tuple[int, int]) -> set[tuple[int, int]]:
    """The keys whose segment is the unconstrained shortest one between the two components (not
    an alternative found because that one was blocked)."""
    from beamfilter.advise.geometry import nearest_pair

    i, j = key
    best = math.inf
    for ma in _mount_names(nodes[i]):
        for mb in _mount_names(nodes[j]):
            if ma != mb:
                p, q = nearest_pair(mounts.ring_of(ma), mounts.ring_of(mb))
                best = min(best, math.dist(p, q))
    return {key} if math.dist(*segs[key]) <= best * (1 + 1e-9) else set()


def _oriented(mounts: Mounts, seg: tuple[Point2, Point2],
              child: Component) -> tuple[Point2, Point2]:
    """The segment with ``p`` on the child component."""
    p, q = seg
    rings = [mounts.ring_of(m) for m in _mount_names(child)]
    if min(r.distance(Point(p)) for r in rings) > min(r.distance(Point(q)) for r in rings):
        p, q = q, p
    return p, q


def _variants(mounts: Mounts, p: Point2, q: Point2) -> list[tuple[Point2, Point2]]:
    """The segment as found, then with its ends nudged off vertices (see geometry.nudged)."""
    mp, mq = mounts.mount_at(p), mounts.mount_at(q)
    np_ = nudged(mounts.ring_of(mp), p, q) if mp else p
    nq = nudged(mounts.ring_of(mq), q, p) if mq else q
    out = [(p, q)]
    for cand in ((np_, q), (p, nq), (np_, nq)):
        if cand not in out and mounts.is_free(*cand):
            out.append(cand)
    return out


def _already_joined(env: Environment, a: Component, b: Component) -> bool:
    now = components(validate(env))
    def key(x: Component) -> str:
        return x.obstacles[0] if x.obstacles else x.beams[0]

    for c in now:
        if key(a) in c.obstacles + c.beams:
            return (b.wall and c.wall) or (not b.wall and key(b) in c.obstacles + c.beams)
    return False


def _still(d: Decomposition) -> str:
    bad = [f"{r.id} encloses {', '.join(r.encloses) or 'a loop of beams'}"
           for r in d.regions if not r.simply_connected]
    return "not sufficient: " + "; ".join(bad)
