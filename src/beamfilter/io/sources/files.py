"""Files and standard input as live sources: JSON Lines, CSV or plain word text (docs/filters.md).

The format is chosen as in :func:`beamfilter.io.logs.read_events`: by the file suffix, else by the
first non-blank line (``{`` → JSON Lines, a header with a ``label`` column → CSV, anything else a
word). Lines are read one at a time (by :class:`~beamfilter.io.sources.lines.LineParser`) and a
bad line (or token) becomes a :class:`~beamfilter.io.sources.base.Rejected` item naming it;
reading goes on.

Sequence numbers: an event from a file without its own ``seq`` gets its line number (its token
number in a word file) as ``seq``, so watching the same file again, or after a crash, applies no
line twice. Such line numbers are kept apart from the explicit seqs of the same file (the store
logs them under the source ``SOURCE#line``, see :class:`~beamfilter.io.sources.base.Received`):
a line without ``seq`` and another line with ``"seq": 0`` are two events. A file read without
``follow`` is read whole, and processed in ``seq`` order when every event carries its own ``seq``
(docs/filters.md); a followed file is processed in the order lines appear.
Events from standard input without a ``seq`` get one from the store (the next free number for the
source), since a pipe cannot be told apart from the next one.

Log rotation. Line numbers only name a line together with the file they are in, so a file source
tells the files that come one after the other at the same path apart by an *incarnation* id: a
hash of the file's device and inode numbers and of its first line that holds an event or a
rejected input (comments, blank lines and a CSV header do not count). The id is part of the key
of every numbered event (``SOURCE#line@ID``) and of every rejected line, so a restart that reads
the same file again finds its lines logged, and the file that replaced it after a rotation is
new. A followed file notices a rotation when it has read everything and the path names another
file (``logrotate``'s default: the old one renamed, a new one created) or a shorter one
(``copytruncate``): it reads the old file to its end (an unfinished last line counts as a line)
and goes on with the new one from its first line. Truncated in place, a file keeps its inode, so
if its new first line is the old one's to the byte (no ``t``, no ``seq``) it is taken for the old
file: its lines alike to the old ones count as duplicates and the others are rejected as ``line
reused`` (see :meth:`~beamfilter.live.store.Store.write`); and a file copied or edited into a new
inode is a new incarnation. Events with a ``seq`` of their own are keyed by it and need none of
this.

Resuming. A followed file tells the watcher, with every batch, the byte offset after its last
complete line in the file's incarnation (:meth:`FileSource.position`); the watcher stores it in
the same transaction as the batch. After a restart the source reads the file's first line with
an item, and when it is the same incarnation (and the file is not shorter than the offset) it
goes on from the offset, with its line and token numbering and the parser's state (format, CSV
header) as they were: a restart on a long file costs one line, not the whole file again.
"""

from __future__ import annotations

import hashlib
import os
import queue
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import BinaryIO

from beamfilter.errors import SourceError
from beamfilter.io.sources.base import Item, Received, Rejected, Source, now
from beamfilter.io.sources.lines import LineParser, _shown
from beamfilter.words import Alphabet

__all__ = ["FileSource", "LineParser", "StdinSource"]

_FOLLOW_SLEEP = 0.02
_CHUNK = 1 << 20  # bytes read per poll of a followed file: a long file comes in bounded bites
_PROBE_LINES = 10_000  # lines looked at, at most, for the first one with an item when resuming


