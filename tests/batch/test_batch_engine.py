"""A fleet on a two-worker cluster: every result equals the serial one, long logs go in pieces,
bad rows and unreadable logs are reported and the rest finishes, --resume gives the same files."""

from __future__ import annotations

import csv
import json
import random
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
from batch_helpers import PLANS, comparable, dask_client  # noqa: F401  (fixture 'client')

from beamfilter.batch.engine import run_batch
from beamfilter.batch.fleet import make_fleet, random_walk, write_log
from beamfilter.batch.manifest import read_manifest
from beamfilter.batch.reading import file_digest
from beamfilter.batch.site import Options, compute_site
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.plan import Plan

OPTIONS = Options(bucket=600.0, piece_bytes=40_000)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Nine ordinary sites, two long logs (one JSON Lines, one CSV with shuffled seq), a site
    with bad lines, a missing log and a bad row."""
    root = tmp_path_factory.mktemp("fleet")
    make_fleet(root, PLANS, 9, 1500, seed=3, suffix=".jsonl")
    plan = Plan.load(PLANS[0])
    g = plan.graph
    _, word = random_walk(g, 12_000, seed=5)
    # an observation that makes the word impossible there: the failure is in a late piece
    word = next(w for y in g.alphabet
                if not RegionFilter(g).run(w := [*word[:9_000], y, *word[9_000:]]).consistent)
    write_log(root / "logs" / "long.jsonl", word, plan.alphabet, spacing=2.0)
    _, word = random_walk(g, 6_000, seed=6)
    write_log(root / "logs" / "long.csv", word, plan.alphabet, seq=True)
    lines = (root / "logs" / "long.csv").read_text().splitlines()
    body = lines[1:]
    part = body[2000:2100]
    random.Random(1).shuffle(part)  # seq out of file order within a piece: sorted there
    body[2000:2100] = part
    body[10], body[-10] = body[-10], body[10]  # and across pieces: the log is read whole
    (root / "logs" / "long.csv").write_text("\n".join([lines[0], *body]) + "\n")
    dirty = (root / "logs" / "site0001.jsonl").read_text().splitlines()
    dirty.insert(3, "{broken")
    (root / "logs" / "dirty.jsonl").write_text("\n".join(dirty) + "\n")
    with (root / "manifest.csv").open("a", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["long", PLANS[0], "logs/long.jsonl"])
        w.writerow(["shuffled", PLANS[0], "logs/long.csv"])
        w.writerow(["dirty", PLANS[1], "logs/dirty.jsonl"])
        w.writerow(["gone", PLANS[0], "logs/nothing-here.jsonl"])
        w.writerow(["", PLANS[0], "logs/site0000.jsonl"])
    return root


def serial(manifest: Path) -> dict[int, Any]:
    """The library, one site after the other in this process."""
    out = {}
    for site in read_manifest(manifest).sites:
        digest = file_digest(site.environment)
        out[site.row] = compute_site(site, "", digest, OPTIONS)
    return out


def test_every_result_equals_the_serial_one(client: Any, fleet: Path, tmp_path: Path) -> None:
    report = run_batch(fleet / "manifest.csv", tmp_path / "out", client=client, options=OPTIONS)
    expected = serial(fleet / "manifest.csv")
    by_row = {r.row: r for r in report.results}
    assert set(by_row) == {*expected, 15}  # row 15 is the bad one
    for row, want in expected.items():
        got = by_row[row]
        assert comparable(got) == comparable(want)
        assert bool(got.key) == (want.error is None)
    long = next(r for r in report.results if r.site == "long")
    assert long.pieces > 2 and long.consistent is False and long.first_impossible is not None
    assert long.first_impossible >= 8_999
    assert long.first_impossible_at == f"long.jsonl:{long.first_impossible + 1}"
    shuffled = next(r for r in report.results if r.site == "shuffled")
    assert any("read whole" in n for n in shuffled.notes)
    dirty = next(r for r in report.results if r.site == "dirty")
    assert dirty.rejected == 1 and dirty.rejected_samples[0].startswith("dirty.jsonl:4:")
    gone = next(r for r in report.results if r.site == "gone")
    assert gone.error is not None and "nothing-here.jsonl" in gone.error
    assert [(b.row, b.problem) for b in report.bad_rows] == [(15, "no 'site'")]
    ok = [r for r in report.results if r.error is None]
    assert len(ok) == 12 and all(r.consistent is not None for r in ok)


def test_result_files(client: Any, fleet: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    report = run_batch(fleet / "manifest.csv", out, client=client, options=OPTIONS)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [int(r["row"]) for r in rows] == [r.row for r in report.results]
    assert list(rows[0])[:8] == ["site", "events", "rejected", "consistent", "first_impossible",
                                 "final", "sequences", "error"]
    for r, res in zip(rows, report.results, strict=True):
        assert r["final"] == " ".join(res.final)
        assert r["sequences"] == (res.sequences or "")
        assert r["consistent"] == {True: "true", False: "false", None: ""}[res.consistent]
    table = pq.read_table(out / "summary.parquet")
    assert table.column("site").to_pylist() == [r.site for r in report.results]
    assert table.column("first_impossible").to_pylist() == \
        [r.first_impossible for r in report.results]
    occ = pq.read_table(out / "occupancy.parquet").to_pylist()
    first = report.results[0]
    mine = [o for o in occ if o["row"] == first.row]
    assert len(mine) == len(first.occupancy) * len(first.regions)
    b0, ids0 = first.occupancy[0]
    assert {o["region"] for o in mine if o["possible"] and
            int(o["bucket"].timestamp()) == b0} == set(ids0)
    page = (out / "overview.html").read_text()
    assert "<svg" in page and "nothing-here.jsonl" in page and "manifest row 15" in page


def test_resume_reuses_finished_sites_and_writes_the_same_files(
        client: Any, fleet: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = run_batch(fleet / "manifest.csv", out, client=client, options=OPTIONS)
    files = {p.name: p.read_bytes() for p in first.files}
    parts = sorted((out / ".parts").glob("*.json"))
    assert len(parts) == 12  # every site that did not fail
    for p in parts[::2]:  # as if the batch had been killed before these
        p.unlink()
    again = run_batch(fleet / "manifest.csv", out, client=client, options=OPTIONS, resume=True)
    assert again.resumed == 6 and again.computed == 6  # the missing log fails before a task
    assert {p.name: p.read_bytes() for p in again.files} == files
    # other options are other inputs: nothing is reused
    other = run_batch(fleet / "manifest.csv", out, client=client, resume=True,
                      options=Options(bucket=60.0, piece_bytes=OPTIONS.piece_bytes))
    assert other.resumed == 0


def test_a_manifest_in_every_format_gives_the_same_sites(fleet: Path, tmp_path: Path) -> None:
    import pyarrow as pa

    rows = list(csv.DictReader((fleet / "manifest.csv").open()))
    (fleet / "manifest.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    pq.write_table(pa.Table.from_pylist(rows), fleet / "manifest.parquet")
    a = read_manifest(fleet / "manifest.csv")
    b = read_manifest(fleet / "manifest.jsonl")
    c = read_manifest(fleet / "manifest.parquet")
    assert [s.logs for s in a.sites] == [s.logs for s in b.sites] == [s.logs for s in c.sites]
    # rows are numbered as a person counts them: CSV lines (header first), records otherwise
    assert [s.row - 1 for s in a.sites] == [s.row for s in b.sites] == [s.row for s in c.sites]
    assert [x.problem for x in a.bad] == [x.problem for x in b.bad] == ["no 'site'"]
