"""Filters over the region graph (docs/filters.md and docs/bodies.md): where the bodies may be, and
what that tells.

The names below are the layer's user-facing API, re-exported from its modules:
:mod:`~beamfilter.filters.region_filter` (one body: the possible regions after each
observation), :mod:`~beamfilter.filters.sequences` (the possible region sequences ``H``: count,
membership, enumeration, sampling, smoothing), :mod:`~beamfilter.filters.paired` (paired beams
acting as one directed beam), :mod:`~beamfilter.filters.bodies` (several bodies, labelled or not),
:mod:`~beamfilter.filters.questions` and :mod:`~beamfilter.filters.automaton` (the filter of a
question, a partial Moore machine), :mod:`~beamfilter.filters.reduction` (its smallest
equivalent) and :mod:`~beamfilter.filters.export` (Verilog for hardware). The SAT solver is
imported only when an exact reduction runs.

Examples
--------
>>> from beamfilter.filters import BodiesFilter, question_filter, reduce_filter
>>> from beamfilter.geometry.decomposition import decompose
>>> from beamfilter.graph.region_graph import region_graph
>>> from beamfilter.simulate_bodies import ring_environment
>>> bodies = BodiesFilter(region_graph(decompose(ring_environment(3))), 2)
>>> reduce_filter(question_filter(bodies, "r1,r1", "together")).filter.n_states  # Fig. 11
4
"""

from beamfilter.errors import (
    BodiesSpecError,
    FilterError,
    InvalidFilterError,
    PairingError,
    QuestionError,
    ReductionError,
    TooLargeError,
    VerilogExportError,
)
from beamfilter.filters.automaton import IMPOSSIBLE, QuestionFilter
from beamfilter.filters.bodies import (
    ANY,
    TOGETHER,
    BodiesFilter,
    BodiesRun,
    BodiesState,
    BodiesTracker,
)
from beamfilter.filters.export import to_verilog
from beamfilter.filters.paired import (
    BeamPair,
    PairedWord,
    beam_pairs,
    pair_word,
    paired_environment,
)
from beamfilter.filters.questions import (
    BUILTIN_QUESTIONS,
    Question,
    answer,
    parse_question,
    question_filter,
)
from beamfilter.filters.reduction import (
    HopcroftResult,
    Reduction,
    hopcroft_minimize,
    reduce_filter,
    verify_reduction,
)
from beamfilter.filters.region_filter import (
    CodeRun,
    FilterRun,
    RegionFilter,
    RegionSet,
    encode_word,
)
from beamfilter.filters.sequences import PossibleSequences, SequenceCounter

__all__ = [
    "ANY",
    "BUILTIN_QUESTIONS",
    "IMPOSSIBLE",
    "TOGETHER",
    "BeamPair",
    "BodiesFilter",
    "BodiesRun",
    "BodiesSpecError",
    "BodiesState",
    "BodiesTracker",
    "CodeRun",
    "FilterError",
    "FilterRun",
    "HopcroftResult",
    "InvalidFilterError",
    "PairedWord",
    "PairingError",
    "PossibleSequences",
    "Question",
    "QuestionError",
    "QuestionFilter",
    "Reduction",
    "ReductionError",
    "RegionFilter",
    "RegionSet",
    "SequenceCounter",
    "TooLargeError",
    "VerilogExportError",
    "answer",
    "beam_pairs",
    "encode_word",
    "hopcroft_minimize",
    "pair_word",
    "paired_environment",
    "parse_question",
    "question_filter",
    "reduce_filter",
    "to_verilog",
    "verify_reduction",
]
