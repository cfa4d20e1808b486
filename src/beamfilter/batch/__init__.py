"""Fleets: many sites and months of logs, filtered on Dask (docs/batch.md).

``beamfilter batch MANIFEST`` and :func:`run_batch` read a manifest of sites (plan file, logs,
optional start and bodies), compute for each what ``beamfilter filter`` and ``beamfilter
sequences`` give, and write a results folder (summary CSV and Parquet, occupancy over time, an
HTML overview). Layers: above filters, topology and io; below the CLI. Dask and pyarrow are the
``batch`` extra (``pip install 'beamfilter[batch]'``) and are imported only when a batch runs.

- :mod:`beamfilter.batch.manifest`: reading manifests, bad rows;
- :mod:`beamfilter.batch.reading`: logs read whole or in byte-range pieces, bad lines rejected;
- :mod:`beamfilter.batch.chunks`: the region filter as a monoid action, chunk summaries composed;
- :mod:`beamfilter.batch.site`: one site's answers, the per-worker cache of decomposed plans;
- :mod:`beamfilter.batch.engine`: the Dask driver (futures, retries, resume);
- :mod:`beamfilter.batch.results`: the files of the results folder;
- :mod:`beamfilter.batch.fleet`: simulated fleets (random walks on ``G``) for tests and benchmarks.
"""

from __future__ import annotations

from beamfilter.batch.chunks import ChunkSummary, Composed, compose, summarise
from beamfilter.batch.engine import BatchReport, local_client, run_batch
from beamfilter.batch.manifest import BadRow, Manifest, Site, read_manifest
from beamfilter.batch.site import Options, SiteResult, compute_site
from beamfilter.errors import BatchSetupError, ManifestError

__all__ = [
    "BadRow",
    "BatchReport",
    "BatchSetupError",
    "ChunkSummary",
    "Composed",
    "Manifest",
    "ManifestError",
    "Options",
    "Site",
    "SiteResult",
    "compose",
    "compute_site",
    "local_client",
    "read_manifest",
    "run_batch",
    "summarise",
]
