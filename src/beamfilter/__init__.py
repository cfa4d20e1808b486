"""beamfilter: what binary detection beams say about where a body went.

Load an environment, cut it into regions, and ask the filters:

>>> import beamfilter as bf
>>> plan = bf.examples.plan("fig7")
>>> bf.RegionFilter(plan.graph).run(plan.word("a b a'")).final.ids
('r1', 'r3')

A :class:`Plan` loads an environment (``bf.Plan.load("my-plan.geojson")``) and computes its
decomposition, region graph and alphabet once; :mod:`beamfilter.examples` ships the paper's
figures as plans. docs/api.md lists every name below in one line each.

The names below are the public API. The filters, topology and bodies layers are imported on first
use, so ``import beamfilter`` stays light (no matplotlib, SAT solver or MQTT client).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from beamfilter import examples
from beamfilter.environment import Beam, Environment, Landmark, Obstacle, validate
from beamfilter.errors import (
    BeamfilterError,
    InconsistentWordError,
    InvalidEnvironmentError,
    LocationError,
    MethodError,
    ParseError,
    TooLargeError,
)
from beamfilter.geometry.decomposition import Decomposition, Region, decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.io.geojson import dump_environment, load_environment
from beamfilter.observation import Observation
from beamfilter.simulate import simulate
from beamfilter.words import Alphabet, format_word, parse_word

if TYPE_CHECKING:
    from beamfilter.filters.bodies import BodiesFilter
    from beamfilter.filters.questions import question_filter
    from beamfilter.filters.reduction import reduce_filter
    from beamfilter.filters.region_filter import RegionFilter
    from beamfilter.filters.sequences import PossibleSequences
    from beamfilter.plan import Plan
    from beamfilter.topology.freegroup import FreeWord
    from beamfilter.topology.homotopy import homotopy_classes, winding_vectors

_LAZY = {
    "BodiesFilter": "beamfilter.filters.bodies",
    "FreeWord": "beamfilter.topology.freegroup",
    "Plan": "beamfilter.plan",
    "PossibleSequences": "beamfilter.filters.sequences",
    "RegionFilter": "beamfilter.filters.region_filter",
    "homotopy_classes": "beamfilter.topology.homotopy",
    "question_filter": "beamfilter.filters.questions",
    "reduce_filter": "beamfilter.filters.reduction",
    "winding_vectors": "beamfilter.topology.homotopy",
}

__all__ = [
    "Alphabet",
    "Beam",
    "BeamfilterError",
    "BodiesFilter",
    "Decomposition",
    "Environment",
    "FreeWord",
    "InconsistentWordError",
    "InvalidEnvironmentError",
    "Landmark",
    "LocationError",
    "MethodError",
    "Observation",
    "Obstacle",
    "ParseError",
    "Plan",
    "PossibleSequences",
    "Region",
    "RegionFilter",
    "RegionGraph",
    "TooLargeError",
    "decompose",
    "dump_environment",
    "examples",
    "format_word",
    "homotopy_classes",
    "load_environment",
    "parse_word",
    "question_filter",
    "reduce_filter",
    "region_graph",
    "simulate",
    "validate",
    "winding_vectors",
]

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'beamfilter' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
