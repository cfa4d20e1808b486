"""`make demo` installs only the runtime dependencies; `make test` adds the dev extras."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _recipe(tmp_path: Path, target: str) -> list[str]:
    """The commands `make TARGET` would run on a fresh clone (no .venv yet), without running
    them."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    shutil.copy(ROOT / "Makefile", tmp_path / "Makefile")
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    res = subprocess.run(["make", "-n", target], cwd=tmp_path, capture_output=True, text=True,
                         timeout=60, check=True)
    return [line.strip() for line in res.stdout.splitlines() if "pip install" in line]


def test_make_demo_installs_only_the_runtime_dependencies(tmp_path: Path) -> None:
    installs = _recipe(tmp_path, "demo")
    assert any(line.endswith("pip install -q -e .") for line in installs), installs
    assert not any("[dev]" in line for line in installs), installs


def test_make_test_adds_the_dev_extras(tmp_path: Path) -> None:
    installs = _recipe(tmp_path, "test")
    assert any(line.endswith("pip install -q -e .") for line in installs), installs
    assert any("'.[dev]'" in line for line in installs), installs


def test_ci_runs_make_test() -> None:
    assert "make test" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
