"""Where to put the beams: a placement advisor (docs/advise.md).

:func:`advise` takes a plan and a goal and returns an :class:`Advice`: the beams to add (each
with its length and why), the plan that results, and what its decomposition confirms.

- ``"sufficient"``: the fewest beams, of least total length, that make every region simply
  connected (:mod:`~beamfilter.advise.sufficient`);
- ``"perfect"``: one directed beam per obstacle to the wall, pairwise disjoint, least total length
  (:mod:`~beamfilter.advise.perfect`);
- ``"ddd"``: own labels for beams that share one, a pair beside each undirected beam
  (:mod:`~beamfilter.advise.ddd`);
- ``"tight"``: the ``budget`` beams that most cut the ambiguity of simulated walks
  (:mod:`~beamfilter.advise.tight`).

The package sits above the geometry, graph, filters and topology layers and below the CLI.

Examples
--------
>>> import beamfilter as bf
>>> advice = advise(bf.examples.plan("insufficient"), "sufficient")
>>> [(a.beam.id, a.joins, round(a.length, 2)) for a in advice.added]
[('n1', ('o2', 'wall'), 2.0)]
>>> advice.achieved
'sufficient'
"""

from __future__ import annotations

from collections.abc import Callable

from beamfilter.advise.plan import AddedBeam, Advice
from beamfilter.environment import Environment
from beamfilter.errors import AdviseError, GoalImpossibleError
from beamfilter.plan import Plan

__all__ = ["GOALS", "AddedBeam", "Advice", "AdviseError", "GoalImpossibleError", "advise"]

GOALS = ("sufficient", "perfect", "ddd", "tight")


def advise(plan: Plan | Environment, goal: str, *, budget: int | None = None, keep: bool = False,
           walks: int = 20, steps: int = 30, seed: int = 0, candidates: int | None = 200,
           progress: Callable[[int, int], None] | None = None) -> Advice:
    """Advice for ``goal`` on ``plan``.

    Parameters
    ----------
    plan
        The plan (a :class:`~beamfilter.plan.Plan`, or an environment).
    goal
        One of :data:`GOALS`.
    budget
        ``tight`` only: how many beams to add (required).
    keep
        ``perfect`` only: keep the existing beams (the result is then sufficient, not perfect).
    walks, steps, seed
        ``tight`` only: the simulated walks ambiguity is measured on.
    candidates
        ``tight`` only: at most this many candidate segments (``None``: all).
    progress
        Called as ``progress(done, total)`` during long runs.

    Raises
    ------
    GoalImpossibleError
        When the goal cannot be met (naming the obstacle in the way when there is one).
    AdviseError
        For an unknown goal, or ``tight`` without a budget.
    """
    env = plan.environment if isinstance(plan, Plan) else plan
    if goal == "sufficient":
        from beamfilter.advise.sufficient import advise_sufficient

        return advise_sufficient(env, progress=progress)
    if goal == "perfect":
        from beamfilter.advise.perfect import advise_perfect

        return advise_perfect(env, keep=keep, progress=progress)
    if goal == "ddd":
        from beamfilter.advise.ddd import advise_ddd

        return advise_ddd(env)
    if goal == "tight":
        if budget is None:
            raise AdviseError("goal 'tight' needs one (how many beams to add)", where="budget")
        from beamfilter.advise.tight import advise_tight

        return advise_tight(env, budget, n_walks=walks, steps=steps, seed=seed,
                            limit=candidates, progress=progress)
    raise AdviseError(f"{goal!r} is not one of {', '.join(GOALS)}", where="goal")
