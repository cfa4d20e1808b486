"""One site of a batch, computed where a worker runs it: the answers ``beamfilter filter`` and
``beamfilter sequences`` (or ``beamfilter bodies``) give for the site's environment and logs.

These functions are what the Dask tasks call; they run the same serially
(:func:`compute_site`), which is how the tests compare the batch with the library.

Each worker process keeps the :class:`~beamfilter.plan.Plan` of every environment it has
decomposed (:func:`plan_for`), keyed by the digest of the file, so a fleet of many sites on a
few plans decomposes each plan once per worker.
A site never raises: whatever goes wrong becomes its :attr:`SiteResult.error`.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from beamfilter.batch.chunks import ChunkSummary, Composed, compose, summarise
from beamfilter.batch.manifest import Site
from beamfilter.batch.reading import (
    Piece,
    PieceRead,
    SeqInfo,
    log_format,
    pieces_in_order,
    read_piece,
)
from beamfilter.errors import BeamfilterError, InconsistentWordError
from beamfilter.filters.region_set import RegionSet
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.filters.tables import encode_word
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.live.counts import decimal_text
from beamfilter.observation import Word
from beamfilter.plan import Plan

__all__ = [
    "Options",
    "PieceResult",
    "SiteResult",
    "compute_site",
    "decompositions",
    "join_pieces",
    "plan_for",
    "summarise_piece",
]


@dataclass(frozen=True)
class Options:
    """What a batch computes besides the filter: time buckets of ``bucket`` seconds, homotopy
    class counts and winding vectors (sites with a start point), and the size of log pieces."""

    bucket: float = 3600.0
    homotopy: bool = False
    winding: bool = False
    piece_bytes: int = 32 << 20

    def to_json(self) -> dict[str, Any]:
        return {"bucket": self.bucket, "homotopy": self.homotopy, "winding": self.winding}


@dataclass(frozen=True)
class SiteResult:
    """The answers for one manifest row (see docs/batch.md for every field).

    ``first_impossible`` is the 0-based index of the first impossible observation and
    ``first_impossible_at`` its place, ``file:line`` with lines counted from 1. ``occupancy``
    holds per time bucket (its start, Unix seconds) the regions possible during it. ``error`` is
    set when the site could not be computed; the answers are then empty.
    """

    row: int
    site: str
    key: str = ""
    environment: str = ""
    logs: tuple[str, ...] = ()
    events: int = 0
    rejected: int = 0
    rejected_samples: tuple[str, ...] = ()
    consistent: bool | None = None
    first_impossible: int | None = None
    first_impossible_at: str | None = None
    final: tuple[str, ...] = ()
    sequences: str | None = None
    answer: str | None = None
    homotopy_classes: str | None = None
    winding: str | None = None
    regions: tuple[str, ...] = ()
    occupancy: tuple[tuple[int, tuple[str, ...]], ...] = ()
    notes: tuple[str, ...] = ()
    pieces: int = 1
    error: str | None = None

    def to_json(self) -> dict[str, Any]:
        out = {name: getattr(self, name) for name in self.__dataclass_fields__}
        for name in ("logs", "rejected_samples", "final", "regions", "notes"):
            out[name] = list(out[name])
        out["occupancy"] = [[b, list(r)] for b, r in self.occupancy]
        return out

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> SiteResult:
        fields = {k: v for k, v in doc.items() if k in cls.__dataclass_fields__}
        for name in ("logs", "rejected_samples", "final", "regions", "notes"):
            fields[name] = tuple(fields.get(name, ()))
        fields["occupancy"] = tuple((int(b), tuple(r)) for b, r in fields.get("occupancy", ()))
        return cls(**fields)


# --------------------------------------------------------------------------------------------
# Environments, once per worker


_PLANS: dict[str, Plan] = {}
_LOCK = threading.Lock()
_COUNTER = {"decompositions": 0}
_KEEP = 64  # plans kept per worker


def plan_for(path: Path, digest: str) -> Plan:
    """The plan of an environment file, decomposed at most once per process for each digest."""
    with _LOCK:
        plan = _PLANS.get(digest)
        if plan is None:
            if len(_PLANS) >= _KEEP:
                _PLANS.pop(next(iter(_PLANS)))
            if not path.is_file():
                raise BeamfilterError(f"environment file {str(path)!r} does not exist")
            plan = _PLANS[digest] = Plan.load(path)
            _COUNTER["decompositions"] += 1
        _ = plan.graph  # decompose under the lock: two tasks of one worker share the work
        return plan


def decompositions() -> int:
    """How many environments this process has decomposed (for tests and the benchmark)."""
    return _COUNTER["decompositions"]


# --------------------------------------------------------------------------------------------
# A whole site in one task


def compute_site(site: Site, key: str, env_digest: str, options: Options) -> SiteResult:
    """The answers for one site, its logs read whole. Never raises."""
    base = SiteResult(site.row, site.site, key, str(site.environment),
                      tuple(str(p) for p in site.logs))
    try:
        plan = plan_for(site.environment, env_digest)
        reads = [read_piece(Piece(p, log_format(p)), plan.alphabet) for p in site.logs]
        return _site_from_reads(site, base, plan, reads, options)
    except (BeamfilterError, OSError, ValueError, KeyError) as exc:
        return replace(base, error=_message(exc))
    except Exception as exc:  # a site must never stop the batch; say what it was
        return replace(base, error=f"{type(exc).__name__}: {exc}")


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError):
        return f"{exc.filename or ''}: {exc.strerror or exc}".strip(": ")
    if isinstance(exc, KeyError):
        return str(exc.args[0]) if exc.args else "unknown key"
    return str(exc)


def _site_from_reads(site: Site, base: SiteResult, plan: Plan, reads: list[PieceRead],
                     options: Options) -> SiteResult:
    raw: Word = tuple(o for r in reads for o in r.word)
    times = np.concatenate([r.times for r in reads]) if reads else np.zeros(0)
    # where each observation came from: its file (index into site.logs) and line
    files = np.concatenate([np.full(len(r.word), i) for i, r in enumerate(reads)]) \
        if reads else np.zeros(0, dtype=np.int64)
    lines = np.concatenate([r.lines for r in reads]) if reads else np.zeros(0, dtype=np.int64)
    notes: list[str] = []
    result = replace(base, events=len(raw), rejected=sum(r.rejected for r in reads),
                     rejected_samples=tuple(s for r in reads for s in r.samples)[:5])
    graph = plan.graph
    word = raw
    if plan.paired:
        paired = plan.pair(raw)
        word = paired.word
        times = times[list(paired.sources)] if paired.sources else np.zeros(0)
        files, lines = files[list(paired.sources)], lines[list(paired.sources)]
        notes.append("paired beams act as one directed beam; regions are those of the "
                     "paired environment")
    if site.bodies is not None:
        return _bodies(site, result, graph, word, notes)
    initial = _initial(site, graph)
    codes = encode_word(graph, word)
    composed = compose([summarise(graph, codes, _buckets(times, options.bucket))],
                       RegionSet.of(initial) if initial is not None
                       else RegionSet.full(graph.n_regions),
                       options.bucket)
    count = PossibleSequences(graph, codes, initial).count()
    failed = composed.failed_at
    result = _with_answers(result, graph, composed, count,
                           None if failed is None else
                           (site.logs[int(files[failed])].name, int(lines[failed])))
    topology, more = _topology(site, graph, codes, composed.consistent, options)
    return replace(result, notes=(*notes, *more), **topology)


def _with_answers(result: SiteResult, graph: RegionGraph, composed: Composed,
                  count: int | None, place: tuple[str, int] | None) -> SiteResult:
    failed = composed.failed_at
    at = None if place is None else f"{place[0]}:{place[1] + 1}"
    ids = graph.region_ids
    return replace(
        result, consistent=failed is None, first_impossible=failed, first_impossible_at=at,
        final=composed.final.ids, sequences=None if count is None else decimal_text(count),
        regions=tuple(ids),
        occupancy=tuple((b, s.ids) for b, s in composed.occupancy))


def _buckets(times: np.ndarray, seconds: float) -> np.ndarray | None:
    """Per event its time bucket (-1 for no time); ``None`` when no event has a time."""
    if not len(times) or np.isnan(times).all():
        return None
    with np.errstate(invalid="ignore"):
        out = np.floor(times / seconds)
    return np.where(np.isnan(out), -1, out).astype(np.int64)


def _initial(site: Site, graph: RegionGraph) -> list[int] | None:
    d = graph.decomposition
    if site.start is not None:
        if "," in site.start:
            try:
                x, y = (float(v) for v in site.start.split(","))
            except ValueError:
                raise BeamfilterError(f"start: {site.start!r} is neither a region id nor "
                                      "x,y") from None
            return [d.locate(x, y).index]
        return [_region(d, site.start, "start")]
    if site.initial is not None:
        regions = [_region(d, t.strip(), "initial") for t in site.initial.split(",") if t.strip()]
        if not regions:
            raise BeamfilterError("initial: no region given")
        return regions
    return None


def _region(d: Any, token: str, what: str) -> int:
    try:
        return int(d.index_of(token))
    except KeyError as exc:
        raise BeamfilterError(f"{what}: {exc.args[0]}") from None


def _topology(site: Site, graph: RegionGraph, codes: np.ndarray, consistent: bool,
              options: Options) -> tuple[dict[str, Any], list[str]]:
    """Homotopy class counts and winding vectors of the site's loop, when asked: the loops at
    the start point that produce the word (none when the walk does not come back)."""
    if not (options.homotopy or options.winding):
        return {}, []
    point = _start_point(site)
    if point is None:
        return {}, ["homotopy and winding need a start point x,y"]
    if not consistent:
        return {}, []
    from beamfilter.topology.homotopy import homotopy_classes, winding_vectors

    out: dict[str, Any] = {}
    try:
        if options.homotopy:
            out["homotopy_classes"] = decimal_text(
                homotopy_classes(graph, codes, point).count())
        if options.winding:
            out["winding"] = json.dumps(winding_vectors(graph, codes, point).vectors)
    except InconsistentWordError:
        return {"homotopy_classes": "0"} if options.homotopy else {}, [
            "no loop at the start point produces the log (the walk does not come back)"]
    except BeamfilterError as exc:
        return out, [f"homotopy: {exc}"]
    return out, []


def _start_point(site: Site) -> tuple[float, float] | None:
    if site.start is None or "," not in site.start:
        return None
    try:
        x, y = (float(v) for v in site.start.split(","))
    except ValueError:
        return None
    return (x, y)


def _bodies(site: Site, result: SiteResult, graph: RegionGraph, word: Word,
            notes: list[str]) -> SiteResult:
    """Several bodies: the answers ``beamfilter bodies`` gives."""
    from beamfilter.filters.automaton import format_output
    from beamfilter.filters.bodies import BodiesFilter
    from beamfilter.filters.questions import parse_question

    assert site.bodies is not None
    bf = BodiesFilter(graph, site.bodies)
    question = parse_question(site.question, bf) if site.question is not None else None
    tracker = bf.tracker(site.initial or "any")
    failed = None
    for i, y in enumerate(word):
        nxt = bf.step(tracker.state, y)
        if len(nxt) == 0:
            failed = i
            break
        tracker.state = nxt
    answer = None
    if question is not None and failed is None:
        answer = format_output(question(tracker.state))
    final = tracker.state.possible_regions() if failed is None else ()
    return replace(result, consistent=failed is None, first_impossible=failed,
                   final=tuple(final), answer=answer, regions=tuple(graph.region_ids),
                   notes=(*notes, f"{site.bodies} bodies: no sequence count or occupancy"))


# --------------------------------------------------------------------------------------------
# A long log in pieces


@dataclass(frozen=True)
class PieceResult:
    """A piece's summary with what the join needs from its reading."""

    summary: ChunkSummary
    rejected: int
    samples: tuple[str, ...]
    seq: SeqInfo
    file: str
    #: the line (0-based) of each observation at which some single-region run died
    death_lines: dict[int, int] = field(default_factory=dict)


