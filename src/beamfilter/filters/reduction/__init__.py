"""Reduction of question filters and of incompletely specified Mealy machines.

A question filter is a partial Moore machine: an observation impossible in a state has no
transition. A reduction gives the same output on every word the original accepts and may do
anything on the others; the smallest one is the minimum of an incompletely specified machine
(NP-hard). The package is in rooms of one purpose:

- :mod:`~beamfilter.filters.reduction.hopcroft`: :func:`hopcroft_minimize`, the classic
  baseline, with impossible observations going to a dead state
  (:data:`~beamfilter.filters.automaton.IMPOSSIBLE`);
- :mod:`~beamfilter.filters.reduction.compatibility`: which states are compatible
  (:func:`incompatibility_matrix`), and a large clique of pairwise incompatible ones (the lower
  bound);
- :mod:`~beamfilter.filters.reduction.cover`: closed covers, the classes a reduced machine is
  made of (they may overlap: incompletely specified machines can need that);
- :mod:`~beamfilter.filters.reduction.greedy`: merging compatible classes greedily, closing every
  merge under successors (fast, not always minimal);
- :mod:`~beamfilter.filters.reduction.sat`: the exact search, a SAT solver asked for a closed
  cover by ``k`` classes (MeMin's encoding, one incremental solver for every ``k``);
- :mod:`~beamfilter.filters.reduction.strong`: its second phase for the sizes the first cannot
  settle quickly (a fresh solver per size, symmetry breaking, automorphisms, stand-in states);
- :mod:`~beamfilter.filters.reduction.solving`: what both phases need of python-sat;
- :mod:`~beamfilter.filters.reduction.verify`: :func:`verify_reduction`, the independent check
  every result passes;
- :mod:`~beamfilter.filters.reduction.questions`: :func:`reduce_filter` for question filters;
- :mod:`~beamfilter.filters.reduction.mealy`: :func:`reduce_mealy` for Mealy machines (what KISS2
  files hold).

See docs/bodies.md, "Reduction".
"""

from beamfilter.errors import ReductionError
from beamfilter.filters.automaton import IMPOSSIBLE
from beamfilter.filters.reduction.compatibility import incompatibility_matrix
from beamfilter.filters.reduction.hopcroft import HopcroftResult, hopcroft_minimize
from beamfilter.filters.reduction.mealy import MealyReduction, reduce_mealy, verify_mealy
from beamfilter.filters.reduction.questions import (
    AUTO_EXACT_MAX_STATES,
    DEFAULT_TIME_LIMIT,
    Reduction,
    reduce_filter,
)
from beamfilter.filters.reduction.sat import MAX_CLAUSES
from beamfilter.filters.reduction.verify import verify_reduction

__all__ = [
    "AUTO_EXACT_MAX_STATES",
    "DEFAULT_TIME_LIMIT",
    "IMPOSSIBLE",
    "MAX_CLAUSES",
    "HopcroftResult",
    "MealyReduction",
    "Reduction",
    "ReductionError",
    "hopcroft_minimize",
    "incompatibility_matrix",
    "reduce_filter",
    "reduce_mealy",
    "verify_mealy",
    "verify_reduction",
]
