"""The plan: one environment with everything every command computes from it, computed once.

A :class:`Plan` is where every command, the watcher, the report, the demo and the tests start:

>>> import beamfilter as bf
>>> plan = bf.examples.plan("fig7")
>>> plan.query("a b a'").filter().final.ids
('r1', 'r3')

It holds the validated :attr:`~Plan.environment` and caches, on first use, the
:attr:`~Plan.decomposition`, the region graph :attr:`~Plan.graph` every answer is given in, the
:attr:`~Plan.alphabet` words are written in, the declared beam :attr:`~Plan.pairs` and the
:attr:`~Plan.paired_environment`.

**Paired beams** (docs/environments.md, "Paired beams"): a plan whose environment declares pairs
answers in the regions of its *paired environment*, where each pair is one directed beam. So
:attr:`~Plan.decomposition` and :attr:`~Plan.graph` are those of the paired environment (computed
once), while words and logs are written as the beams report them, over :attr:`~Plan.alphabet`
(both members' labels), and :meth:`~Plan.word` pairs them. The decomposition with the two members
as separate beams, which the simulator and the emulator need to produce what the beams report, is
:attr:`~Plan.beams_decomposition`. A plan without pairs has one decomposition for both.

The layer sits above ``io`` (it reads files) and below ``live`` and ``cli``, which take a plan.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from beamfilter.environment import Environment, Point2, validate
from beamfilter.errors import InvalidEnvironmentError, PlanError
from beamfilter.filters.paired import (
    BeamPair,
    PairedWord,
    beam_pairs,
    pair_word,
    paired_environment,
)
from beamfilter.geometry.decomposition import Decomposition, decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.io.geojson import load_environment
from beamfilter.io.logs import FORMATS, events_to_word, read_events
from beamfilter.observation import Observation, Word
from beamfilter.words import Alphabet, parse_word

if TYPE_CHECKING:
    from beamfilter.filters.region_filter import FilterRun
    from beamfilter.filters.sequences import PossibleSequences
    from beamfilter.simulate import SimulatedPath

__all__ = ["Plan", "Query"]


@dataclass(frozen=True, eq=False)
class Plan:
    """An environment and everything computed from it, each computed once (see the module
    docstring).

    Parameters
    ----------
    environment
        The environment; it is validated on construction.
    name
        Where it came from, for titles and messages: a file path, ``"-"`` for standard input,
        or ``""`` (an environment built in code).

    Examples
    --------
    >>> import beamfilter as bf
    >>> plan = bf.examples.plan("fig3b")
    >>> len(plan.decomposition.regions), plan.graph.decomposition is plan.decomposition
    (8, True)
    >>> [str(o) for o in plan.word("a b c b")]
    ['a', 'b', 'c', 'b']

    A plan with paired beams answers in the regions of its paired environment:

    >>> paired = bf.examples.plan("fig4")
    >>> [p.labels for p in paired.pairs], [str(o) for o in paired.word("d a b c")]
    ([('a', 'b')], ['d', 'a', 'c'])
    >>> len(paired.decomposition.regions), len(paired.beams_decomposition.regions)
    (3, 4)
    """

    environment: Environment
    name: str = ""

    def __post_init__(self) -> None:
        # the one place a plan's environment is checked: everything below may rely on it
        object.__setattr__(self, "environment", validate(self.environment))

    def __repr__(self) -> str:
        """A line, not the whole environment.

        >>> import beamfilter as bf
        >>> bf.examples.plan("fig4")
        Plan('fig4.geojson': 1 obstacle, 4 beams, paired a|b)
        """
        env = self.environment
        pairs = ", ".join("|".join(p.labels) for p in self.pairs)
        return (f"Plan({self.title!r}: {len(env.obstacles)} obstacle"
                f"{'' if len(env.obstacles) == 1 else 's'}, {len(env.beams)} beam"
                f"{'' if len(env.beams) == 1 else 's'}{f', paired {pairs}' if pairs else ''})")

    # construction ------------------------------------------------------------------------------

    @classmethod
    def load(cls, source: str | PathLike[str] | Mapping[str, Any] | TextIO) -> Plan:
        """A plan from a GeoJSON file path, ``"-"`` (standard input), a GeoJSON text, a parsed
        mapping or an open text stream.

        Raises
        ------
        InvalidEnvironmentError
            For a path that does not exist, or a file that is not a valid environment (naming
            the feature and the problem).

        Examples
        --------
        >>> plan = Plan.load('''{"type": "FeatureCollection", "features": [
        ...   {"type": "Feature", "id": "a", "properties": {"kind": "beam"},
        ...    "geometry": {"type": "LineString", "coordinates": [[0, -1], [0, 1]]}}]}''')
        >>> plan.name, len(plan.decomposition.regions), plan.region_ids
        ('', 1, ('r1',))
        >>> Plan.load("no/such/plan.geojson")
        Traceback (most recent call last):
        ...
        beamfilter.errors.InvalidEnvironmentError: environment file 'no/such/plan.geojson' does \
