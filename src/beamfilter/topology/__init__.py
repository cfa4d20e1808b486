"""Topology of loop paths: homotopy classes, winding numbers and the Magnus expansion
(docs/homotopy-basis.md and docs/homotopy.md).

The names below are the layer's user-facing API, re-exported from its modules:

- :mod:`~beamfilter.topology.freegroup` reduced words; :mod:`~beamfilter.topology.frozen`
  immutable dicts for the values inside results;
- :mod:`~beamfilter.topology.basis` the docs/homotopy-basis.md basis and the ground truth read
  off the imaginary rays;
- :mod:`~beamfilter.topology.homotopy` the front door: classes and winding numbers of a sensor
  word by the paper's three methods, returning the values of :mod:`~beamfilter.topology.results`;
- :mod:`~beamfilter.topology.beam_collections`, :mod:`~beamfilter.topology.beam_basis` and
  :mod:`~beamfilter.topology.beam_winding` the perfect and sufficient DDD methods: which
  collections, the forest and its classes, constant-time winding counters;
- :mod:`~beamfilter.topology.general` the general method: the layered walk graph of
  :mod:`~beamfilter.topology.walks`, its classes as a :mod:`~beamfilter.topology.homotopy_set`
  (an automaton over the DAG of :mod:`~beamfilter.topology.word_dag`), winding vectors and
  invariants by :mod:`~beamfilter.topology.winding`;
- :mod:`~beamfilter.topology.magnus` higher-order invariants of one word;
- :mod:`~beamfilter.topology.loops` a loop of a given class, for pictures.

Its errors are in :mod:`beamfilter.errors` (docs/errors.md).

The layer owns everything about loops and their classes in the free group of the obstacles. It
reads the region graph, its sample paths and the region filter below it (and the simulator's
polyline crossings, ground truth computed from the geometry alone), never io, the plan or
anything above (CONTRIBUTING.md).

Examples
--------
>>> from beamfilter.topology import FreeWord, homotopy_classes, order2_invariants
>>> order2_invariants(FreeWord.parse("o1 o2 o1^-1 o2^-1"), ["o1", "o2"])
{('o1', 'o2'): 1}
>>> import beamfilter as bf
>>> g = bf.examples.plan("perfect").graph
>>> [str(w) for w in homotopy_classes(g, "a b a' b'", (0.5, 0.5)).classes]
['o1 o2 o1^-1 o2^-1']
"""

from beamfilter.errors import HomotopySetError, MethodError, NoLoopError, NotALoopError
from beamfilter.topology.basis import (
    HomotopyBasis,
    RayCrossing,
    crossing_word,
    ray_crossings,
    true_class,
    winding_around,
    winding_by_angles,
)
from beamfilter.topology.beam_basis import Forest, beam_loop_words, sufficient_forest
from beamfilter.topology.beam_collections import is_perfect, is_sufficient_ddd
from beamfilter.topology.beam_winding import WindingCounter, winding_counters
from beamfilter.topology.freegroup import FreeWord, Letter, abelianize, substitute
from beamfilter.topology.general import closing_path, edge_words, general_classes
from beamfilter.topology.homotopy import (
    METHODS,
    choose_method,
    homotopy_classes,
    homotopy_classes_by_regions,
    invariants,
    winding_vectors,
)
from beamfilter.topology.homotopy_set import HomotopySet
from beamfilter.topology.loops import class_loop
from beamfilter.topology.magnus import magnus_coefficients, order2_invariants, winding_numbers
from beamfilter.topology.results import HomotopyResult, WindingResult

__all__ = [
    "METHODS",
    "Forest",
    "FreeWord",
    "HomotopyBasis",
    "HomotopyResult",
    "HomotopySet",
    "HomotopySetError",
    "Letter",
    "MethodError",
    "NoLoopError",
    "NotALoopError",
    "RayCrossing",
    "WindingCounter",
    "WindingResult",
    "abelianize",
    "beam_loop_words",
    "choose_method",
    "class_loop",
    "closing_path",
    "crossing_word",
    "edge_words",
    "general_classes",
    "homotopy_classes",
    "homotopy_classes_by_regions",
    "invariants",
    "is_perfect",
    "is_sufficient_ddd",
    "magnus_coefficients",
    "order2_invariants",
    "ray_crossings",
    "substitute",
    "sufficient_forest",
    "true_class",
    "winding_around",
    "winding_by_angles",
    "winding_counters",
    "winding_numbers",
    "winding_vectors",
]