class FileSource(Source):
    """A log file, read once or followed as it grows (``tail -f``).

    Parameters
    ----------
    path
        The file. In follow mode it may not exist yet; it is opened when it appears.
    follow
        Keep reading as lines are appended; the source never finishes by itself.
    format, alphabet
        As for :class:`LineParser`.
    name
        Source name for events without one; default ``file:`` and the absolute path.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     p = os.path.join(tmp, "log.jsonl")
    ...     _ = open(p, "w").write('{"label": "a", "dir": 1}\\nnot json\\n')
    ...     src = FileSource(p)
    ...     items = src.poll(0.1)
    ...     src.close()
    >>> [(type(i).__name__, i.position) for i in items], src.finished
    ([('Received', 'line 0'), ('Rejected', 'line 1')], True)
    """

    timed_arrivals = False  # lines come in bursts: only an event's own t is its time

    def __init__(self, path: str | os.PathLike[str], *, follow: bool = False,
                 format: str = "auto", alphabet: Alphabet | None = None,
                 name: str | None = None) -> None:
        self.path = Path(path)
        self.follow = follow
        self.name = name or f"file:{self.path.resolve()}"
        if not follow and not self.path.exists():
            raise SourceError(f"log file {str(self.path)!r} does not exist")
        self._format, self._alphabet = format, alphabet
        self.parser = self._new_parser()
        self.finished = False
        self._fh: BinaryIO | None = None
        self._buffer = b""
        self._lineno = 0
        self._lines = 0
        self._bytes = 0
        self._incarnation = ""  # set by the first line that gives an item
        self.rotations = 0
        self._resume_points: dict[str, dict[str, object]] = {}
        #: The offset a restart went on from (0: read from the start).
        self.resumed_at = 0

    def _new_parser(self) -> LineParser:
        return LineParser(self.name, self._format, alphabet=self._alphabet,
                          suffix_hint=self.path.name)

    def _open(self) -> bool:
        if self._fh is None:
            try:
                self._fh = self.path.open("rb")
            except FileNotFoundError:
                return False
            except OSError as exc:  # a directory, no permission: say so, and keep waiting
                self._error = f"cannot read {self.path}: {exc.strerror or exc}"
                return False
            self._error = None
            if self._resume_points:
                self._try_resume()
        return True

    _error: str | None = None

    @property
    def status(self) -> str | None:
        if self._error is not None:
            return self._error
        if self.follow and self._fh is None and not self.path.exists():
            return f"waiting for {self.path} to appear"
        return None

    def resume(self, positions: dict[str, dict[str, object]]) -> None:
        if self.follow:  # a file read once is read whole (and put in seq order)
            self._resume_points = dict(positions)

    def position(self) -> tuple[str, dict[str, object]] | None:
        if self._fh is None or not self._incarnation:
            return None
        return self._incarnation, {
            "offset": self._fh.tell() - len(self._buffer), "lineno": self._lineno,
            "tokens": self.parser._tokens, "format": self.parser.format,
            "header": self.parser._header}

    def _try_resume(self) -> None:
        """Go on from a stored offset if the open file is the incarnation it belongs to."""
        assert self._fh is not None
        points, self._resume_points = self._resume_points, {}
        probe = self._new_parser()
        for n in range(_PROBE_LINES):
            raw = self._fh.readline()
            if not raw.endswith(b"\n"):
                break  # the end, before any complete line with an item: nothing to skip
            line = raw.rstrip(b"\n").rstrip(b"\r")
            try:
                found = bool(probe.feed(line.decode("utf-8"), n, 0.0))
            except UnicodeDecodeError:
                found = True  # a rejected line is an item too
            if not found:
                continue
            point = points.get(self._identify(line))
            size = os.fstat(self._fh.fileno()).st_size
            if point is not None and _int(point.get("offset")) <= size:
                self._fh.seek(_int(point.get("offset")))
                self.resumed_at = self._fh.tell()
                self._lineno = _int(point.get("lineno"))
                self._incarnation = self._identify(line)
                self.parser.format = str(point.get("format") or self.parser.format)
                header = point.get("header")
                self.parser._header = ([str(h) for h in header] if isinstance(header, list)
                                       else None)
                self.parser._tokens = _int(point.get("tokens"))
                return
            break
        self._fh.seek(0)

    def poll(self, timeout: float) -> list[Item]:
        if self.finished:
            return []
        deadline = time.monotonic() + max(timeout, 0.0)
        while True:
            items = self._read_available()
            if items or not self.follow:
                if not self.follow:
                    self.finished = True
                    self.close()
                    if self.parser.numbered == 0:
                        items = _seq_order(items)
                return items
            left = deadline - time.monotonic()
            if left <= 0:
                return []
            time.sleep(min(_FOLLOW_SLEEP, left))

    def _read_available(self) -> list[Item]:
        if not self._open():
            return []
        assert self._fh is not None
        chunk = self._fh.read(_CHUNK) if self.follow else self._fh.read()
        if not chunk and self.follow:
            return self._rotate() if self._rotated() else []
        if not chunk and not self._buffer:
            return []
        self._bytes += len(chunk)
        lines = (self._buffer + chunk).split(b"\n")
        if self.follow:
            self._buffer = lines.pop()  # an unfinished last line waits for its newline
        else:
            self._buffer = b""
            if lines and lines[-1] == b"":
                lines.pop()
        return self._lines_items(lines)

    def _lines_items(self, lines: list[bytes]) -> list[Item]:
        at = now()
        out: list[Item] = []
        for raw in lines:
            n = self._lineno
            self._lineno += 1
            self._lines += 1
            try:
                text = raw.decode("utf-8").rstrip("\r")
            except UnicodeDecodeError as exc:
                items: list[Item] = [Rejected(
                    self.name, f"line {n}", _shown(raw.decode("utf-8", "replace")),
                    f"not UTF-8 (byte {exc.start})", at, replay_key=f"line {n}")]
            else:
                items = self.parser.feed(text, n, at)
            if items:
                if not self._incarnation:
                    self._incarnation = self._identify(raw.rstrip(b"\r"))
                out.extend(_in_incarnation(i, self._incarnation) for i in items)
        return out

    def _identify(self, first: bytes) -> str:
        """The incarnation id of the open file, whose first line with an item is ``first``."""
        assert self._fh is not None
        opened = os.fstat(self._fh.fileno())
        # the inode tells a new file from the old one even when their first lines are alike
        # (logrotate's default); truncated in place, only the first line can
        ident = f"{opened.st_dev}:{opened.st_ino}:".encode() + first
        return hashlib.sha1(ident).hexdigest()[:10]

    def _rotated(self) -> bool:
        """Whether the path now names another file than the open one, or a shorter one."""
        assert self._fh is not None
        try:
            named = os.stat(self.path)
        except OSError:  # moved away and not created again (yet): the open file is still it
            return False
        opened = os.fstat(self._fh.fileno())
        return ((named.st_dev, named.st_ino) != (opened.st_dev, opened.st_ino)
                or named.st_size < self._fh.tell())

    def _rotate(self) -> list[Item]:
        """Finish the open file and go on with the one at the path now, from its first line."""
        assert self._fh is not None
        last = [self._buffer] if self._buffer.strip() else []
        out = self._lines_items(last)  # the old file is complete: so is its last line
        self.close()
        self._buffer, self._lineno, self._incarnation = b"", 0, ""
        self.parser = self._new_parser()  # a CSV header or a sniffed format belongs to one file
        self.rotations += 1
        return out + self._read_available()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    @property
    def stats(self) -> dict[str, int]:
        return {"bytes": self._bytes, "lines": self._lines, "rotations": self.rotations}


