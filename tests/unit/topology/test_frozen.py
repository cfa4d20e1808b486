"""FrozenDict: the immutable, hashable dicts inside frozen results."""

from __future__ import annotations

import copy
import json
import pickle

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter.topology.frozen import FrozenDict, freeze

counts = st.dictionaries(st.text(max_size=3), st.integers(-5, 5), max_size=6)


@given(counts, counts)
def test_equal_and_hash_follow_the_plain_dicts(a: dict[str, int], b: dict[str, int]) -> None:
    fa, fb = FrozenDict(a), FrozenDict(b)
    assert (fa == fb) == (a == b) and fa == a
    if a == b:
        assert hash(fa) == hash(fb)
    assert json.loads(json.dumps(fa)) == a
    back = pickle.loads(pickle.dumps(fa))
    assert back == a and type(back) is FrozenDict
    assert copy.deepcopy(fa) == a and type(copy.copy(fa)) is FrozenDict


def test_every_mutation_refuses() -> None:
    f = FrozenDict({"o1": 1})
    for mutate in (lambda: f.__setitem__("o1", 2), lambda: f.__delitem__("o1"), f.clear,
                   lambda: f.pop("o1"), f.popitem, lambda: f.setdefault("o2", 0),
                   lambda: f.update(o1=3)):
        with pytest.raises(TypeError, match="immutable"):
            mutate()
    with pytest.raises(TypeError):
        f |= {"o2": 2}
    assert f == {"o1": 1}


def test_freeze_is_deep() -> None:
    frozen = freeze([{"winding": {"o1": 1}, "order2": {"o1 o2": 0}}])
    assert frozen == ({"winding": {"o1": 1}, "order2": {"o1 o2": 0}},)
    assert isinstance(frozen[0]["winding"], FrozenDict)
    hash(frozen)
