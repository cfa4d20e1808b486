"""The batch manifest: one row per site (or per site and day), as CSV, JSON Lines or Parquet.

Columns (docs/batch.md):

- ``site`` (required): a name for the site; several rows may share it (one row per day, say),
  each row is then its own job and its own line of the results.
- ``environment`` (required): the plan file (GeoJSON), relative to the manifest's folder.
- ``log`` (required): a log file or a glob, several separated by ``;``, read in that order (a
  glob's files in sorted order), relative to the manifest's folder.
- ``start`` (optional): the start region id (``r3``) or a start point ``x,y``.
- ``initial`` (optional): without ``bodies``, the possible start regions ``r1,r2``; with
  ``bodies``, the initial state as ``beamfilter bodies --initial`` takes it.
- ``bodies`` (optional): the number of bodies (unlabelled), as ``beamfilter bodies --bodies``.
- ``question`` (optional): with ``bodies``, as ``beamfilter bodies --question`` takes it.

Rows are numbered from 1 as a person counts them in the file: the line number in a CSV file
(the header is line 1, so the first site is row 2, as a spreadsheet shows it) or a JSON Lines
file, the record number in a Parquet file. A bad row becomes a :class:`BadRow` naming its row
and what is wrong; the other rows go on.
"""

from __future__ import annotations

import csv
import glob
import io
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from beamfilter.errors import ManifestError

__all__ = ["COLUMNS", "BadRow", "Manifest", "Site", "read_manifest"]

#: The columns a manifest may have (others are ignored).
COLUMNS = ("site", "environment", "log", "start", "initial", "bodies", "question")
_REQUIRED = ("site", "environment", "log")


@dataclass(frozen=True)
class Site:
    """One job of a batch: a row of the manifest with its paths resolved.

    ``logs`` are the log files in reading order (globs expanded); a glob that matches nothing
    stays as written, so that reading it fails with a message naming it.
    """

    row: int
    site: str
    environment: Path
    logs: tuple[Path, ...]
    start: str | None = None
    initial: str | None = None
    bodies: int | None = None
    question: str | None = None


@dataclass(frozen=True)
class BadRow:
    """A manifest row that is not a job: its row number, its site if it has one, the problem."""

    row: int
    site: str | None
    problem: str

    def __str__(self) -> str:
        return f"manifest row {self.row}: {self.problem}"


@dataclass(frozen=True)
class Manifest:
    """The rows of a manifest: the jobs and the bad rows, each in file order."""

    path: Path
    sites: tuple[Site, ...]
    bad: tuple[BadRow, ...]


def read_manifest(path: str | Path) -> Manifest:
    """Read a manifest (``.csv``, ``.jsonl``/``.json``/``.ndjson`` or ``.parquet``).

    Raises
    ------
    ManifestError
        If the file is missing, its format is unknown or it has no header. Bad rows never
        raise: they are returned in :attr:`Manifest.bad`.

    Examples
    --------
    >>> m = read_manifest("examples/batch/messy.csv")
    >>> [(s.row, s.site, s.logs[0].name) for s in m.sites]
    [(2, 'shop-north', 'north-day1.jsonl'), (4, 'shop-east', 'east.jsonl')]
    >>> for bad in m.bad:
    ...     print(bad)
    manifest row 3: 'bodies' must be a whole number of at least 1, got 'two'
    manifest row 5: no 'site'

    """
    p = Path(path)
    if not p.is_file():
        raise ManifestError(f"manifest {str(p)!r} does not exist")
    suffix = p.suffix.lower()
    if suffix == ".csv":
        records = _csv_records(p)
    elif suffix in (".jsonl", ".json", ".ndjson"):
        records = _jsonl_records(p)
    elif suffix in (".parquet", ".pq"):
        records = _parquet_records(p)
    else:
        raise ManifestError(f"manifest {str(p)!r}: unknown format {suffix!r} "
                            "(use .csv, .jsonl or .parquet)")
    sites: list[Site] = []
    bad: list[BadRow] = []
    base = p.resolve().parent
    for row, record in records:
        if isinstance(record, str):
            bad.append(BadRow(row, None, record))
            continue
        try:
            sites.append(_site(row, record, base))
        except ValueError as exc:
            name = record.get("site")
            bad.append(BadRow(row, name if isinstance(name, str) and name else None, str(exc)))
    return Manifest(p, tuple(sites), tuple(bad))


