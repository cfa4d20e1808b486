"""A Dask cluster of two in-process workers, shared by the batch tests of a module."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    from beamfilter.batch.engine import local_client

    c = local_client(2, processes=False, dashboard=None)
    try:
        yield c
    finally:
        cluster = c.cluster
        c.close()
        cluster.close()
