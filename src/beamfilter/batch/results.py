"""The files a batch writes into its results folder (docs/batch.md):

- ``summary.csv``: one row per manifest row (bad rows too, with their error);
- ``summary.parquet``: the same, typed, with each site's occupancy over time as a nested column;
- ``occupancy.parquet``: one row per site, time bucket and region: was the region possible then;
- ``overview.html``: one page for people, with an occupancy strip per site;
- ``.parts/KEY.json``: each finished site, keyed by the digest of its inputs (``--resume``).

Every file is a function of the manifest and the inputs only (no clock, no host names), so a
batch that was killed and resumed writes the same bytes as one that ran through.
"""

from __future__ import annotations

import csv
import html
import io
import json
import os
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from beamfilter.batch.site import SiteResult
from beamfilter.live.counts import format_count

__all__ = ["SUMMARY_COLUMNS", "load_part", "save_part", "summary_csv", "write_results"]

#: The columns of summary.csv, in order (the first eight are the ones every batch has).
SUMMARY_COLUMNS = ("site", "events", "rejected", "consistent", "first_impossible", "final",
                   "sequences", "error", "row", "first_impossible_at", "answer",
                   "homotopy_classes", "winding", "rejected_samples", "notes", "key")
_PARTS = ".parts"


def _cell(result: SiteResult, column: str) -> str:
    value = getattr(result, column)
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if column == "final":
        return " ".join(value)
    if isinstance(value, tuple):
        return " | ".join(value)
    return str(value)


def summary_csv(results: Sequence[SiteResult]) -> str:
    """The text of summary.csv."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(SUMMARY_COLUMNS)
    for r in results:
        writer.writerow([_cell(r, c) for c in SUMMARY_COLUMNS])
    return out.getvalue()


def _write(path: Path, data: bytes) -> None:
    """Write a file whole or not at all (a kill mid-write leaves the old one)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def save_part(out_dir: Path, result: SiteResult) -> None:
    """Keep a finished site under its key, for ``--resume``."""
    parts = out_dir / _PARTS
    parts.mkdir(parents=True, exist_ok=True)
    _write(parts / f"{result.key}.json", json.dumps(result.to_json()).encode())


def load_part(out_dir: Path, key: str) -> SiteResult | None:
    """The site finished under ``key`` by an earlier run, if any (a damaged file is ignored)."""
    path = out_dir / _PARTS / f"{key}.json"
    try:
        doc = json.loads(path.read_text())
        result = SiteResult.from_json(doc)
    except (OSError, ValueError, TypeError):
        return None
    return result if result.key == key and result.error is None else None


def write_results(out_dir: Path, results: Sequence[SiteResult], *,
                  bucket: float, title: str) -> list[Path]:
    """Write summary.csv, summary.parquet, occupancy.parquet and overview.html."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    target = out_dir / "summary.csv"
    _write(target, summary_csv(results).encode())
    written.append(target)
    written.extend(_parquet(out_dir, results, bucket))
    target = out_dir / "overview.html"
    _write(target, overview_html(results, title=title, bucket=bucket).encode())
    written.append(target)
    return written


def _parquet(out_dir: Path, results: Sequence[SiteResult], bucket: float) -> list[Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    stamp = pa.timestamp("s", tz="UTC")
    occ_type = pa.list_(pa.struct([("bucket", stamp), ("possible", pa.list_(pa.string()))]))
    schema = pa.schema([
        ("site", pa.string()), ("events", pa.int64()), ("rejected", pa.int64()),
        ("consistent", pa.bool_()), ("first_impossible", pa.int64()),
        ("final", pa.list_(pa.string())), ("sequences", pa.string()), ("error", pa.string()),
        ("row", pa.int64()), ("first_impossible_at", pa.string()), ("answer", pa.string()),
        ("homotopy_classes", pa.string()), ("winding", pa.string()),
        ("rejected_samples", pa.list_(pa.string())), ("notes", pa.list_(pa.string())),
        ("key", pa.string()), ("occupancy", occ_type),
    ])
    columns: dict[str, list[Any]] = {name: [] for name in schema.names}
    flat: dict[str, list[Any]] = {"site": [], "row": [], "bucket": [], "region": [],
                                  "possible": []}
    for r in results:
        for name in SUMMARY_COLUMNS:
            value = getattr(r, name)
            columns[name].append(list(value) if isinstance(value, tuple) else value)
        columns["occupancy"].append([{"bucket": b, "possible": list(ids)}
                                     for b, ids in r.occupancy])
        for b, ids in r.occupancy:
            possible = set(ids)
            for region in r.regions:
                flat["site"].append(r.site)
                flat["row"].append(r.row)
                flat["bucket"].append(b)
                flat["region"].append(region)
                flat["possible"].append(region in possible)
    summary = pa.table(columns, schema=schema)
    occupancy = pa.table(flat, schema=pa.schema([
        ("site", pa.string()), ("row", pa.int64()), ("bucket", stamp), ("region", pa.string()),
        ("possible", pa.bool_())]))
    meta = {b"beamfilter.bucket_seconds": str(bucket).encode()}
    paths = []
    for name, table in (("summary.parquet", summary), ("occupancy.parquet", occupancy)):
        target = out_dir / name
        sink = pa.BufferOutputStream()
        pq.write_table(table.replace_schema_metadata(meta), sink)
        _write(target, sink.getvalue().to_pybytes())
        paths.append(target)
    return paths


# --------------------------------------------------------------------------------------------
# The overview page

_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:24px;color:#222}
h1{font-size:20px;margin:0 0 4px}
.totals span{display:inline-block;margin:8px 18px 8px 0}
.totals b{font-size:20px}
table{border-collapse:collapse;width:100%}
th,td{padding:4px 8px;border-bottom:1px solid #ddd;text-align:left;vertical-align:top}
th{background:#f4f4f4;font-weight:600}
td.n{text-align:right;font-variant-numeric:tabular-nums}
.ok{color:#1a7f37;font-weight:600}.bad{color:#b35900;font-weight:600}
.err{color:#c62828;font-weight:600}
.muted{color:#777}
svg{display:block}
"""


