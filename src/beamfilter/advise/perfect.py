"""``goal perfect``: one directed beam per obstacle to the outer wall, disjoint, least total length.

Each obstacle gets a few candidate beams to the wall (its shortest free segment, and from its
vertices and points along its edges, the nearest wall point and the wall point straight out in
eight directions), the best :data:`CANDIDATES` by length after removing near-duplicates. A
branch-and-bound search then picks one candidate per obstacle, pairwise disjoint, of least total
length: exact *over the candidate set* (docs/advise.md says what that leaves out). The search
stops after :data:`MAX_NODES` nodes and then says the answer is the best found, not proved best.

Beams point away from their obstacle (``p`` on it, ``q`` on the wall), so a counterclockwise loop
around an obstacle crosses its beam positively. The plan is accepted only when
:func:`beamfilter.topology.beam_collections.perfect_problem` finds nothing wrong with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from beamfilter.advise.geometry import Mounts, is_vertex, nearest_pair, nudged, ring_points
from beamfilter.advise.plan import AddedBeam, Advice, fresh_names, with_beams
from beamfilter.environment import Beam, Environment, Point2, validate
from beamfilter.errors import GoalImpossibleError, InvalidEnvironmentError
from beamfilter.geometry.decomposition import decompose

__all__ = ["CANDIDATES", "MAX_NODES", "advise_perfect", "outer_candidates"]

#: Candidate beams kept per obstacle.
CANDIDATES = 8
#: Branch-and-bound nodes before the search settles for the best assignment found.
MAX_NODES = 200_000

Segment = tuple[Point2, Point2]
Progress = Callable[[int, int], None]


def outer_candidates(mounts: Mounts, obstacle: str, keep: int = CANDIDATES) -> list[Segment]:
    """Free segments from ``obstacle`` to the wall, shortest first, near-duplicates removed."""
    ring = mounts.ring_of(obstacle)
    wall = mounts.target_ring
    found: list[Segment] = [nearest_pair(ring, wall)]
    size = mounts.env.diameter
    far = 4 * size
    for pt in ring_points(ring, 4):
        near = wall.interpolate(wall.project(Point(pt)))
        found.append((pt, (near.x, near.y)))
        for k in range(8):
            theta = k * math.pi / 4
            ray = LineString([pt, (pt[0] + far * math.cos(theta), pt[1] + far * math.sin(theta))])
            hit = ray.intersection(wall)
            if hit.is_empty:
                continue
            ends = [(h.x, h.y) for h in shapely.get_parts(shapely.extract_unique_points(hit))]
            found.append((pt, min(ends, key=lambda e: math.dist(e, pt))))
    found.sort(key=lambda s: math.dist(*s))
    out: list[Segment] = []
    sep = 0.02 * size
    for p, q in found:
        if len(out) >= keep:
            break
        if any(math.dist(p, a) < sep and math.dist(q, b) < sep for a, b in out):
            continue
        if mounts.is_free(p, q):
            out.append((p, q))
    return out


def advise_perfect(env: Environment, *, keep: bool = False,
                   progress: Progress | None = None) -> Advice:
    """A perfect collection of least total length (over the candidates), or the goal met already.

    With ``keep`` the existing beams stay: the result is then sufficient, not perfect.

    Examples
    --------
    >>> import beamfilter as bf
    >>> advice = advise_perfect(bf.examples.plan("fig1").environment)
    >>> [round(a.length, 3) for a in advice.added], advice.achieved, advice.removed
    ([2.0, 2.0], 'perfect', ('a', 'b', 'c', 'd', 'e', 'f'))
    """
    from beamfilter.topology.beam_collections import perfect_problem

    env = validate(env)
    if perfect_problem(env) is None:
        return Advice("perfect", with_beams(env, ()), already_met=True, achieved="perfect")
    if not env.obstacles:
        removed = () if keep else tuple(b.id for b in env.beams)
        return Advice("perfect", with_beams(env, (), drop=removed), removed=removed,
                      achieved="perfect" if not keep else "sufficient",
                      notes=("no obstacles: the empty collection is perfect (one region, every "
                             "loop contractible)",))
    bare = validate(with_beams(env, (), drop=[b.id for b in env.beams]))
    mounts = Mounts(bare)
    cands: list[list[Segment]] = []
    for k, o in enumerate(bare.obstacles):
        cs = outer_candidates(mounts, o.id)
        if not cs:
            raise GoalImpossibleError(o.id, "no straight segment through free space joins it to "
                                            "the outer wall, so no perfect collection exists "
                                            "with straight beams")
        cands.append(cs)
        if progress is not None:
            progress(k + 1, len(bare.obstacles) + 1)
    names = fresh_names(env, len(bare.obstacles))
    notes: list[str] = []
    banned: set[tuple[int, int]] = set()
    nudged_ends = retried = False
    for _ in range(4):
        choice, proved = _search(cands, banned, mounts.tol * 50)
        if choice is None:
            raise GoalImpossibleError(None, "every choice of one candidate beam per obstacle has "
                                            "two beams crossing or touching; no perfect "
                                            "collection found among the candidates")
        beams = _beams(bare, mounts, cands, choice, names)
        failed = _check(env, beams, keep)
        if failed is None:
            break
        # the plan did not decompose as perfect: try the chosen ends off their vertices
        beams = _beams(bare, mounts, cands, choice, names, nudge=True)
        if _check(env, beams, keep) is None:
            notes.append("ends moved off obstacle vertices (by 2% of an edge): with the ends on "
                         "the vertices the plan did not decompose as a perfect collection")
            nudged_ends = True
            break
        banned |= {(k, c) for k, c in enumerate(choice)}
        retried = True
    else:
        raise GoalImpossibleError(None, "no candidate set decomposed as a perfect collection")
    if progress is not None:
        progress(len(bare.obstacles) + 1, len(bare.obstacles) + 1)
    added = tuple(AddedBeam(b, f"the outer beam of {o.id}: a counterclockwise loop around "
                               f"{o.id} crosses it positively", (o.id, "wall"))
                  for b, o in zip(beams, bare.obstacles, strict=True))
    removed = () if keep else tuple(b.id for b in env.beams)
    plan = with_beams(env, beams, drop=removed)
    if keep:
        d = decompose(validate(plan))
        achieved = ("sufficient (existing beams kept, so not perfect)" if d.sufficient
                    else "not sufficient")
    else:
        achieved = "perfect"
    if not proved:
        notes.append(f"the search stopped after {MAX_NODES} nodes: best found, not proved best")
    if retried:
        notes.append("the best candidates did not decompose as a perfect collection and were "
                     "set aside: best of the rest")
    exact = proved and not retried and not nudged_ends
    return Advice("perfect", plan, added, removed=removed, achieved=achieved, exact=exact,
                  notes=tuple(notes))


def _beams(bare: Environment, mounts: Mounts, cands: list[list[Segment]], choice: list[int],
           names: list[str], nudge: bool = False) -> tuple[Beam, ...]:
    out = []
    for k, (o, c) in enumerate(zip(bare.obstacles, choice, strict=True)):
        p, q = cands[k][c]
        if nudge:
            ring = mounts.ring_of(o.id)
            if is_vertex(ring, p):
                p = nudged(ring, p, q)
            if is_vertex(mounts.target_ring, q):
                q = nudged(mounts.target_ring, q, p)
        out.append(Beam(names[k], p, q, label=names[k], directed=True, ray=not bare.bounded))
    return tuple(out)


def _check(env: Environment, beams: tuple[Beam, ...], keep: bool) -> str | None:
    """Why the plan with ``beams`` is not what the goal needs (``None``: it is)."""
    from beamfilter.topology.beam_collections import perfect_problem

    drop = [] if keep else [b.id for b in env.beams]
    try:
        plan = validate(with_beams(env, beams, drop=drop))
    except InvalidEnvironmentError as exc:
        return str(exc)
    if keep:
        return None if decompose(plan).sufficient else "not sufficient"
    return perfect_problem(plan)


def _search(cands: list[list[Segment]], banned: set[tuple[int, int]],
            clearance: float) -> tuple[list[int] | None, bool]:
    """Branch and bound: one candidate per obstacle, pairwise disjoint, least total length.

    Returns the choice (candidate index per obstacle) and whether it is proved optimal.
    """
    n = len(cands)
    lengths = [np.array([math.dist(*s) for s in cs]) for cs in cands]
    flat = [(k, c) for k in range(n) for c in range(len(cands[k]))]
    lines = [LineString(cands[k][c]) for k, c in flat]
    index = {kc: i for i, kc in enumerate(flat)}
    tree = shapely.STRtree(lines)
    left, right = tree.query(lines, predicate="dwithin", distance=clearance)
    conflict: set[tuple[int, int]] = {(int(a), int(b)) for a, b in zip(left, right, strict=True)
                                      if flat[int(a)][0] != flat[int(b)][0]}
    order = sorted(range(n), key=lambda k: len(cands[k]))
    best_tail = np.zeros(n + 1)
    for pos in range(n - 1, -1, -1):
        best_tail[pos] = best_tail[pos + 1] + float(lengths[order[pos]].min())
    best: tuple[float, list[int]] | None = None
    chosen: list[int] = [0] * n
    nodes = 0
    complete = True

    def dfs(pos: int, total: float, picked: list[int]) -> None:
        nonlocal best, nodes, complete
        if nodes >= MAX_NODES:
            complete = False
            return
        nodes += 1
        if pos == n:
            if best is None or total < best[0]:
                best = (total, list(chosen))
            return
        k = order[pos]
        for c in np.argsort(lengths[k], kind="stable").tolist():
            if (k, c) in banned:
                continue
            bound = total + float(lengths[k][c]) + best_tail[pos + 1]
            if best is not None and bound >= best[0] - 1e-12:
                break
            me = index[(k, c)]
            if any((me, other) in conflict for other in picked):
                continue
            chosen[k] = c
            dfs(pos + 1, total + float(lengths[k][c]), [*picked, me])

    dfs(0, 0.0, [])
    if best is None:
        return None, complete
    return best[1], complete
