"""beamfilter: what binary detection beams say about where a body went.

Load an environment, cut it into regions, and ask the filters::

    >>> import beamfilter as bf
    >>> env = bf.load_environment("examples/fig7.geojson")  # doctest: +SKIP
    >>> g = bf.region_graph(bf.decompose(env))               # doctest: +SKIP

Heavy parts (plotting, live sources, reduction) are imported only when used.
"""

from beamfilter.environment import Beam, Environment, Landmark, Obstacle, validate
from beamfilter.errors import (
    BeamfilterError,
    InconsistentWordError,
    InvalidEnvironmentError,
    LocationError,
    ParseError,
)
from beamfilter.geometry.decomposition import Decomposition, Interval, Region, decompose
from beamfilter.graph.region_graph import Edge, RegionGraph, region_graph
from beamfilter.io.geojson import dump_environment, load_environment
from beamfilter.io.words import Alphabet, format_word, parse_word
from beamfilter.observation import Observation, Word
from beamfilter.simulate import SimulatedPath, simulate

__all__ = [
    "Alphabet",
    "Beam",
    "BeamfilterError",
    "Decomposition",
    "Edge",
    "Environment",
    "InconsistentWordError",
    "Interval",
    "InvalidEnvironmentError",
    "Landmark",
    "LocationError",
    "Observation",
    "Obstacle",
    "ParseError",
    "Region",
    "RegionGraph",
    "SimulatedPath",
    "Word",
    "decompose",
    "dump_environment",
    "format_word",
    "load_environment",
    "parse_word",
    "region_graph",
    "simulate",
    "validate",
]

__version__ = "0.1.0"