def _status(r: SiteResult) -> str:
    if r.error is not None:
        return '<span class="err">failed</span>'
    if r.consistent:
        return '<span class="ok">consistent</span>'
    return '<span class="bad">impossible</span>'


def _strip(r: SiteResult, width: int = 260, row_height: int = 7) -> str:
    """Regions (rows, labelled) by time buckets (columns): blue where the region was possible."""
    if not r.occupancy or not r.regions:
        return '<span class="muted">—</span>'
    n = len(r.occupancy)
    left = 26  # room for the region ids
    cell = width / n
    height = row_height * len(r.regions)
    index = {reg: i for i, reg in enumerate(r.regions)}
    rects = []
    for j, (_, ids) in enumerate(r.occupancy):
        for reg in ids:
            i = index.get(reg)
            if i is not None:
                rects.append(f'<rect x="{left + j * cell:.2f}" y="{i * row_height}" '
                             f'width="{max(cell, 0.6):.2f}" height="{row_height - 1}"/>')
    names = "".join(f'<text x="0" y="{(i + 1) * row_height - 1}">{html.escape(reg)}</text>'
                    for i, reg in enumerate(r.regions)) if len(r.regions) <= 16 else ""
    first = datetime.fromtimestamp(r.occupancy[0][0], UTC).strftime("%Y-%m-%d %H:%M")
    last = datetime.fromtimestamp(r.occupancy[-1][0], UTC).strftime("%Y-%m-%d %H:%M")
    label = f"{len(r.regions)} regions × {n} buckets, {first} to {last} UTC"
    return (f'<svg width="{left + width}" height="{height + 12}" role="img" '
            f'aria-label="{label}"><title>{label}</title>'
            f'<g font-size="{row_height}px" fill="#555">{names}</g>'
            f'<rect x="{left}" width="{width}" height="{height}" fill="#f1f3f8"/>'
            f'<g fill="#3b5bdb">{"".join(rects)}</g>'
            f'<text x="{left}" y="{height + 10}" font-size="9px" fill="#777">{first}</text>'
            f'<text x="{left + width}" y="{height + 10}" font-size="9px" fill="#777" '
            f'text-anchor="end">{last}</text></svg>')


def overview_html(results: Sequence[SiteResult], *, title: str, bucket: float) -> str:
    """One self-contained page: totals, then a row per site with its occupancy strip."""
    esc = html.escape
    ok = sum(1 for r in results if r.error is None and r.consistent)
    impossible = sum(1 for r in results if r.error is None and r.consistent is False)
    failed = sum(1 for r in results if r.error is not None)
    events = sum(r.events for r in results)
    rejected = sum(r.rejected for r in results)
    rows = []
    for r in results:
        first = "" if r.first_impossible is None else (
            f"{r.first_impossible + 1}" + (f" <span class='muted'>({esc(r.first_impossible_at)})"
                                           "</span>" if r.first_impossible_at else ""))
        detail = esc(r.error) if r.error else esc(" | ".join(r.notes))
        if r.rejected_samples:
            detail += "<br><span class='muted'>" + "<br>".join(
                esc(s) for s in r.rejected_samples) + "</span>"
        rows.append(
            f"<tr><td class='n'>{r.row}</td><td>{esc(r.site)}</td><td>{_status(r)}</td>"
            f"<td class='n'>{r.events:,}</td><td class='n'>{r.rejected:,}</td>"
            f"<td class='n'>{first}</td><td>{esc(' '.join(r.final)) or '—'}</td>"
            f"<td class='n'>{esc(format_count(r.sequences))}</td>"
            f"<td>{_strip(r)}</td><td>{detail}</td></tr>")
    hours = bucket / 3600
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>
<style>{_CSS}</style></head><body>
<h1>{esc(title)}</h1>
<div class="muted">beamfilter batch: the region filter over each site's logs
(docs/batch.md). Step numbers count observations from 1.</div>
<div class="totals"><span><b>{len(results)}</b> rows</span>
<span class="ok"><b>{ok}</b> consistent</span><span class="bad"><b>{impossible}</b>
impossible</span><span class="err"><b>{failed}</b> failed</span>
<span><b>{events:,}</b> events</span><span><b>{rejected:,}</b> rejected lines</span></div>
<table><thead><tr><th>row</th><th>site</th><th>status</th><th>events</th><th>rejected</th>
<th>first impossible step</th><th>final possible regions</th><th>region sequences</th>
<th>possible regions over time ({hours:g} h buckets, UTC)</th><th>notes</th></tr></thead>
<tbody>
{chr(10).join(rows)}
</tbody></table></body></html>
"""