not exist
        """
        if isinstance(source, Mapping):
            return cls(load_environment(source))
        if not isinstance(source, str | PathLike):
            return cls(load_environment(source.read()), getattr(source, "name", "") or "")
        text = str(source)
        if text == "-":
            return cls(load_environment(sys.stdin.read()), "-")
        if isinstance(source, str) and source.lstrip().startswith("{"):
            return cls(load_environment(source))
        if not Path(text).exists():
            raise InvalidEnvironmentError(None, f"environment file {text!r} does not exist")
        return cls(load_environment(text), text)

    @property
    def title(self) -> str:
        """How pictures and reports name the plan: its file name, ``standard input``, or
        ``environment`` for one built in code."""
        if self.name == "-":
            return "standard input"
        return Path(self.name).name if self.name else "environment"

    # what is computed once -----------------------------------------------------------------------

    @cached_property
    def pairs(self) -> tuple[BeamPair, ...]:
        """The declared beam pairs, in file order (empty for most plans)."""
        return beam_pairs(self.environment)

    @property
    def paired(self) -> bool:
        """Whether the environment declares paired beams."""
        return bool(self.pairs)

    @cached_property
    def paired_environment(self) -> Environment:
        """The environment with each pair replaced by one directed beam (the environment
        itself when there are no pairs)."""
        return paired_environment(self.environment) if self.pairs else self.environment

    @cached_property
    def decomposition(self) -> Decomposition:
        """The regions every answer names: those of :attr:`paired_environment`."""
        return decompose(self.paired_environment)

    @cached_property
    def graph(self) -> RegionGraph:
        """The region graph ``G`` of :attr:`decomposition`, the one every command answers in."""
        return region_graph(self.decomposition)

    @cached_property
    def beams_decomposition(self) -> Decomposition:
        """The decomposition with the members of each pair as two beams, as a body meets them
        (what the simulator and the emulator use to produce the words the beams report); the
        same object as :attr:`decomposition` for a plan without pairs."""
        return decompose(self.environment) if self.pairs else self.decomposition

    @cached_property
    def alphabet(self) -> Alphabet:
        """The labels words and logs are written in: the beams' own labels, both members of a
        pair included."""
        return Alphabet.of(self.environment)

    @property
    def region_ids(self) -> tuple[str, ...]:
        """``("r1", "r2", ...)``: the ids of :attr:`decomposition`'s regions."""
        return tuple(r.id for r in self.decomposition.regions)

    # words -------------------------------------------------------------------------------------

    def raw_word(self, word: str | Iterable[str] | Iterable[Observation]) -> Word:
        """A word as the beams report it, parsed over :attr:`alphabet` (no pairing).

        ``word`` is text (``"a b' c"``), tokens, or observations (taken as they are).
        """
        return parse_word(word, self.alphabet)

    def pair(self, raw: Word, *, bounce: bool = False) -> PairedWord:
        """Turn a raw word into a word over :attr:`graph`, recording what pairing did.

        For a plan without pairs the word is unchanged (``sources[i] == i``).

        Raises
        ------
        PairingError
            A half crossing (unless ``bounce``) or another beam crossed between the members
            of a pair, naming the raw index (see :func:`beamfilter.filters.paired.pair_word`).

        Examples
        --------
        >>> import beamfilter as bf
        >>> pw = bf.examples.plan("fig4").pair(bf.examples.plan("fig4").raw_word("a b b a"))
        >>> [str(o) for o in pw.word], pw.sources
        (['a', "a'"], (1, 3))
        """
        if not self.pairs:
            return PairedWord(raw, tuple(range(len(raw))))
        return pair_word(self.environment, raw, bounce=bounce)

    def word(self, text: str | Iterable[str] | Iterable[Observation], *,
             bounce: bool = False) -> Word:
        """A word as the beams report it, turned into a word over :attr:`graph` (pairs
        applied).

        Raises
        ------
        ParseError
            For an unknown label or a direction mark on an undirected label, naming the
            position and the token; :class:`~beamfilter.filters.paired.PairingError` for a
            word paired beams cannot have produced.

        Examples
        --------
        >>> import beamfilter as bf
        >>> [str(o) for o in bf.examples.plan("fig4").word("d a b b a d")]
        ['d', 'a', "a'", 'd']
        """
        return self.pair(self.raw_word(text), bounce=bounce).word

    def raw_word_from_log(self, source: str | PathLike[str] | TextIO,
                          fmt: str = "auto") -> Word:
        """The raw word of an event log (JSON Lines, CSV or word text; ``"-"``: standard
        input), checked against :attr:`alphabet`; see :func:`beamfilter.io.logs.read_events`."""
        if fmt not in FORMATS:
            raise PlanError(f"unknown log format {fmt!r} (known: {', '.join(FORMATS)})")
        return events_to_word(read_events(source, fmt, alphabet=self.alphabet), self.alphabet)

    def word_from_log(self, source: str | PathLike[str] | TextIO, fmt: str = "auto", *,
                      bounce: bool = False) -> Word:
        """The word over :attr:`graph` of an event log (pairs applied).

        Examples
        --------
        >>> import io
        >>> import beamfilter as bf
        >>> log = io.StringIO('{"label": "a"}\\n{"label": "b"}\\n{"label": "c"}\\n')
        >>> [str(o) for o in bf.examples.plan("fig4").word_from_log(log)]
        ['a', 'c']
        """
        return self.pair(self.raw_word_from_log(source, fmt), bounce=bounce).word

    # a simulated body --------------------------------------------------------------------------

    def simulate(self, steps: int = 20, *, seed: int | None = None, start: Point2 | None = None,
                 closed: bool = False) -> SimulatedPath:
        """A body moved along a random polyline (:func:`beamfilter.simulate.simulate`) through
        the beams as they are, so that its word is what the beams report (both members of a
        pair crossed) and :meth:`word` pairs it; its true regions are named in the plan's
        regions (:attr:`decomposition`), one after each raw observation.

        Examples
        --------
        >>> import beamfilter as bf
        >>> plan = bf.examples.plan("fig4")
        >>> sim = plan.simulate(12, seed=3)
        >>> set(sim.regions) <= set(plan.region_ids), len(sim.regions) == len(sim.word) + 1
        (True, True)
        """
        from beamfilter.simulate import simulate

        sim = simulate(self.beams_decomposition, steps, seed=seed, start=start, closed=closed)
        if not self.pairs:
            return sim
        return dataclasses.replace(sim, regions=tuple(self.plan_region(r) for r in sim.regions))

    def plan_region(self, beams_region: str) -> str:
        """The id of the region of :attr:`decomposition` that region ``beams_region`` of
        :attr:`beams_decomposition` lies in (the strip between a pair's two beams lies on the
        second beam's side of the pair's one directed beam).

        Examples
        --------
        >>> import beamfilter as bf
        >>> plan = bf.examples.plan("fig4")
        >>> [plan.plan_region(r.id) for r in plan.beams_decomposition.regions]
        ['r1', 'r2', 'r3', 'r3']
        """
        return self._plan_region_of[beams_region]

    @cached_property
    def _plan_region_of(self) -> dict[str, str]:
        # by area of overlap, so that no sample point has to keep off the paired beam
        out: dict[str, str] = {}
        for raw in self.beams_decomposition.regions:
            best = max(self.decomposition.regions,
                       key=lambda r: r.polygon.intersection(raw.polygon).area)
            out[raw.id] = best.id
        return out

    # regions -----------------------------------------------------------------------------------

    def region_index(self, region_id: str) -> int:
        """The index of region ``region_id`` (``"r3"`` → 2); an unknown id raises
        :class:`~beamfilter.errors.UnknownNameError` naming the regions there are."""
        return self.decomposition.index_of(region_id)

    def initial_regions(self, ids: str | Sequence[str] | None = None,
                        start: Point2 | None = None) -> tuple[int, ...] | None:
        """The regions a body may start in: given by ids (``"r1,r2"`` or a list), by a start
        point, or ``None`` (every region).

        Raises
        ------
        PlanError
            For both ids and a start point, or no id at all.
        UnknownNameError
            For an unknown region.
        LocationError
            For a start point on a beam, in an obstacle or outside the wall.

        Examples
        --------
        >>> import beamfilter as bf
        >>> plan = bf.examples.plan("fig4")
        >>> plan.initial_regions("r1, r3"), plan.initial_regions(start=(1, 1))
        ((0, 2), (0,))
        >>> plan.initial_regions("r4")
        Traceback (most recent call last):
        ...
        beamfilter.errors.UnknownNameError: unknown region 'r4' (regions are r1..r3)
        """
        if ids is not None and start is not None:
            raise PlanError("give initial regions or a start point, not both")
        if start is not None:
            return (self.decomposition.locate(*start).index,)
        if ids is None:
            return None
        tokens = ids.split(",") if isinstance(ids, str) else list(ids)
        out = tuple(self.region_index(t.strip()) for t in tokens if t.strip())
        if not out:
            raise PlanError("no initial region given")
        return out

    def bounce_labels(self, bounce: bool) -> bool | frozenset[str]:
        """The bounce tolerance to filter with (docs/filters.md): ``False``, ``True``, or the
        labels it applies to — never a pair's, whose crossing needs both of its beams (a half
        crossing is handled by :meth:`pair`).

        Examples
        --------
        >>> import beamfilter as bf
        >>> sorted(bf.examples.plan("fig4").bounce_labels(True))
        ['c', 'd']
        >>> bf.examples.plan("fig7").bounce_labels(True)
        True
        """
        if not bounce or not self.pairs:
            return bounce
        pair_labels = {p.label for p in self.pairs}
        return frozenset(o.label for o in self.graph.alphabet) - pair_labels

    def query(self, word: str | Iterable[str] | Iterable[Observation], *,
              initial: str | Sequence[str] | None = None, start: Point2 | None = None,
              bounce: bool = False) -> Query:
        """A raw word with its start regions and bounce tolerance, ready for the filters.

        Examples
        --------
        >>> import beamfilter as bf
        >>> q = bf.examples.plan("fig4").query("d a b", start=(1, 1))
        >>> [str(o) for o in q.word], q.raw_index(1), q.filter().final.ids
        (['d', 'a'], 2, ('r3',))
        """
        raw = self.raw_word(word)
        return Query(plan=self, raw=raw, pairing=self.pair(raw, bounce=bounce),
                     initial=self.initial_regions(initial, start),
                     bounce=self.bounce_labels(bounce))


