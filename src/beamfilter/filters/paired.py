"""Paired beams (docs/environments.md, paper Fig. 4): two close parallel undirected beams acting as
one directed beam.

A pair is declared in the environment file with the beam property ``"pair": "<other beam id>"``
(on one member or both; both must be undirected and have different labels). The member that comes
**first in the file** is the pair's *first* beam, the other its *second*.

Direction convention: crossing the first beam and then the second is a **positive** crossing of the
pair, the second and then the first a **negative** one. The virtual directed beam that replaces the
pair (:func:`paired_environment`) lies on the first beam, keeps its id and label, and is oriented
with the second beam on its left, so that, as for every directed beam, positive means from its right
side to its left side. Other beams that end on the second beam are extended across the thin strip
between the two, along their own line, so that they still end on the virtual beam.

A raw word over the members' labels is turned into observations of the virtual beam by
:func:`pair_word`: ``x y`` → ``x``, ``y x`` → ``x'`` (for a pair with first beam labelled ``x``).
A *half crossing* — a body that crosses one member and comes back over the same one (``x x``) —
has not crossed the pair at all: it is an error naming the index unless ``bounce=True``, which
drops it (the body stayed on its side) and records it in :attr:`PairedWord.half_crossings`. Any
other observation while the body is between the two members cannot happen under the pair model
and is always an error. A word that ends between the two members leaves that last half out and
records it in :attr:`PairedWord.unfinished`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any, TypeVar

from shapely.geometry import Point

from beamfilter.environment import Beam, Environment, validate
from beamfilter.errors import PairingError
from beamfilter.observation import Observation, Word
from beamfilter.words import Alphabet, parse_word

T = TypeVar("T")

__all__ = [
    "BeamPair",
    "HalfCrossing",
    "PairedWord",
    "beam_pairs",
    "pair_word",
    "paired_environment",
]


@dataclass(frozen=True, slots=True)
class BeamPair:
    """A declared pair: ``first`` (earlier in the file) and ``second``."""

    first: Beam
    second: Beam

    @property
    def label(self) -> str:
        """The label of the virtual directed beam: the first beam's label."""
        return self.first.label

    @property
    def labels(self) -> tuple[str, str]:
        return (self.first.label, self.second.label)


@dataclass(frozen=True, slots=True)
class HalfCrossing:
    """A body crossed member ``label`` of ``pair`` at raw index ``index`` and did not go on
    over the other member (it came back at ``back``, or the word ended: ``back is None``)."""

    pair: str
    label: str
    index: int
    back: int | None


@dataclass(frozen=True)
class PairedWord:
    """A raw word turned into a word over :func:`paired_environment`.

    ``sources[i]`` is the raw index of the observation that completed ``word[i]``.
    """

    word: Word
    sources: tuple[int, ...]
    half_crossings: tuple[HalfCrossing, ...] = ()
    unfinished: HalfCrossing | None = None

    def completing(self, items: Sequence[T]) -> list[T]:
        """Of ``items`` (one per raw observation: log events, times, lines), those of the raw
        observations that completed each observation of :attr:`word`.

        Examples
        --------
        >>> PairedWord((), (1, 3)).completing(["x", "y", "y", "x"])
        ['y', 'x']
        """
        return [items[s] for s in self.sources]

    def to_json(self) -> dict[str, Any]:
        return {
            "word": [str(o) for o in self.word],
            "sources": list(self.sources),
            "half_crossings": [{"pair": h.pair, "label": h.label, "index": h.index,
                                "back": h.back} for h in self.half_crossings],
            "unfinished": None if self.unfinished is None else {
                "pair": self.unfinished.pair, "label": self.unfinished.label,
                "index": self.unfinished.index},
        }


def beam_pairs(env: Environment) -> tuple[BeamPair, ...]:
    """The declared pairs of an environment, in file order of their first beams.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)), beams=(
    ...     Beam("x", (2.9, 0), (2.9, 2), label="x", pair="y"),
    ...     Beam("y", (3.1, 0), (3.1, 2), label="y")))
    >>> [(p.first.id, p.second.id) for p in beam_pairs(env)]
    [('x', 'y')]
    """
    env = validate(env)
    by_id = {b.id: b for b in env.beams}
    seen: set[str] = set()
    out: list[BeamPair] = []
    for b in env.beams:
        if b.pair is None or b.id in seen:
            continue
        other = by_id[b.pair]
        seen.update((b.id, other.id))
        out.append(BeamPair(b, other))
    return tuple(out)


def _side(beam: Beam, point: tuple[float, float]) -> float:
    (px, py), (qx, qy) = beam.p, beam.q
    return (qx - px) * (point[1] - py) - (qy - py) * (point[0] - px)


