"""What the batch tests share: the plans of the generated fleets, and results made comparable."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from beamfilter.batch.site import SiteResult

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PLANS = [EXAMPLES / "fig3b.geojson", EXAMPLES / "fig1.geojson", EXAMPLES / "fig7.geojson"]


def comparable(r: SiteResult) -> SiteResult:
    """A result without what only says how and where it was computed (key, pieces, notes)."""
    return replace(r, key="", pieces=1, notes=tuple(n for n in r.notes if "read whole" not in n))