@dataclass(frozen=True, kw_only=True, eq=False)
class Query:
    """A word over a plan's graph with the options of one question (:meth:`Plan.query`).

    ``raw`` is the word as the beams reported it, ``pairing`` what pairing made of it (for a
    plan without pairs ``pairing.word == raw``), ``initial`` the start regions' indices (``None``:
    any region), ``bounce`` the tolerance the filters apply.
    """

    plan: Plan
    raw: Word
    pairing: PairedWord
    initial: tuple[int, ...] | None
    bounce: bool | frozenset[str]

    @property
    def word(self) -> Word:
        """The word over :attr:`Plan.graph`."""
        return self.pairing.word

    @property
    def graph(self) -> RegionGraph:
        return self.plan.graph

    def raw_index(self, index: int) -> int:
        """The index in :attr:`raw` of the observation that completed ``word[index]``."""
        return self.pairing.sources[index]

    def filter(self) -> FilterRun:
        """The region filter over the whole word (:class:`~beamfilter.filters.RegionFilter`)."""
        from beamfilter.filters.region_filter import RegionFilter

        return RegionFilter(self.graph, self.initial, bounce=self.bounce).run(self.word)

    def sequences(self) -> PossibleSequences:
        """The possible region sequences (:class:`~beamfilter.filters.PossibleSequences`)."""
        from beamfilter.filters.sequences import PossibleSequences

        return PossibleSequences(self.graph, self.word, self.initial, bounce=self.bounce)
