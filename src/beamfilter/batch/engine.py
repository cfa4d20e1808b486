"""Running a manifest on Dask (``dask.distributed``): the embedded cluster or a given one.

:func:`run_batch` reads the manifest, keys each row by the digests of its inputs, skips the rows
an earlier run finished (``resume``), and submits one task per site — or, for a log longer than
two pieces (:attr:`~beamfilter.batch.site.Options.piece_bytes`), one task per piece and a join
(the region filter composes, :mod:`beamfilter.batch.chunks`). Results are collected as the futures
finish, each kept at once under its key, and the results folder is written at the end.

Dask retries a task whose worker died (the scheduler re-runs what the dead worker held, up to
``distributed.scheduler.allowed-failures`` times); a site whose task still fails is reported with
that error, never stopping the batch.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from beamfilter.batch.manifest import BadRow, Site, read_manifest
from beamfilter.batch.reading import file_digest, plan_pieces
from beamfilter.batch.results import load_part, save_part, write_results
from beamfilter.batch.site import (
    Options,
    SiteResult,
    compute_site,
    join_pieces,
    summarise_piece,
)
from beamfilter.errors import BatchSetupError, BeamfilterError

__all__ = ["BatchReport", "local_client", "run_batch", "site_key"]

#: Changes whenever a result of the same inputs would change (part files of older runs are void).
RESULT_VERSION = 1


@dataclass(frozen=True)
class BatchReport:
    """What a batch did: the results in manifest order (bad rows too), the files written."""

    manifest: Path
    out_dir: Path
    results: tuple[SiteResult, ...]
    bad_rows: tuple[BadRow, ...]
    files: tuple[Path, ...]
    resumed: int
    computed: int
    seconds: float
    dashboard: str | None

    @property
    def failed(self) -> tuple[SiteResult, ...]:
        return tuple(r for r in self.results if r.error is not None)

    @property
    def events(self) -> int:
        return sum(r.events for r in self.results)


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise BatchSetupError("beamfilter batch needs Dask and pyarrow: "
                              "pip install 'beamfilter[batch]'") from None
    return distributed


def local_client(workers: int | None = None, *, memory_limit: str | float = "auto",
                 processes: bool = True, dashboard: str | None = "127.0.0.1:8787") -> Any:
    """A client of an embedded ``LocalCluster``: ``workers`` processes (default one per core),
    one thread each, each with ``memory_limit`` (bytes, ``"4GB"``, or ``"auto"``: the
    machine's memory shared among them), listening on 127.0.0.1 only."""
    distributed = _import_distributed()
    n = workers or os.cpu_count() or 1
    # in-process workers talk over inproc://, which takes no host
    where = {"host": "127.0.0.1"} if processes else {}
    cluster = distributed.LocalCluster(
        n_workers=n, threads_per_worker=1, processes=processes, memory_limit=memory_limit,
        dashboard_address=dashboard, silence_logs=50, **where)  # 50: only CRITICAL
    return distributed.Client(cluster)


def site_key(site: Site, env_digest: str, log_digests: list[str], options: Options) -> str:
    """The digest of everything a site's answers depend on (not its row or its name)."""
    doc = {"version": RESULT_VERSION, "environment": env_digest, "logs": log_digests,
           "start": site.start, "initial": site.initial, "bodies": site.bodies,
           "question": site.question, "options": options.to_json()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:32]


def _failed(site: Site, message: str, key: str = "") -> SiteResult:
    return SiteResult(site.row, site.site, key, str(site.environment),
                      tuple(str(p) for p in site.logs), error=message)


def run_batch(manifest: str | Path, out_dir: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, memory_limit: str | float = "auto",
              resume: bool = False, options: Options | None = None, client: Any = None,
              on_start: Callable[[int, str | None], None] | None = None,
              on_result: Callable[[SiteResult], None] | None = None) -> BatchReport:
    """Run every row of a manifest and write the results folder.

    Parameters
    ----------
    manifest
        The manifest file (CSV, JSON Lines or Parquet; see :mod:`beamfilter.batch.manifest`).
    out_dir
        The results folder (created).
    scheduler
        The address of a running Dask scheduler (``tcp://host:8786``); ``None`` starts an
        embedded ``LocalCluster`` of ``workers`` processes with ``memory_limit`` each.
    resume
        Reuse the sites an earlier run into ``out_dir`` finished with the same inputs.
    options
        Time buckets, homotopy and winding, piece size.
    client
        A ``distributed.Client`` to use instead (it is not closed).
    on_start, on_result
        Called with the number of sites to compute and the dashboard link, then with each
        result as its future finishes (for a progress bar).

    Returns
    -------
    BatchReport

    Raises
    ------
    ManifestError
        If the manifest cannot be read at all (bad rows never raise).
    BatchSetupError
        If Dask is not installed or the scheduler cannot be reached.
    """
    began = time.perf_counter()
    opts = options or Options()
    out = Path(out_dir)
    m = read_manifest(manifest)
    env_digests: dict[Path, str] = {}
    done: dict[int, SiteResult] = {}
    todo: list[tuple[Site, str, str]] = []
    for site in m.sites:
        try:
            env = env_digests.get(site.environment)
            if env is None:
                env = env_digests[site.environment] = file_digest(site.environment)
            logs = [file_digest(p) for p in site.logs]
        except OSError as exc:
            done[site.row] = _failed(site, f"{exc.filename}: {exc.strerror or exc}")
            continue
        key = site_key(site, env, logs, opts)
        old = load_part(out, key) if resume else None
        if old is not None:
            done[site.row] = replace(old, row=site.row, site=site.site)
        else:
            todo.append((site, key, env))
    resumed = len(done) - sum(1 for r in done.values() if r.error is not None)
    own = client is None and todo
    dashboard = None
    if todo:
        if client is None:
            client = _connect(scheduler, workers, memory_limit)
        dashboard = getattr(client, "dashboard_link", None)
    try:
        if on_start is not None:
            on_start(len(todo), dashboard)
        for result in _compute(client, todo, opts):
            if result.error is None:
                save_part(out, result)
            done[result.row] = result
            if on_result is not None:
                on_result(result)
    finally:
        if own:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
    for bad in m.bad:
        done[bad.row] = SiteResult(bad.row, bad.site or "", error=str(bad))
    results = tuple(done[row] for row in sorted(done))
    files = write_results(out, results, bucket=opts.bucket, title=f"batch: {m.path.name}")
    return BatchReport(m.path, out, results, m.bad, tuple(files), resumed, len(todo),
                       time.perf_counter() - began, dashboard)


def _connect(scheduler: str | None, workers: int | None, memory_limit: str | float) -> Any:
    distributed = _import_distributed()
    if scheduler is None:
        return local_client(workers, memory_limit=memory_limit)
    try:
        return distributed.Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise BatchSetupError(f"cannot reach the Dask scheduler at {scheduler!r} ({exc})") \
            from None


def _compute(client: Any, todo: list[tuple[Site, str, str]], opts: Options) -> Any:
    """Submit every site; yield each result as its future finishes."""
    if not todo:
        return
    distributed = _import_distributed()
    futures: dict[Any, tuple[Site, str]] = {}
    for site, key, env in todo:
        pieces = _pieces(site, opts)
        if pieces is None:
            future = client.submit(compute_site, site, key, env, opts, pure=False, retries=2,
                                   key=f"site-{site.row}-{key[:12]}")
        else:
            parts = [client.submit(summarise_piece, p, site.environment, env, opts,
                                   pure=False, retries=2, key=f"piece-{site.row}-{i}-{key[:12]}")
                     for i, (_, p) in enumerate(pieces)]
            files = [f for f, _ in pieces]
            future = client.submit(join_pieces, site, key, env, opts, files, *parts, pure=False,
                                   retries=2, key=f"join-{site.row}-{key[:12]}")
        futures[future] = (site, key)
    for future in distributed.as_completed(list(futures)):
        site, key = futures.pop(future)
        try:
            result = future.result()
        except Exception as exc:  # the task itself never raises: this is the cluster failing
            result = _failed(site, f"the task failed on the cluster: {type(exc).__name__}: "
                                   f"{exc}", key)
        future.release()
        yield result


def _pieces(site: Site, opts: Options) -> list[tuple[int, Any]] | None:
    """The pieces of a site's logs when they are long enough to split, else ``None``.

    Sites with several bodies, or on a plan with paired beams (whose pairing runs across piece
    boundaries), are read whole.
    """
    if site.bodies is not None:
        return None
    try:
        sizes = [p.stat().st_size for p in site.logs]
        if sum(sizes) < 2 * opts.piece_bytes:
            return None
        from beamfilter.filters.paired import beam_pairs
        from beamfilter.io.geojson import load_environment

        if beam_pairs(load_environment(site.environment)):
            return None
        pieces = [(f, piece) for f, path in enumerate(site.logs)
                  for piece in plan_pieces(path, opts.piece_bytes)]
    except (OSError, BeamfilterError):
        return None  # the site's own task reports it
    return pieces if len(pieces) > 1 else None
