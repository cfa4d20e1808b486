"""A decomposition against the exact truth, and the truth as the simulator's region source.

:func:`disagreements` lists every way a :class:`~beamfilter.geometry.decomposition.Decomposition`
differs from the :class:`~truth.arrangement.Arrangement` of the same plan: the decomposition
agrees with the truth iff locating each region's sample point in the truth gives a bijection
regions -> truth faces, under which every interval's right and left regions are the truth's faces
beside that beam piece, the intervals of each beam are the truth's pieces (same count, same ends),
and each region encloses the same obstacles (and is bounded) exactly when its face does.
Only the decomposition's *output* is read; its point location and geometry are never called.
"""

from __future__ import annotations

import math

import numpy as np

from beamfilter.geometry.decomposition import Decomposition
from truth.arrangement import Arrangement, Location, arrange
from truth.plan import IDENTITY, Transform, plan_from_environment

__all__ = ["TruthRegions", "disagreements", "face_of_regions", "truth_regions"]


def face_of_regions(d: Decomposition, truth: Arrangement,
                    transform: Transform = IDENTITY) -> tuple[list[int], list[str]]:
    """The truth face of each region's sample point (``-1`` where it is in none), and problems."""
    problems: list[str] = []
    faces: list[int] = []
    for r in d.regions:
        loc = truth.locate(transform.back(*r.sample))
        if loc.kind != "face":
            problems.append(f"{r.id}: sample point {r.sample} is {_where(loc)} in the truth")
        faces.append(loc.face)
    return faces, problems


def _where(loc: Location) -> str:
    return {"beam": f"on beam {loc.feature!r}", "edge": f"on the edge of {loc.feature!r}",
            "obstacle": f"inside obstacle {loc.feature!r}", "outside": "outside X"}[loc.kind]


def disagreements(d: Decomposition, truth: Arrangement,
                  transform: Transform = IDENTITY) -> list[str]:
    """Every difference between ``d`` and the truth (empty when they agree), as readable lines.

    ``transform`` maps the truth's plan to the plan ``d`` was computed from.
    """
    out: list[str] = []
    if len(d.regions) != truth.n_regions:
        out.append(f"{len(d.regions)} regions, the truth has {truth.n_regions}")
    faces, problems = face_of_regions(d, truth, transform)
    out += problems
    seen: dict[int, str] = {}
    for r, f in zip(d.regions, faces, strict=True):
        if f < 0:
            continue
        if f in seen:
            out.append(f"{seen[f]} and {r.id} lie in the same true region")
        seen.setdefault(f, r.id)
        face = truth.faces[f]
        if tuple(sorted(r.encloses)) != face.encloses:
            out.append(f"{r.id} encloses {sorted(r.encloses)}, the truth {list(face.encloses)}")
        if (r.hole_count > 0) != (face.holes > 0):
            out.append(f"{r.id} has {r.hole_count} holes, the truth {face.holes}")
        if r.bounded == face.unbounded:
            out.append(f"{r.id} bounded={r.bounded}, the truth says {not face.unbounded}")
    if out:
        return out
    region_of = {f: k for k, f in enumerate(faces)}
    tol = 1e-7 * truth.plan.diameter()
    for b in truth.plan.beams:
        pieces = truth.pieces.get(b.id, [])
        ivs = [iv for iv in d.intervals if iv.beam == b.id]
        if len(ivs) != len(pieces):
            nodes = [_f(p.start) for p in pieces] + [_f(pieces[-1].end)] if pieces else []
            out.append(f"beam {b.id!r}: {len(ivs)} intervals, the truth has {len(pieces)} "
                       f"pieces (nodes {nodes})")
            continue
        for iv, piece in zip(ivs, pieces, strict=True):
            ends = (transform.back(*iv.start), transform.back(*iv.end))
            # where the truth's far box stands in for infinity, the library's virtual wall may lie
            # elsewhere on the same ray
            gaps = [_dist(e, t) for e, t in ((ends[0], piece.start), (ends[1], piece.end))
                    if not truth.on_far_box(t)]
            if max(gaps, default=0.0) > tol:
                out.append(f"interval {iv.id} runs {iv.start} -> {iv.end}, the truth's piece "
                           f"{_f(piece.start)} -> {_f(piece.end)}")
                continue
            right, left = region_of[piece.right], region_of[piece.left]
            if (iv.right, iv.left) != (right, left):
                out.append(f"interval {iv.id}: right/left {d.regions[iv.right].id}/"
                           f"{d.regions[iv.left].id}, the truth {d.regions[right].id}/"
                           f"{d.regions[left].id}")
    return out


def _f(pt: tuple) -> tuple[float, float]:
    return (float(pt[0]), float(pt[1]))


def _dist(a: tuple, b: tuple) -> float:
    return math.hypot(float(a[0] - b[0]), float(a[1] - b[1]))


class TruthRegions:
    """The simulator's region source taken from the exact truth (regions numbered as ``d``'s).

    Raises ``AssertionError`` when ``d`` disagrees with the truth, so that a wrong decomposition
    can never supply the "true" region sequence it is then tested against.
    """

    def __init__(self, d: Decomposition, truth: Arrangement,
                 transform: Transform = IDENTITY) -> None:
        problems = disagreements(d, truth, transform)
        assert not problems, "the decomposition disagrees with the truth:\n" + "\n".join(problems)
        faces, _ = face_of_regions(d, truth, transform)
        self._region_of = {f: k for k, f in enumerate(faces)}
        self._truth = truth
        self._transform = transform
        self._beam_ids = [b.id for b in d.environment.beams]

    def region_at(self, x: float, y: float) -> int:
        loc = self._truth.locate(self._transform.back(x, y))
        assert loc.kind == "face", f"({x}, {y}) is {_where(loc)} in the truth"
        return self._region_of[loc.face]

    def sides(self, beams: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        right = np.empty(len(beams), dtype=np.int64)
        left = np.empty(len(beams), dtype=np.int64)
        for k, (b, (x, y)) in enumerate(zip(beams.tolist(), points.tolist(), strict=True)):
            bid = self._beam_ids[b]
            pt = self._transform.back(x, y)
            piece = min(self._truth.pieces[bid], key=lambda p: _seg_dist(pt, p.start, p.end))
            assert _seg_dist(pt, piece.start, piece.end) <= 1e-9 * self._truth.plan.diameter(), (
                f"crossing ({x}, {y}) is not on beam {bid!r} of the truth")
            right[k], left[k] = self._region_of[piece.right], self._region_of[piece.left]
        return right, left


def _seg_dist(pt: tuple, a: tuple, b: tuple) -> float:
    (x, y), (px, py), (qx, qy) = _f(pt), _f(a), _f(b)
    dx, dy = qx - px, qy - py
    t = min(1.0, max(0.0, ((x - px) * dx + (y - py) * dy) / (dx * dx + dy * dy)))
    return math.hypot(px + t * dx - x, py + t * dy - y)


def truth_regions(d: Decomposition) -> TruthRegions:
    """The exact truth of ``d``'s environment (as its author drew it), as a region source for
    :func:`beamfilter.simulate.simulate`; fails when ``d`` disagrees with it."""
    return TruthRegions(d, arrange(plan_from_environment(d.environment)))
