"""The filters package's re-exports: the names are the modules' own, and importing stays light."""

from __future__ import annotations

import subprocess
import sys

import beamfilter.filters as filters


def test_every_exported_name_is_the_defining_modules_object() -> None:
    assert len(set(filters.__all__)) == len(filters.__all__)
    for name in filters.__all__:
        value = getattr(filters, name)
        module = getattr(value, "__module__", None)
        if module is not None and module.startswith("beamfilter.filters."):
            assert getattr(sys.modules[module], name) is value, name


def test_the_main_filters_are_exported() -> None:
    for name in ("RegionFilter", "RegionSet", "PossibleSequences", "SequenceCounter",
                 "BodiesFilter", "question_filter", "QuestionFilter", "reduce_filter",
                 "hopcroft_minimize", "to_verilog", "pair_word"):
        assert name in filters.__all__


def test_importing_loads_no_plotting_sat_or_mqtt_library() -> None:
    code = ("import sys, beamfilter.filters; "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
            "('matplotlib', 'pysat', 'paho')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