def _int(value: object) -> int:
    """A stored number, or 0 when it is not one (a damaged position reads from the start)."""
    return value if isinstance(value, int) and value >= 0 else 0


def _in_incarnation(item: Item, incarnation: str) -> Item:
    """``item`` as read from the file ``incarnation``: its line-number key and replay key say so."""
    if isinstance(item, Received):
        return replace(item, incarnation=incarnation) if item.numbered else item
    if item.replay_key is None:
        return item
    return replace(item, replay_key=f"{item.replay_key}@{incarnation}")


def _seq_order(items: list[Item]) -> list[Item]:
    """A whole file in the order of docs/filters.md: by seq when every event carries its own."""
    events = [i for i in items if isinstance(i, Received)]
    ranked = sorted(events, key=lambda i: i.event.seq if i.event.seq is not None else 0)
    rejected = [i for i in items if isinstance(i, Rejected)]
    return [*ranked, *rejected]


class StdinSource(Source):
    """Standard input (or any binary stream) read line by line by a background thread.

    Events without a ``seq`` get one from the store, so piping the same log twice into one state
    file applies it twice; give events a ``seq`` (or use ``file:``) to make that idempotent.
    """

    timed_arrivals = False  # lines come in bursts: only an event's own t is its time

    def __init__(self, stream: BinaryIO | None = None, *, format: str = "auto",
                 alphabet: Alphabet | None = None, name: str = "stdin") -> None:
        self.name = name
        self.finished = False
        self.parser = LineParser(name, format, alphabet=alphabet, number_lines=False)
        self._stream = stream if stream is not None else sys.stdin.buffer
        self._lines: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._lineno = 0
        self._thread = threading.Thread(target=self._pump, name="beamfilter-stdin", daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        try:
            for raw in self._stream:
                self._lines.put(raw)
        except (OSError, ValueError):  # the stream was closed under us
            pass
        self._lines.put(None)

    def poll(self, timeout: float) -> list[Item]:
        if self.finished:
            return []
        out: list[Item] = []
        try:
            raw = self._lines.get(timeout=max(timeout, 0.0))
        except queue.Empty:
            return out
        while True:
            if raw is None:
                self.finished = True
                return out
            n = self._lineno
            self._lineno += 1
            at = now()
            try:
                text = raw.decode("utf-8").rstrip("\r\n")
            except UnicodeDecodeError as exc:
                out.append(Rejected(self.name, f"line {n}", _shown(raw.decode("utf-8", "replace")),
                                    f"not UTF-8 (byte {exc.start})", at))
            else:
                out.extend(self.parser.feed(text, n, at))
            try:
                raw = self._lines.get_nowait()
            except queue.Empty:
                return out

    @property
    def stats(self) -> dict[str, int]:
        return {"lines": self._lineno}