_Record = tuple[int, Mapping[str, Any] | str]


def _text(data: bytes, p: Path) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ManifestError(f"manifest {str(p)!r} is not UTF-8 text (byte {exc.start})") from None
    return text[1:] if text.startswith("\ufeff") else text


def _csv_records(p: Path) -> Iterator[_Record]:
    reader = csv.reader(io.StringIO(_text(p.read_bytes(), p)))
    header: list[str] | None = None
    for cells in reader:
        if not any(c.strip() for c in cells):
            continue
        if header is None:
            header = [c.strip().lower() for c in cells]
            missing = [c for c in _REQUIRED if c not in header]
            if missing:
                raise ManifestError(f"manifest {str(p)!r}: the header has no "
                                    f"{', '.join(repr(c) for c in missing)} column")
            continue
        if len(cells) > len(header):
            yield reader.line_num, f"{len(cells)} cells but the header has {len(header)}"
            continue
        yield reader.line_num, {h: c for h, c in zip(header, cells, strict=False)}
    if header is None:
        raise ManifestError(f"manifest {str(p)!r} is empty (no header)")


def _jsonl_records(p: Path) -> Iterator[_Record]:
    for i, line in enumerate(_text(p.read_bytes(), p).splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        try:
            obj = json.loads(stripped)
        except (json.JSONDecodeError, RecursionError, ValueError):
            yield i, "not valid JSON"
            continue
        yield (i, obj) if isinstance(obj, dict) else (i, "a row must be a JSON object")


def _parquet_records(p: Path) -> Iterator[_Record]:
    try:
        import pyarrow.parquet as pq

        table = pq.read_table(p)
    except ImportError:
        raise ManifestError("reading a Parquet manifest needs pyarrow: "
                            "pip install 'beamfilter[batch]'") from None
    except Exception as exc:  # pyarrow raises its own ArrowInvalid / OSError kinds
        raise ManifestError(f"manifest {str(p)!r} is not a readable Parquet file ({exc})") from None
    missing = [c for c in _REQUIRED if c not in table.column_names]
    if missing:
        raise ManifestError(f"manifest {str(p)!r} has no "
                            f"{', '.join(repr(c) for c in missing)} column")
    yield from enumerate(table.to_pylist(), start=1)


def _cell(record: Mapping[str, Any], name: str) -> str | None:
    value = record.get(name)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise ManifestError(f"{name!r} must be text, got {json.dumps(value, default=str)}")
    text = str(value).strip()
    return text or None


def _site(row: int, record: Mapping[str, Any], base: Path) -> Site:
    cells = {name: _cell(record, name) for name in COLUMNS}
    for name in _REQUIRED:
        if cells[name] is None:
            raise ManifestError(f"no {name!r}")
    bodies = None
    if cells["bodies"] is not None:
        text = cells["bodies"]
        try:
            bodies = int(float(text)) if float(text).is_integer() else 0
        except ValueError:
            bodies = 0
        if bodies < 1:
            raise ManifestError(f"'bodies' must be a whole number of at least 1, got {text!r}")
    if cells["question"] is not None and bodies is None:
        raise ManifestError("'question' needs 'bodies'")
    if cells["start"] is not None and bodies is not None:
        raise ManifestError("'start' is for one body; with 'bodies' give 'initial'")
    if cells["start"] is not None and cells["initial"] is not None:
        raise ManifestError("give at most one of 'start' and 'initial'")
    assert cells["site"] is not None and cells["environment"] is not None
    assert cells["log"] is not None
    return Site(row, cells["site"], base / cells["environment"], _logs(cells["log"], base),
                cells["start"], cells["initial"], bodies, cells["question"])


def _logs(spec: str, base: Path) -> tuple[Path, ...]:
    out: list[Path] = []
    for part in (s.strip() for s in spec.split(";")):
        if not part:
            continue
        pattern = str(base / part)
        if glob.has_magic(part):
            matches = sorted(glob.glob(pattern))
            out.extend(Path(m) for m in matches) if matches else out.append(Path(pattern))
        else:
            out.append(Path(pattern))
    if not out:
        raise ManifestError("'log' names no file")
    return tuple(out)
