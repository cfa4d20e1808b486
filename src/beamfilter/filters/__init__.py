"""Filters over the region graph: where the body may be and which region sequences it may have
followed (SPEC §6); several bodies, questions and their reduction live in sibling modules."""

from beamfilter.filters.region_filter import (
    CodeRun,
    FilterError,
    FilterRun,
    RegionFilter,
    RegionSet,
    encode_word,
)
from beamfilter.filters.sequences import PossibleSequences, SequenceCounter

__all__ = [
    "CodeRun",
    "FilterError",
    "FilterRun",
    "PossibleSequences",
    "RegionFilter",
    "RegionSet",
    "SequenceCounter",
    "encode_word",
]
