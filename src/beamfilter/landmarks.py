"""Virtual beams from landmarks (docs/filters.md, paper Sec. 3 and Figs. 6, 9, 10).

A robot with an omnidirectional camera among point landmarks notices *visual events* that act as
beam crossings. Two families of generators turn the landmarks of an environment into beams:

**Pair rays** — for every ordered pair ``(i, j)`` of landmarks, the ray from ``j`` away from ``i``:
a robot on it sees ``j`` exactly in front of ``i``. Three labelling options (``mode``):

- ``"pairs"``: the camera only reports *that* ``i`` and ``j`` lined up. Both rays of the line
  through ``i`` and ``j`` carry the same undirected label ``ij`` (landmark ids in sorted order), so
  each label is reported by exactly two beams (paper Fig. 10).
- ``"front-behind"``: it also tells which one was in front: the ray from ``j`` away from ``i`` is
  labelled ``ji`` (front landmark first); all rays are distinguishable, undirected.
- ``"left-right"``: it also tells which way they passed each other: labels as in
  ``"front-behind"`` and every ray directed (paper Fig. 9). The ray from ``j`` away from ``i`` runs
  ``p = j → q`` (away from ``i``); its positive crossing (right side to left side,
  docs/environments.md) is the one during which, seen from the robot, the front landmark ``j`` moves
  from the right of ``i`` to its left.

Labels join the two landmark ids directly when every landmark id is one character (so words can
use the compact form), and with ``-`` otherwise.

**South rays** (``mode="south"``): the robot notices when a landmark is due south of it, i.e. when
it crosses the vertical ray going up (north) from the landmark. The ray of landmark ``l`` is
labelled ``l``; directed by default with the convention of docs/homotopy-basis.md (a westward
crossing, in the ``-x`` direction, is positive), or undirected.

Rays are cut where they first meet an obstacle or the wall (the landmark is hidden beyond).
Collinear landmark triples (pair rays) or two landmarks with the same ``x`` (south rays) would
make beams overlap and are rejected with a clear error.

:func:`simulate_robot` moves a robot among the landmarks and reports the visual events computed
from the landmark geometry alone (collinearity and bearings), independently of the decomposition
and of ``G`` — so that "the word the camera sees" and "the word the beams report" can be checked
against each other.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Final, Literal

from beamfilter.environment import Beam, Environment, Landmark, Point2, validate
from beamfilter.errors import InvalidEnvironmentError
from beamfilter.observation import Observation, Word

__all__ = [
    "MODES",
    "Mode",
    "RobotRun",
    "VisualEvent",
    "landmark_environment",
    "landmark_word",
    "pair_rays",
    "simulate_robot",
    "south_rays",
]

Mode = Literal["pairs", "front-behind", "left-right", "south"]
#: The generators' modes, as the CLI spells them.
MODES: Final = ("pairs", "front-behind", "left-right", "south")
_COLLINEAR: Final = 1e-9


def _landmarks(env: Environment) -> tuple[Landmark, ...]:
    if not env.landmarks:
        raise InvalidEnvironmentError(None, "the environment has no landmarks")
    for lm in env.landmarks:
        if not lm.id or any(c.isspace() for c in lm.id) or "'" in lm.id or "," in lm.id:
            raise InvalidEnvironmentError(
                lm.id, "a landmark id used in beam labels must be non-empty without spaces, "
                       "commas or quotes")
    return env.landmarks


def _sep(landmarks: Sequence[Landmark]) -> str:
    return "" if all(len(lm.id) == 1 for lm in landmarks) else "-"


def _check_not_collinear(landmarks: Sequence[Landmark], scale: float) -> None:
    for a, b, c in itertools.combinations(landmarks, 3):
        (ax, ay), (bx, by), (cx, cy) = a.point, b.point, c.point
        area = abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))
        if area <= _COLLINEAR * scale * scale:
            raise InvalidEnvironmentError(
                c.id, f"landmarks {a.id!r}, {b.id!r} and {c.id!r} are collinear: their pair "
                      "rays would overlap")
    for a, b in itertools.combinations(landmarks, 2):
        if math.dist(a.point, b.point) <= _COLLINEAR * scale:
            raise InvalidEnvironmentError(b.id, f"landmark coincides with {a.id!r}")


def _with_beams(env: Environment, beams: list[Beam]) -> Environment:
    base = replace(env, beams=tuple(env.beams) + tuple(beams), resolved=False)
    return validate(base)


def pair_rays(env: Environment, mode: Literal["pairs", "front-behind", "left-right"] = "pairs"
              ) -> Environment:
    """``env`` plus the ``n(n-1)`` pair rays of its landmarks, labelled as ``mode`` says.

    Examples
    --------
    >>> from beamfilter.environment import Environment, Landmark
    >>> pts = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)), landmarks=(
    ...     Landmark("a", (3, 3)), Landmark("b", (7, 4)), Landmark("c", (5, 7))))
    >>> env = pair_rays(pts, "pairs")
    >>> sorted({b.label for b in env.beams}), len(env.beams)
    (['ab', 'ac', 'bc'], 6)
    >>> lr = pair_rays(pts, "left-right")
    >>> [(b.id, b.label, b.directed) for b in lr.beams][:2]
    [('b>a', 'ba', True), ('c>a', 'ca', True)]
    """
    if mode not in ("pairs", "front-behind", "left-right"):
        raise InvalidEnvironmentError(
            None, f"unknown pair-ray mode {mode!r} (known: pairs, front-behind, left-right)")
    landmarks = _landmarks(env)
    _check_not_collinear(landmarks, env.diameter)
    sep = _sep(landmarks)
    beams: list[Beam] = []
    for behind, front in itertools.permutations(landmarks, 2):
        # the ray from `front` away from `behind`: the robot sees `front` in front of `behind`
        (bx, by), (fx, fy) = behind.point, front.point
        length = math.dist(behind.point, front.point)
        step = 1e-3 * length
        q = (fx + (fx - bx) / length * step, fy + (fy - by) / length * step)
        if mode == "pairs":
            label = sep.join(sorted((behind.id, front.id)))
        else:
            label = f"{front.id}{sep}{behind.id}"
        beams.append(Beam(f"{front.id}>{behind.id}", front.point, q, label=label,
                          directed=mode == "left-right", ray=True))
    return _with_beams(env, beams)


def south_rays(env: Environment, *, directed: bool = True) -> Environment:
    """``env`` plus one vertical ray going north from each landmark, labelled by its id.

    Examples
    --------
    >>> from beamfilter.environment import Environment, Landmark
    >>> pts = Environment(landmarks=(Landmark("a", (0, 0)), Landmark("b", (2, 1))))
    >>> [(b.id, b.label, b.directed, b.p) for b in south_rays(pts).beams]
    [('a^', 'a', True, (0.0, 0.0)), ('b^', 'b', True, (2.0, 1.0))]
    """
    landmarks = _landmarks(env)
    for a, b in itertools.combinations(landmarks, 2):
        if abs(a.point[0] - b.point[0]) <= _COLLINEAR * env.diameter:
            raise InvalidEnvironmentError(
                b.id, f"landmarks {a.id!r} and {b.id!r} have the same x: their south rays "
                      "would overlap")
    beams = [Beam(f"{lm.id}^", (float(lm.point[0]), float(lm.point[1])),
                  (float(lm.point[0]), float(lm.point[1]) + 1e-3 * env.diameter),
                  label=lm.id, directed=directed, ray=True)
             for lm in landmarks]
    return _with_beams(env, beams)


def landmark_environment(env: Environment, mode: Mode = "pairs", *,
                         directed: bool = True) -> Environment:
    """Dispatch to :func:`pair_rays` or :func:`south_rays` (``directed`` is for ``"south"``)."""
    if mode == "south":
        return south_rays(env, directed=directed)
    if mode in ("pairs", "front-behind", "left-right"):
        return pair_rays(env, mode)
    raise InvalidEnvironmentError(None,
                                  f"unknown landmark mode {mode!r} (known: {', '.join(MODES)})")


# --------------------------------------------------------------------------------------------
# The robot


@dataclass(frozen=True, slots=True)
class VisualEvent:
    """One visual event: ``front`` lined up in front of ``behind`` (pair rays; for south rays
    ``behind`` is ``None``), at ``point``; ``direction`` is +1 for the positive way."""

    point: Point2
    front: str
    behind: str | None
    direction: int
    observation: Observation


@dataclass(frozen=True)
class RobotRun:
    """A simulated robot: its path, the visual events and their word, the true regions."""

    path: tuple[Point2, ...]
    events: tuple[VisualEvent, ...]
    word: Word
    regions: tuple[str, ...]


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def landmark_word(env: Environment, path: Sequence[Point2], mode: Mode = "pairs",
                  *, directed: bool = True) -> tuple[VisualEvent, ...]:
    """The visual events along a polyline, from the landmark geometry alone.

    ``env`` is the environment :func:`landmark_environment` made (its beams give only where each
    ray is cut by an obstacle or the wall); the events come from collinearity of the robot with
    landmark pairs (or with a landmark and due south), not from the decomposition.
    """
    landmarks = env.landmarks
    sep = _sep(landmarks)
    reach: dict[str, float] = {}
    for beam in env.beams:
        reach[beam.id] = math.dist(beam.p, beam.q)
    events: list[tuple[int, float, VisualEvent]] = []
    for k, (a, b) in enumerate(itertools.pairwise(path)):
        dx, dy = b[0] - a[0], b[1] - a[1]
        if mode == "south":
            for lm in landmarks:
                lx, ly = lm.point
                f0, f1 = a[0] - lx, b[0] - lx
                if (f0 > 0) == (f1 > 0) or f0 == f1:
                    continue
                t = f0 / (f0 - f1)
                x, y = a[0] + t * dx, a[1] + t * dy
                if not 0 < y - ly < reach.get(f"{lm.id}^", math.inf):
                    continue
                westward = dx < 0
                obs = Observation(lm.id, negative=directed and not westward)
                events.append((k, t, VisualEvent((x, y), lm.id, None, 1 if westward else -1,
                                                 obs)))
            continue
        for behind, front in itertools.permutations(landmarks, 2):
            (ix, iy), (jx, jy) = behind.point, front.point
            ux, uy = jx - ix, jy - iy
            # which side of the line i → j the robot is on: linear along the segment
            f0 = _cross(ux, uy, a[0] - jx, a[1] - jy)
            f1 = _cross(ux, uy, b[0] - jx, b[1] - jy)
            if (f0 > 0) == (f1 > 0) or f0 == f1:
                continue
            t = f0 / (f0 - f1)
            x, y = a[0] + t * dx, a[1] + t * dy
            along = ((x - jx) * ux + (y - jy) * uy) / math.hypot(ux, uy)
            if not 0 < along < reach.get(f"{front.id}>{behind.id}", math.inf):
                continue  # on the segment between them, on the other ray, or hidden
            positive = f0 < 0  # from the right of the ray j → (away from i) to its left
            if mode == "pairs":
                obs = Observation(sep.join(sorted((behind.id, front.id))))
            elif mode == "front-behind":
                obs = Observation(f"{front.id}{sep}{behind.id}")
            else:
                obs = Observation(f"{front.id}{sep}{behind.id}", negative=not positive)
            events.append((k, t, VisualEvent((x, y), front.id, behind.id,
                                             1 if positive else -1, obs)))
    events.sort(key=lambda e: (e[0], e[1]))
    return tuple(e[2] for e in events)


def simulate_robot(env: Environment, mode: Mode = "pairs", steps: int = 12, *,
                   seed: int | None = None, start: Point2 | None = None,
                   directed: bool = True) -> RobotRun:
    """Move a robot along a random polyline among the landmarks of a generated environment.

    Parameters
    ----------
    env
        An environment made by :func:`landmark_environment` with the same ``mode``.
    mode, directed
        How the camera reports events (as for :func:`landmark_environment`).
    steps, seed, start
        As for :func:`beamfilter.simulate.simulate`, which draws the polyline (it keeps the path
        away from the points where rays meet, which are exactly the landmarks and the crossings).

    Examples
    --------
    >>> from beamfilter.environment import Environment, Landmark
    >>> pts = Environment(boundary=((0, 0), (10, 0), (10, 10), (0, 10)), landmarks=(
    ...     Landmark("a", (3, 3)), Landmark("b", (7, 4)), Landmark("c", (5, 7))))
    >>> env = landmark_environment(pts, "left-right")
    >>> run = simulate_robot(env, "left-right", steps=8, seed=2)
    >>> len(run.regions) == len(run.word) + 1
    True
    """
    from beamfilter.geometry.decomposition import decompose
    from beamfilter.simulate import simulate

    d = decompose(env)
    sim = simulate(d, steps, seed=seed, start=start)
    events = landmark_word(d.environment, sim.path, mode, directed=directed)
    return RobotRun(sim.path, events, tuple(e.observation for e in events), sim.regions)
