"""What keeps a state file safe: one writer per file, bounded rejected input, clear errors.

- :func:`lock` takes an exclusive ``flock`` on the database file itself: on what the file is (its
  inode), not its name, so a second watcher that reaches the file through a symlink or a
  hardlink is refused too.
- :func:`bounded` and :func:`bounded_rejected` cut what is kept of a rejected input to a prefix,
  its length and a digest.
- :func:`damaged` words an SQLite error on a state file as one line that says what to do.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import sqlite3
from dataclasses import replace
from pathlib import Path

from beamfilter.errors import StateFileError
from beamfilter.io.sources.base import Rejected

__all__ = ["RAW_LIMIT", "REASON_LIMIT", "bounded", "bounded_rejected", "damaged",
           "fingerprint", "lock"]

#: What is kept of a rejected input's text and reason: a prefix (plus the length and a digest
#: of the whole when it is cut), so that a flood of huge messages cannot grow the file, the
#: dashboard or the watcher's memory.
RAW_LIMIT = 200
REASON_LIMIT = 300

def lock(path: Path) -> int:
    """Hold an exclusive lock on the database file itself while it is open for writing: two
    watchers on one state file would interleave two filters' events. The lock is on the file
    (its inode), not its name, so a symlink or a hardlink to it is the same file. The kernel
    drops the lock when the process dies, also by ``kill -9``. (``flock`` locks are apart from
    the POSIX locks SQLite takes on the same file: neither disturbs the other.)"""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except IsADirectoryError:
        raise StateFileError(f"{path}: is a directory; --state wants a file in it, such as "
                             f"{path / 'run.sqlite'}") from None
    except FileNotFoundError:
        raise StateFileError(f"{path}: the folder {str(path.parent)!r} does not exist; create "
                             "it first or choose another --state file") from None
    except OSError as exc:
        raise StateFileError(f"{path}: cannot open the state file for writing "
                             f"({exc.strerror or exc}); choose a writable place") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _lock_holder(fd)
        os.close(fd)
        raise StateFileError(f"{path}: the state file is in use by {holder} (a lock on the file "
                             "itself, whatever path names it); stop that watcher or use another "
                             "--state file") from None
    return fd


def _lock_holder(fd: int) -> str:
    """``pid N`` of the process whose ``flock`` holds the file of ``fd`` (Linux's /proc/locks
    names it by device and inode), else ``another watcher``."""
    st = os.fstat(fd)
    ident = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    with contextlib.suppress(OSError):
        for line in Path("/proc/locks").read_text().splitlines():
            parts = line.split()
            if len(parts) > 5 and parts[1] == "FLOCK" and parts[5] == ident:
                return f"pid {parts[4]}"
    return "another watcher"


def bounded(text: str, limit: int = RAW_LIMIT) -> str:
    """``text`` cut to ``limit`` characters, with its length and a digest when it was longer.

    Examples
    --------
    >>> bounded("abc")
    'abc'
    >>> bounded("x" * 1000, 10)
    'xxxxxxxxxx… (1000 characters, sha256 44f8354494a5ba03)'
    """
    if len(text) <= limit:
        return text
    digest = hashlib.sha256(text.encode("utf-8", "replace")).hexdigest()[:16]
    return f"{text[:limit]}… ({len(text)} characters, sha256 {digest})"


def bounded_rejected(r: Rejected) -> Rejected:
    """``r`` with its source, text and reason bounded (see :func:`bounded`)."""
    if (len(r.raw) <= RAW_LIMIT and len(r.reason) <= REASON_LIMIT
            and len(r.source) <= RAW_LIMIT and len(r.position) <= RAW_LIMIT):
        return r
    return replace(r, source=bounded(r.source), raw=bounded(r.raw),
                   reason=bounded(r.reason, REASON_LIMIT), position=bounded(r.position),
                   replay_key=None if r.replay_key is None else bounded(r.replay_key))


def fingerprint(text: str) -> str:
    """A short stable digest of a text (the environment's GeoJSON, settings).

    Examples
    --------
    >>> fingerprint("abc")
    'ba7816bf8f01cfea'
    """
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def damaged(path: Path | None, exc: sqlite3.Error) -> StateFileError:
    """The one-line error for an SQLite error on a state file: what it is and what to do."""
    name = getattr(exc, "sqlite_errorname", "")
    where = path or "in-memory store"
    if name == "SQLITE_NOTADB":
        return StateFileError(f"{where}: not a beamfilter state file ({exc})")
    if name in ("SQLITE_CORRUPT", "SQLITE_CORRUPT_INDEX") or "malformed" in str(exc):
        return StateFileError(f"{where}: the state file is damaged ({exc}); see what is wrong "
                              f"with 'beamfilter state {where} --check' and save the readable "
                              f"events with 'beamfilter state {where} --salvage NEW.sqlite'")
    if name.startswith(("SQLITE_CANTOPEN", "SQLITE_READONLY")):
        return StateFileError(f"{where}: cannot open the state file ({exc}); a file in WAL mode "
                              "needs a writable folder even to be read: copy it (with its -wal "
                              "file) somewhere writable")
    return StateFileError(f"{where}: cannot use the state file ({exc})")
