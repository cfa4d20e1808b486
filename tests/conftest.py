"""Test configuration shared by every test folder."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from beamfilter import examples

sys.path.insert(0, str(Path(__file__).parent))

# Environments are built from seeds and decomposed with GEOS, so examples are slower than
# hypothesis assumes; CI runs a few more examples than local runs, derandomised for stability.
settings.register_profile(
    "default", max_examples=30, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile(
    "ci", max_examples=40, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
# A long hunt for counterexamples, when a change touches the geometry: BEAMFILTER_HYPOTHESIS=stress
settings.register_profile(
    "stress", max_examples=400, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("BEAMFILTER_HYPOTHESIS")
                      or ("ci" if os.environ.get("CI") else "default"))

EXAMPLES = examples.path("fig1").parent  # the shipped examples (package data)


@pytest.fixture
def examples_dir() -> Path:
    """The folder of the shipped example environments."""
    return EXAMPLES


@pytest.fixture(autouse=True)
def _cli_console_width() -> None:
    # Tables wrap their cells to the terminal's width, which CI does not fix; tests that read
    # a table must see the same layout on every machine, whatever COLUMNS says.
    from beamfilter.cli.common import stderr, stdout

    stdout.width = stderr.width = 100
