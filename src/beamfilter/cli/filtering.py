"""Placeholder until this command group lands; registers nothing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer


def register(app: typer.Typer) -> None:
    """No commands yet."""


def draw_steps(loaded: Any, word: str, output: Path, start: Any) -> None:
    raise NotImplementedError("filter panels are not built yet")


def draw_sample_path(loaded: Any, word: str, output: Path, start: Any) -> None:
    raise NotImplementedError("sample paths are not built yet")
