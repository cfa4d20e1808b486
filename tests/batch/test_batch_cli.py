"""`beamfilter batch`: outputs and exit codes on the shipped example, bad usage, and a batch
killed mid-way (the whole process group) then resumed gives the same files."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from batch_helpers import EXAMPLES, PLANS, dask_client  # noqa: F401  (fixture 'client')
from typer.testing import CliRunner

from beamfilter.batch.engine import run_batch
from beamfilter.batch.fleet import make_fleet
from beamfilter.cli import app

runner = CliRunner()
BEAMFILTER = Path(sys.executable).parent / "beamfilter"


def test_example_manifest_json_and_files(tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    shutil.copytree(EXAMPLES, tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["batch", "examples/batch/manifest.csv", "-o", "out",
                              "--workers", "1", "--winding", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["rows"] == 5 and doc["failed"] == 0 and doc["bad_rows"] == []
    sites = {s["site"]: s for s in doc["sites"]}
    assert sites["care-home-south"]["consistent"] is False
    assert sites["care-home-south"]["first_impossible_at"] == "south-2026-06-02.csv:2"
    assert sites["lab"]["answer"] == "{False}"
    assert json.loads(sites["garage"]["winding"]) == [{"o1": 1, "o2": 1, "o3": 0}]
    for name in ("summary.csv", "summary.parquet", "occupancy.parquet", "overview.html"):
        assert (tmp_path / "out" / name).is_file()
        assert f"wrote out/{name}" in res.stderr


def test_bad_rows_and_missing_logs_are_reported_and_the_rest_runs(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["batch", str(EXAMPLES / "batch" / "messy.csv"), "-o", "out",
                              "--workers", "1"])
    assert res.exit_code == 1, res.output
    assert "skipped manifest row 3: 'bodies' must be a whole number" in res.stderr
    assert "skipped manifest row 5: no 'site'" in res.stderr
    assert "site shop-east (row 4) failed:" in res.stderr and "east.jsonl" in res.stderr
    rows = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[1].startswith("shop-north,400,0,true,")
    assert "east.jsonl" in rows[3] and "Traceback" not in res.output


def test_bad_usage_and_bad_input(tmp_path: Path) -> None:
    res = runner.invoke(app, ["batch", str(EXAMPLES / "batch" / "manifest.csv"),
                              "--bucket", "soon"])
    assert res.exit_code == 2 and "duration" in res.output
    res = runner.invoke(app, ["batch", str(tmp_path / "none.csv")])
    assert res.exit_code == 1 and "does not exist" in res.stderr
    (tmp_path / "m.csv").write_text("name,plan\nx,y\n")
    res = runner.invoke(app, ["batch", str(tmp_path / "m.csv")])
    assert res.exit_code == 1 and "'site'" in res.stderr and "Traceback" not in res.output
    res = runner.invoke(app, ["batch", str(tmp_path / "m.csv"), "--scheduler", "tcp://x:1",
                              "--workers", "2"])
    assert res.exit_code == 2


@pytest.mark.slow
def test_resume_after_the_batch_was_killed(tmp_path: Path, client: Any) -> None:
    make_fleet(tmp_path / "fleet", PLANS, 8, 6_000, seed=4)
    manifest = tmp_path / "fleet" / "manifest.csv"
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BEAMFILTER), "batch", str(manifest), "-o", str(out),
                             "--workers", "1"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((out / ".parts").glob("*.json"))) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver, its cluster and its workers
        proc.wait(timeout=30)
    kept = len(list((out / ".parts").glob("*.json")))
    assert 2 <= kept < 8, "the batch was to be killed mid-way"
    assert not (out / "summary.csv").exists()
    res = subprocess.run([str(BEAMFILTER), "batch", str(manifest), "-o", str(out),
                          "--workers", "1", "--resume", "--json"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["resumed"] >= kept and doc["resumed"] + doc["computed"] == 8
    fresh = run_batch(manifest, tmp_path / "fresh", client=client)
    for path in fresh.files:
        assert (out / path.name).read_bytes() == path.read_bytes(), path.name
