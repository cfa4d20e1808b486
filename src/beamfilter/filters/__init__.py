"""Filters over the region graph (docs/filters.md and docs/bodies.md): where the bodies may be, and
what that tells.

The layer owns the information states and the machines that update them. The names below are
its user-facing API, re-exported from its modules: :mod:`~beamfilter.filters.region_filter` (one
body: the possible regions after each observation, over the :mod:`~beamfilter.filters.region_set`
bitmasks and the per-graph :mod:`~beamfilter.filters.tables`),
:mod:`~beamfilter.filters.sequences` (the possible region sequences ``H``: membership,
enumeration, sampling, smoothing) with :mod:`~beamfilter.filters.counting` (exact counts, and the
incremental counter), :mod:`~beamfilter.filters.paired` (paired beams acting as one directed
beam), :mod:`~beamfilter.filters.bodies` and :mod:`~beamfilter.filters.bodies_state` (several
bodies, labelled or not), :mod:`~beamfilter.filters.questions` and
:mod:`~beamfilter.filters.automaton` (the filter of a question, a partial Moore machine),
:mod:`~beamfilter.filters.reduction` (its smallest equivalent), and
:mod:`~beamfilter.filters.export` with :mod:`~beamfilter.filters.mealy` (Verilog, and Mealy
machines as KISS2 files describe them, for hardware). It imports the graph and geometry below it,
never the topology, io or anything above. The SAT solver is imported only when an exact
reduction runs.

Examples
--------
>>> from beamfilter.filters import BodiesFilter, question_filter, reduce_filter
>>> import beamfilter as bf
>>> bodies = BodiesFilter(bf.examples.plan("fig11").graph, 2)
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
from beamfilter.filters.bodies import BodiesFilter, BodiesTracker
from beamfilter.filters.bodies_state import ANY, TOGETHER, BodiesRun, BodiesState
from beamfilter.filters.counting import SequenceCounter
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
from beamfilter.filters.region_filter import CodeRun, FilterRun, RegionFilter
from beamfilter.filters.region_set import RegionSet
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.filters.tables import encode_word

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