def paired_environment(env: Environment) -> Environment:
    """``env`` with every declared pair replaced by one directed beam (see the module docstring).

    Environments without pairs come back unchanged.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)), beams=(
    ...     Beam("x", (2.9, 0), (2.9, 2), label="x", pair="y"),
    ...     Beam("y", (3.1, 0), (3.1, 2), label="y")))
    >>> [(b.id, b.directed, round(b.p[1]), round(b.q[1])) for b in paired_environment(env).beams]
    [('x', True, 2, 0)]
    """
    env = validate(env)
    pairs = beam_pairs(env)
    if not pairs:
        return env
    seconds = {p.second.id: p for p in pairs}
    firsts = {p.first.id: p for p in pairs}
    reach = 16 * env.tolerance
    beams: list[Beam] = []
    for b in env.beams:
        if b.id in seconds:
            continue
        pair = firsts.get(b.id)
        if pair is None:
            beams.append(_onto_first(b, pairs, reach))
            continue
        mid = ((pair.second.p[0] + pair.second.q[0]) / 2, (pair.second.p[1] + pair.second.q[1]) / 2)
        p, q = (b.p, b.q) if _side(b, mid) > 0 else (b.q, b.p)
        beams.append(replace(b, p=(float(p[0]), float(p[1])), q=(float(q[0]), float(q[1])),
                             directed=True, pair=None, ray=False))
    return validate(replace(env, beams=tuple(beams), resolved=False))


def _onto_first(b: Beam, pairs: Iterable[BeamPair], reach: float) -> Beam:
    """Move an end of ``b`` lying on a pair's second beam across the strip onto the first beam
    (along ``b``'s own line), so that it still ends on the virtual beam."""
    ends = [b.p, b.q]
    for pair in pairs:
        s2 = pair.second.segment
        (ax, ay), (bx, by) = pair.first.p, pair.first.q
        for k, end in enumerate(ends):
            if s2.distance(Point(end)) > reach:
                continue
            (px, py), (qx, qy) = b.p, b.q
            dx, dy = qx - px, qy - py
            ex, ey = bx - ax, by - ay
            den = dx * ey - dy * ex
            if abs(den) < 1e-12 * math.hypot(dx, dy) * math.hypot(ex, ey):
                continue  # parallel to the pair: nothing to extend to
            t = ((ax - px) * ey - (ay - py) * ex) / den
            ends[k] = (px + t * dx, py + t * dy)
    if ends == [b.p, b.q]:
        return b
    return replace(b, p=ends[0], q=ends[1], ray=False)


def pair_word(env: Environment, word: str | Iterable[Observation], *,
              bounce: bool = False) -> PairedWord:
    """Turn a raw word over ``env``'s beams into a word over :func:`paired_environment`.

    Parameters
    ----------
    env
        The environment with its pair declarations.
    word
        The raw word (text or observations) as the beams report it.
    bounce
        Drop half crossings (recording them) instead of raising :class:`PairingError`.

    Raises
    ------
    PairingError
        For a half crossing (without ``bounce``) or another beam crossed between two members,
        naming the raw index and token.

    Examples
    --------
    >>> from beamfilter.environment import Beam, Environment
    >>> env = Environment(boundary=((0, 0), (6, 0), (6, 2), (0, 2)), beams=(
    ...     Beam("x", (2.9, 0), (2.9, 2), label="x", pair="y"),
    ...     Beam("y", (3.1, 0), (3.1, 2), label="y"),
    ...     Beam("z", (5, 0), (5, 2), label="z")))
    >>> pw = pair_word(env, "x y z z y x")
    >>> [str(o) for o in pw.word], pw.sources
    (['x', 'z', 'z', "x'"], (1, 2, 3, 5))
    >>> pw = pair_word(env, "x x y x y", bounce=True)
    >>> [str(o) for o in pw.word], pw.half_crossings[0].index, pw.unfinished.index
    (["x'"], 0, 4)
    >>> pair_word(env, "x x")
    Traceback (most recent call last):
    ...
    beamfilter.errors.PairingError: position 2: 'x': half crossing of the pair x|y: \
beam 'x' crossed at position 1 and again at 2 without crossing 'y' (use the bounce option to \
drop it)
    """
    env = validate(env)
    raw: Word = parse_word(word, Alphabet.of(env))
    member: dict[str, tuple[BeamPair, bool]] = {}
    for p in beam_pairs(env):
        member[p.first.label] = (p, True)
        member[p.second.label] = (p, False)
    out: list[Observation] = []
    sources: list[int] = []
    halves: list[HalfCrossing] = []
    pending: tuple[BeamPair, str, int] | None = None
    for i, o in enumerate(raw):
        hit = member.get(o.label)
        if pending is not None:
            pair, label, at = pending
            name = "|".join(pair.labels)
            if hit is None or hit[0] != pair:
                raise PairingError(i, str(o), f"beam {o.label!r} crossed while between the "
                                   f"paired beams {name} (entered over {label!r} at position "
                                   f"{at + 1})")
            if o.label == label:
                if not bounce:
                    other = pair.labels[1] if label == pair.labels[0] else pair.labels[0]
                    raise PairingError(i, str(o), f"half crossing of the pair {name}: beam "
                                       f"{label!r} crossed at position {at + 1} and again at "
                                       f"{i + 1} without "
                                       f"crossing {other!r} (use the bounce option to drop it)")
                halves.append(HalfCrossing(pair.label, label, at, i))
            else:
                out.append(Observation(pair.label, negative=label != pair.first.label))
                sources.append(i)
            pending = None
        elif hit is not None:
            pending = (hit[0], o.label, i)
        else:
            out.append(o)
            sources.append(i)
    unfinished = None
    if pending is not None:
        unfinished = HalfCrossing(pending[0].label, pending[1], pending[2], None)
    return PairedWord(tuple(out), tuple(sources), tuple(halves), unfinished)
