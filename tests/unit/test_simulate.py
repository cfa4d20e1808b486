"""The ground-truth simulator's crossing reader on user polylines."""

from __future__ import annotations

from pathlib import Path

import pytest

from beamfilter.geometry.decomposition import decompose
from beamfilter.io.geojson import load_environment
from beamfilter.simulate import PathError, polyline_crossings

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_vertex_on_a_beam_is_rejected_not_counted_twice() -> None:
    d = decompose(load_environment(EXAMPLES / "fig7.geojson"))  # b runs along x = 3
    with pytest.raises(PathError, match="vertex"):
        polyline_crossings(d, [(1, 1), (3, 1), (4, 1.5)])
    with pytest.raises(PathError, match="vertex"):
        polyline_crossings(d, [(1, 1), (3, 1), (1, 2)])


def test_crossings_are_read_in_order_with_their_direction() -> None:
    d = decompose(load_environment(EXAMPLES / "fig7.geojson"))
    # up across a (directed, positive upwards), right across b, down across a
    crossings = polyline_crossings(d, [(1, 1), (1, 5), (5, 5), (5, 1)])
    assert [str(c.observation) for c in crossings] == ["a", "b", "a'"]