def summarise_piece(piece: Piece, env_path: Path, env_digest: str,
                    options: Options) -> PieceResult:
    """Read and summarise one piece of a long log (a task of its own)."""
    plan = plan_for(env_path, env_digest)
    r = read_piece(piece, plan.alphabet)
    codes = encode_word(plan.graph, r.word)
    summary = summarise(plan.graph, codes, _buckets(r.times, options.bucket), count=True)
    deaths = {d: int(r.lines[d]) for d in summary.deaths if d is not None}
    return PieceResult(summary, r.rejected, r.samples, r.seq, piece.path.name, deaths)


def join_pieces(site: Site, key: str, env_digest: str, options: Options,
                files: Sequence[int], *parts: PieceResult) -> SiteResult:
    """The site's answers from its pieces in order (``files[i]``: the file of piece ``i``).

    Falls back to reading the logs whole when the pieces are not the file in ``seq`` order.
    Never raises.
    """
    base = SiteResult(site.row, site.site, key, str(site.environment),
                      tuple(str(p) for p in site.logs), pieces=len(parts))
    try:
        by_file: dict[int, list[SeqInfo]] = {}
        for f, part in zip(files, parts, strict=True):
            by_file.setdefault(f, []).append(part.seq)
        if not all(pieces_in_order(group) for group in by_file.values()):
            whole = compute_site(site, key, env_digest, options)
            return replace(whole, notes=(*whole.notes, "seq order differs from file order: "
                                         "logs read whole"))
        plan = plan_for(site.environment, env_digest)
        graph = plan.graph
        initial = _initial(site, graph)
        start = RegionSet.of(initial) if initial is not None else RegionSet.full(graph.n_regions)
        composed = compose([p.summary for p in parts], start, options.bucket)
        places: dict[int, tuple[str, int]] = {}
        offset = 0
        for p in parts:
            for d, line in p.death_lines.items():
                places[offset + d] = (p.file, line)
            offset += p.summary.length
        result = replace(base, events=composed.length, rejected=sum(p.rejected for p in parts),
                         rejected_samples=tuple(s for p in parts for s in p.samples)[:5])
        failed = composed.failed_at
        result = _with_answers(result, graph, composed, composed.count,
                               places.get(failed) if failed is not None else None)
        if options.homotopy or options.winding:
            result = replace(result, notes=("homotopy and winding are not computed for a log "
                                            "read in pieces",))
        return result
    except (BeamfilterError, OSError, ValueError, KeyError) as exc:
        return replace(base, error=_message(exc))
    except Exception as exc:
        return replace(base, error=f"{type(exc).__name__}: {exc}")
