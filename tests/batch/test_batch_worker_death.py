"""A worker process killed in the middle of a batch: Dask runs its tasks again elsewhere and the
results are complete and the same as the serial ones."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from batch_helpers import PLANS, comparable

from beamfilter.batch.engine import local_client, run_batch
from beamfilter.batch.fleet import make_fleet
from beamfilter.batch.manifest import read_manifest
from beamfilter.batch.reading import file_digest
from beamfilter.batch.site import Options, SiteResult, compute_site, decompositions


@pytest.mark.slow
def test_a_killed_worker_changes_nothing(tmp_path: Path) -> None:
    make_fleet(tmp_path, PLANS, 8, 5000, seed=8)
    client = local_client(2, processes=True, dashboard=None)
    try:
        pids = client.run(os.getpid)
        assert len(pids) == 2
        victim = sorted(pids.values())[0]
        seen: list[SiteResult] = []

        def on_result(result: SiteResult) -> None:
            seen.append(result)
            if len(seen) == 2:  # mid-batch: most sites are still queued or running
                os.kill(victim, signal.SIGKILL)

        report = run_batch(tmp_path / "manifest.csv", tmp_path / "out", client=client,
                           on_result=on_result)
        # each worker decomposed each plan at most once (the restarted one starts afresh)
        per_worker = client.run(decompositions)
        after = set(client.run(os.getpid).values())
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert victim not in after  # it was killed (and its nanny started another)
    assert all(n <= len(PLANS) for n in per_worker.values())
    assert len(report.results) == 8 and not report.failed
    for site in read_manifest(tmp_path / "manifest.csv").sites:
        want = compute_site(site, "", file_digest(site.environment), Options())
        got = next(r for r in report.results if r.row == site.row)
        assert comparable(got) == comparable(want)
