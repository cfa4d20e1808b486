"""Fixtures for the live tests: a real Mosquitto broker on a free loopback port and a headless
Chromium (both skipped, with the reason, only when the binary is missing)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from live_helpers import CHROMIUM, CHROMIUM_ARGS, MOSQUITTO, Broker


@pytest.fixture
def mosquitto(tmp_path: Path) -> Iterator[Broker]:
    """A running broker (stopped at the end; ``restart`` it with ``stop()`` + ``start()``)."""
    if MOSQUITTO is None:
        pytest.skip("mosquitto is not installed (Debian package 'mosquitto'; make test "
                    "installs it)")
    broker = Broker(tmp_path).start()
    try:
        yield broker
    finally:
        broker.stop()


@pytest.fixture(scope="module")
def chromium(tmp_path_factory: pytest.TempPathFactory) -> Iterator[object]:
    """A headless Chromium browser context driven by Playwright (never downloads a browser),
    with a fresh profile; one per test module, since starting Chromium takes a while."""
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (Debian package 'chromium'; make test installs "
                    "it)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=CHROMIUM,
            headless=True,
            args=CHROMIUM_ARGS)
        try:
            yield ctx
        finally:
            ctx.close()
