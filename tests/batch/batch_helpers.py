"""What the batch tests share: the plans of the generated fleets, results made comparable, and
a two-worker in-process Dask cluster (a fixture the modules import)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import pytest

from beamfilter import examples
from beamfilter.batch.site import SiteResult

#: the shipped examples folder (``examples/`` of a checkout, package data when installed)
EXAMPLES = examples.path("fig1").parent
PLANS = [examples.path("fig3b"), examples.path("fig1"), examples.path("fig7")]


def comparable(r: SiteResult) -> SiteResult:
    """A result without what only says how and where it was computed (key, pieces, notes)."""
    return replace(r, key="", pieces=1, notes=tuple(n for n in r.notes if "read whole" not in n))


@pytest.fixture(scope="module", name="client")
def dask_client() -> Iterator[Any]:
    """A Dask cluster of two in-process workers, shared by the tests of a module."""
    from beamfilter.batch.engine import local_client

    c = local_client(2, processes=False, dashboard=None)
    try:
        yield c
    finally:
        cluster = c.cluster
        c.close()
        cluster.close()
