"""docs/api.md lists the public API of beamfilter/__init__.py: every name once, and no other."""

from __future__ import annotations

import re
from pathlib import Path

import beamfilter as bf

PAGE = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def listed() -> list[str]:
    return re.findall(r"^- `(\w+)` — ", PAGE.read_text(encoding="utf-8"), re.M)


def test_every_public_name_has_one_line_and_nothing_else_is_listed() -> None:
    names = listed()
    assert sorted(names) == sorted(set(names)), "a name is listed twice"
    assert set(names) == set(bf.__all__)


def test_every_public_name_exists() -> None:
    for name in bf.__all__:
        assert getattr(bf, name) is not None, name
    assert sorted(bf.__all__) == bf.__all__  # kept alphabetised, as the house style says
