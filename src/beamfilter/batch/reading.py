"""Reading a site's logs for a batch: whole files, or byte ranges of one long file.

A clean log is read exactly as ``beamfilter filter --log`` reads it
(:func:`beamfilter.io.logs.read_events` and :func:`~beamfilter.io.logs.events_to_word`). A log
with bad lines is not an error in a batch: each line that is no event, and each event the
environment cannot observe (an unknown label, a missing direction), is *rejected* — counted and
sampled for the results — and the rest is filtered. Those lines are read one at a time by the live
sources' :class:`~beamfilter.io.sources.files.LineParser`, which never stops at a bad line.

A long JSON Lines or CSV file can be read in pieces, byte ranges that begin and end at line
boundaries (:func:`plan_pieces`), each by another worker. Events that all carry a ``seq`` are
filtered in ``seq`` order (docs/filters.md): a piece reports its ``seq`` range and whether it was in
order, so the join can check that the pieces in file order are the file in ``seq`` order
(:func:`pieces_in_order`), and otherwise read the file whole.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from beamfilter.errors import ParseError
from beamfilter.io.logs import Event, event_observation, events_to_word, read_events, sniff_format
from beamfilter.io.sources.base import Rejected
from beamfilter.io.sources.files import LineParser
from beamfilter.observation import Word
from beamfilter.words import Alphabet

__all__ = ["Piece", "PieceRead", "SeqInfo", "log_format", "pieces_in_order", "plan_pieces",
           "read_piece"]

#: Rejected lines quoted per piece in the results.
SAMPLES = 5


@dataclass(frozen=True)
class Piece:
    """Bytes ``start`` to ``end`` of a log file (``end`` ``None``: the whole file).

    ``header`` is the CSV header line for a piece that does not hold it; ``first_line`` the
    0-based line number of the piece's first line in the file.
    """

    path: Path
    format: str
    start: int = 0
    end: int | None = None
    header: str | None = None
    first_line: int = 0

    @property
    def whole(self) -> bool:
        return self.start == 0 and self.end is None


@dataclass(frozen=True)
class SeqInfo:
    """How the ``seq`` of a piece's events ran: ``all_seq``, every event has one (so they were
    sorted by it); ``in_file_order``, that sort changed nothing; their least and greatest."""

    events: int
    all_seq: bool
    in_file_order: bool
    seq_min: int | None
    seq_max: int | None


@dataclass(frozen=True)
class PieceRead:
    """The events of a piece, as a word, with what was rejected and how the ``seq`` ran.

    ``lines[i]`` is the 0-based line of observation ``i`` in its file (its token number in a word
    file); ``times[i]`` its ``t`` (``nan`` when it has none).
    """

    word: Word
    times: np.ndarray
    lines: np.ndarray
    rejected: int
    samples: tuple[str, ...]
    seq: SeqInfo
    events: tuple[Event, ...] = field(default=(), repr=False)


def log_format(path: Path) -> str:
    """``jsonl``, ``csv`` or ``word``: by the suffix, else by the first line of content."""
    fmt = sniff_format("", path.name)
    if fmt != "word" or path.suffix.lower() in (".txt", ".word", ".words"):
        return fmt
    with path.open("rb") as f:
        head = f.read(4096).decode("utf-8", errors="replace")
    return sniff_format(head.lstrip("\ufeff"))


def plan_pieces(path: Path, piece_bytes: int) -> list[Piece]:
    """Cut a log file into pieces of about ``piece_bytes`` bytes at line boundaries.

    Word files and files smaller than two pieces are one piece. Raises ``OSError`` for a file
    that cannot be opened.
    """
    fmt = log_format(path)
    size = path.stat().st_size
    if fmt == "word" or size < 2 * piece_bytes:
        return [Piece(path, fmt)]
    header = None
    offsets = [0]
    with path.open("rb") as f:
        if fmt == "csv":
            header_bytes = _first_nonblank_line(f)
            header = header_bytes.decode("utf-8", errors="replace").lstrip("\ufeff").strip()
            offsets = [f.tell()]
        n = max(2, math.ceil((size - offsets[0]) / piece_bytes))
        for k in range(1, n):
            f.seek(max(offsets[-1], offsets[0] + k * (size - offsets[0]) // n))
            f.readline()  # to the end of the line the cut falls in
            if f.tell() >= size:
                break
            if f.tell() > offsets[-1]:
                offsets.append(f.tell())
        # line numbers of the cuts, for errors and first_impossible_line
        lines = [0]
        f.seek(0)
        pos, count = 0, 0
        for cut in offsets[1:] if fmt != "csv" else offsets:
            block = f.read(cut - pos)
            count += block.count(b"\n")
            pos = cut
            lines.append(count)
    if fmt == "csv":
        lines = lines[1:]
    ends: list[int | None] = [*offsets[1:], None]
    return [Piece(path, fmt, lo, hi, header, line)
            for lo, hi, line in zip(offsets, ends, lines, strict=True)]


def _first_nonblank_line(f: io.BufferedReader) -> bytes:
    while True:
        line = f.readline()
        if not line or line.strip():
            return line


def read_piece(piece: Piece, alphabet: Alphabet, *, keep_events: bool = False) -> PieceRead:
    """Read a piece: strictly when it is clean, line by line (rejecting) when it is not.

    Raises ``OSError`` when the file cannot be read.
    """
    data = _bytes(piece)
    text: str | None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = None
    events: list[Event] | None = None
    rejected: list[str] = []
    n_rejected = 0
    if text is not None:
        if text.startswith("\ufeff"):
            text = text[1:]
        source = io.StringIO(text if piece.header is None else piece.header + "\n" + text)
        try:
            events = read_events(source, piece.format, alphabet=alphabet)
        except ParseError:
            events = None
    if events is not None and piece.header is not None:
        events = [_shift(e, piece.first_line - 1) for e in events]
    elif events is not None:
        events = [_shift(e, piece.first_line) for e in events]
    if events is None:
        events, n_rejected, rejected = _tolerant(piece, data, alphabet)
    try:
        word = events_to_word(events, alphabet)
    except ParseError:
        kept: list[Event] = []
        obs = []
        for e in events:
            try:
                obs.append(event_observation(e, alphabet, e.index))
            except ParseError as exc:
                n_rejected += 1
                if len(rejected) < SAMPLES:
                    rejected.append(f"{piece.path.name}:{e.index + 1}: {exc.problem}")
                continue
            kept.append(e)
        events, word = kept, tuple(obs)
    seqs = [e.seq for e in events]
    known = [s for s in seqs if s is not None]
    lines = np.array([e.index for e in events], dtype=np.int64)
    return PieceRead(
        word=word,
        times=np.array([math.nan if e.t is None else e.t for e in events], dtype=np.float64),
        lines=lines,
        rejected=n_rejected,
        samples=tuple(rejected),
        seq=SeqInfo(len(events), bool(events) and len(known) == len(seqs),
                    bool((np.diff(lines) > 0).all()), min(known) if known else None,
                    max(known) if known else None),
        events=tuple(events) if keep_events else (),
    )


def _bytes(piece: Piece) -> bytes:
    with piece.path.open("rb") as f:
        f.seek(piece.start)
        if piece.end is None:
            return f.read()
        return f.read(piece.end - piece.start)


def _shift(e: Event, by: int) -> Event:
    if not by:
        return e
    return Event(e.label, e.dir, e.t, e.seq, e.source, e.index + by)


def _tolerant(piece: Piece, data: bytes, alphabet: Alphabet) -> tuple[list[Event], int, list[str]]:
    """Every line that is an event, and the count and first few of those that are not."""
    # surrogateescape keeps a bad byte as a lone surrogate, which the parser rejects by line
    text = data.decode("utf-8", errors="surrogateescape")
    if text.startswith("\ufeff"):
        text = text[1:]
    parser = LineParser(str(piece.path), piece.format, alphabet=alphabet, number_lines=False)
    if piece.header is not None:
        parser.feed(piece.header, 0, 0.0)
    events: list[Event] = []
    samples: list[str] = []
    count = 0
    for i, line in enumerate(text.splitlines()):
        for item in parser.feed(line, piece.first_line + i, 0.0):
            if isinstance(item, Rejected):
                count += item.count
                if len(samples) < SAMPLES:
                    samples.append(f"{piece.path.name}:{piece.first_line + i + 1}: {item.reason}")
            else:
                e = item.event
                events.append(Event(e.label, e.dir, e.t, e.seq, None, e.index))
    if events and all(e.seq is not None for e in events):
        events.sort(key=lambda e: e.seq if e.seq is not None else 0)
    return events, count, samples


def pieces_in_order(reads: Sequence[SeqInfo]) -> bool:
    """Whether the pieces of one file, in file order, are the file in the order docs/filters.md
    reads it.

    If every event has a ``seq`` the file is read in ``seq`` order (a stable sort): each piece was
    sorted, and every piece's ``seq`` range must start where the last one ended. Otherwise the file
    is read in file order, and no piece may have been reordered by its own sort.
    """
    nonempty = [r for r in reads if r.events]
    if nonempty and all(r.all_seq for r in nonempty):
        last = -1
        for r in nonempty:
            if r.seq_min is None or r.seq_max is None or r.seq_min < last:
                return False
            last = r.seq_max
        return True
    return all(r.in_file_order or not r.all_seq for r in reads)


def file_digest(path: Path) -> str:
    """The SHA-256 of a file's bytes, as hex."""
    import hashlib

    with path.open("rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()
