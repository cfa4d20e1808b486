"""The topology package's re-exports: the names are the modules' own, and importing stays light."""

from __future__ import annotations

import subprocess
import sys

import pytest

import beamfilter.topology as topology


def test_every_exported_name_is_the_defining_modules_object() -> None:
    assert len(set(topology.__all__)) == len(topology.__all__)
    for name in topology.__all__:
        value = getattr(topology, name)
        module = getattr(value, "__module__", None)
        if module is not None and module.startswith("beamfilter.topology."):
            assert getattr(sys.modules[module], name) is value, name


def test_the_front_door_is_exported() -> None:
    for name in ("FreeWord", "HomotopyBasis", "crossing_word", "winding_by_angles", "HomotopySet",
                 "homotopy_classes", "winding_vectors", "invariants", "magnus_coefficients",
                 "class_loop"):
        assert name in topology.__all__


@pytest.mark.parametrize("module", ["beamfilter", "beamfilter.topology"])
def test_importing_loads_no_plotting_sat_or_mqtt_library(module: str) -> None:
    code = (f"import sys, {module}; "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
            "('matplotlib', 'pysat', 'paho')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
