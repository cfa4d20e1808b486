"""Placeholder until this command group lands; registers nothing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer


def register(app: typer.Typer) -> None:
    """No commands yet."""


def draw_class(loaded: Any, klass: str, basepoint: Any, output: Path) -> None:
    raise NotImplementedError("homotopy classes are not built yet")
