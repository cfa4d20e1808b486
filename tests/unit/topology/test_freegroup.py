"""FreeWord: canonical reduced words, text and JSON forms, group laws, substitution."""

from __future__ import annotations

import copy
import doctest
import functools
import itertools
import operator
import pickle

import pytest
from hypothesis import given
from hypothesis import strategies as st

import beamfilter.topology
from beamfilter.errors import ParseError
from beamfilter.topology import freegroup
from beamfilter.topology.freegroup import FreeWord, abelianize, substitute

# A small alphabet makes cancellation frequent; the odd names check that nothing assumes "o<n>".
POOL = ["o1", "o2", "o3", "β", "x_long-name.7"]
names = st.sampled_from(POOL)
letter_lists = st.lists(st.tuples(names, st.sampled_from([1, -1])), max_size=40)
words = letter_lists.map(FreeWord.from_letters)


def naive_reduce(letters: list[tuple[str, int]]) -> list[tuple[str, int]]:
    """Cancel the first adjacent inverse pair until there is none (quadratic, obviously right)."""
    letters = list(letters)
    changed = True
    while changed:
        changed = False
        for i in range(len(letters) - 1):
            (g, e), (h, f) = letters[i], letters[i + 1]
            if g == h and e == -f:
                del letters[i : i + 2]
                changed = True
                break
    return letters


def is_reduced(letters: tuple[tuple[str, int], ...]) -> bool:
    return all(not (g == h and e == -f) for (g, e), (h, f) in itertools.pairwise(letters))


# --- reduction --------------------------------------------------------------------------------


@given(letter_lists)
def test_reduction_equals_naive_reference(letters):
    assert list(FreeWord.from_letters(letters).letters) == naive_reduce(letters)


@given(letter_lists)
def test_reduction_is_idempotent_and_reduced(letters):
    w = FreeWord.from_letters(letters)
    assert is_reduced(w.letters)
    assert FreeWord.from_letters(w.letters) == w
    assert FreeWord(w) == w


def test_deeply_nested_cancellation():
    # u u^-1 with |u| = 10^5 cancels completely, from the middle outwards.
    u = FreeWord.from_letters([(POOL[i % 3], 1) for i in range(100_000)])
    assert FreeWord.from_letters(list(u) + list(u.inverse())).is_identity
    assert (u * u.inverse()).is_identity
    conjugate = FreeWord.product([u, FreeWord.generator("o9"), u.inverse()])
    assert len(conjugate) == 2 * len(u) + 1
    assert (conjugate**2).letters == (u * FreeWord.parse("o9 o9") * u.inverse()).letters


# --- group laws -------------------------------------------------------------------------------


@given(words, words, words)
def test_associativity(u, v, w):
    assert (u * v) * w == u * (v * w)


@given(words)
def test_identity_and_inverse(w):
    one = FreeWord.identity()
    assert w * one == w == one * w
    assert (w * w.inverse()).is_identity
    assert (w.inverse() * w).is_identity
    assert w.inverse().inverse() == w
    assert len(w.inverse()) == len(w)


@given(words, words)
def test_product_is_reduced_concatenation(u, v):
    assert u * v == FreeWord.from_letters(u.letters + v.letters)
    assert (u * v).inverse() == v.inverse() * u.inverse()


@given(st.lists(words, max_size=8))
def test_product_of_many_equals_left_fold(ws):
    assert FreeWord.product(ws) == functools.reduce(operator.mul, ws, FreeWord.identity())
    assert FreeWord.product(iter(ws)) == FreeWord.product(ws)


@given(words, st.integers(-6, 6))
def test_power_equals_repeated_product(w, n):
    base = w if n >= 0 else w.inverse()
    expected = functools.reduce(operator.mul, [base] * abs(n), FreeWord.identity())
    assert w**n == expected
    assert is_reduced((w**n).letters)


def test_power_of_conjugate_keeps_the_conjugator_once():
    w = FreeWord.parse("o1 o2 o3 o1^-1")
    assert str(w**3) == "o1 o2 o3 o2 o3 o2 o3 o1^-1"
    assert (w**-2) == (w.inverse() ** 2)
    assert (w**0).is_identity


def test_operators_reject_foreign_types():
    w = FreeWord.parse("o1")
    with pytest.raises(TypeError):
        w * "o2"  # type: ignore[operator]
    with pytest.raises(TypeError):
        w**1.5  # type: ignore[operator]
    with pytest.raises(TypeError):
        FreeWord.product([w, "o2"])  # type: ignore[list-item]
    assert w != "o1"
    assert w != (("o1", 1),)


# --- value protocol ---------------------------------------------------------------------------


@given(letter_lists)
def test_equal_words_hash_equal(letters):
    a = FreeWord.from_letters(letters)
    b = FreeWord.from_json(a.to_json())
    assert a == b
    assert hash(a) == hash(b)
    assert len({a, b}) == 1


def test_views():
    w = FreeWord.parse("o1 o2^-1 o1")
    assert w.letters == (("o1", 1), ("o2", -1), ("o1", 1))
    assert list(w) == list(w.letters)
    assert w.generators == frozenset({"o1", "o2"})
    assert len(w) == 3
    assert not w.is_identity
    assert FreeWord.identity().generators == frozenset()
    assert not FreeWord.identity()
    assert FreeWord() == FreeWord.identity()


def test_immutable():
    w = FreeWord.parse("o1")
    with pytest.raises(AttributeError):
        w._codes = ()
    with pytest.raises(AttributeError):
        w.extra = 1
    with pytest.raises(AttributeError):
        del w._codes
    assert not hasattr(w, "__dict__")


@given(words)
def test_pickle_and_copy(w):
    assert pickle.loads(pickle.dumps(w)) == w
    assert copy.copy(w) == w
    assert copy.deepcopy(w) == w


def test_pickle_uses_names_not_codes():
    payload = pickle.dumps(FreeWord.parse("o1 zz-pickle^-1"))
    assert b"zz-pickle^-1" in payload


# --- text and JSON ----------------------------------------------------------------------------


@given(words)
def test_text_and_json_round_trip(w):
    assert FreeWord.parse(str(w)) == w
    assert FreeWord.from_json(w.to_json()) == w
    assert len(w.to_json()) == len(w)
    assert eval(repr(w), {"FreeWord": FreeWord}) == w


def test_text_forms():
    assert str(FreeWord.identity()) == "1"
    assert FreeWord.identity().to_json() == []
    assert str(FreeWord.parse("o1^-1 o2")) == "o1^-1 o2"
    assert repr(FreeWord.parse("o1")) == "FreeWord.parse('o1')"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "1"),
        ("1", "1"),
        ("  1  ", "1"),
        ("o1 1 o2", "o1 o2"),
        ("o1^1", "o1"),
        ("o1^0 o2", "o2"),
        ("o1^3", "o1 o1 o1"),
        ("o1^-2", "o1^-1 o1^-1"),
        ("o1\to2\n o2^-1", "o1"),
        ("o1^2 o1^-3", "o1^-1"),
        ("o1^007", "o1 o1 o1 o1 o1 o1 o1"),
    ],
)
def test_parse_accepts(text, expected):
    assert str(FreeWord.parse(text)) == expected


def test_from_json_accepts_the_same_tokens():
    assert FreeWord.from_json(["o1^2", "1", "o2^-1"]) == FreeWord.parse("o1 o1 o2^-1")
    assert FreeWord.from_json(()) == FreeWord.identity()


@pytest.mark.parametrize(
    ("text", "index", "token"),
    [
        ("o1 o2^", 1, "o2^"),
        ("o1 ^2", 1, "^2"),
        ("o1^x", 0, "o1^x"),
        ("o1 o2 o3^1.5", 2, "o3^1.5"),
        ("o1^-1^2", 0, "o1^-1^2"),
        ("o1^+2", 0, "o1^+2"),
        ("o1^2_0", 0, "o1^2_0"),
        ("o1 1^2", 1, "1^2"),
        ("o1 o1 o1 o1^^1", 3, "o1^^1"),
    ],
)
def test_parse_errors_name_index_and_token(text, index, token):
    with pytest.raises(ParseError) as info:
        FreeWord.parse(text)
    assert info.value.index == index
    assert info.value.token == token
    assert repr(token) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_from_json_errors():
    with pytest.raises(ParseError) as info:
        FreeWord.from_json(["o1", "o2", "o3 o4"])
    assert (info.value.index, info.value.token) == (2, "o3 o4")
    with pytest.raises(ParseError) as info:
        FreeWord.from_json(["o1", 7])  # type: ignore[list-item]
    assert (info.value.index, info.value.token) == (1, "7")
    with pytest.raises(ParseError) as info:
        FreeWord.from_json(["o1", ["o2"]])  # type: ignore[list-item]
    assert info.value.index == 1
    with pytest.raises(TypeError):
        FreeWord.from_json("o1 o2")
    with pytest.raises(TypeError):
        FreeWord.parse(["o1"])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("letters", "index"),
    [
        ([("o1", 1), ("o1", 2)], 1),
        ([("o1", 1), ("o1", 0)], 1),
        ([("o1", 1), ("o1", "1")], 1),
        ([("o1", 1), ("o 1", 1)], 1),
        ([("o1", 1), ("1", 1)], 1),
        ([("o1", 1), ("", 1)], 1),
        ([("o1", 1), ("a^b", 1)], 1),
        ([("o1", 1), ("o1", 1, 1)], 1),
        ([("o1", 1), "o1"], 1),
        ([("o1", 1), 5], 1),
        ([(["o1"], 1)], 0),
        ([(3, 1)], 0),
    ],
)
def test_from_letters_errors(letters, index):
    with pytest.raises(ParseError, match=f"position {index + 1}: ") as info:
        FreeWord.from_letters(letters)
    assert info.value.index == index


def test_from_letters_rejects_text_and_non_iterables():
    with pytest.raises(TypeError):
        FreeWord.from_letters("o1 o2")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        FreeWord.from_letters(5)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["", "1", "a b", "a^b", "a\tb"])
def test_invalid_generator_names(name):
    with pytest.raises(ValueError):
        FreeWord.generator(name)


# --- shortlex ---------------------------------------------------------------------------------


def reference_shortlex_less(u: FreeWord, v: FreeWord, order: list[str]) -> bool:
    def rank(letter: tuple[str, int]) -> int:
        return 2 * order.index(letter[0]) + (letter[1] == -1)

    if len(u) != len(v):
        return len(u) < len(v)
    for a, b in zip(u, v, strict=True):
        if a != b:
            return rank(a) < rank(b)
    return False


@given(words, words, st.permutations(POOL))
def test_shortlex_key_matches_reference(u, v, order):
    assert (u.shortlex_key(order) < v.shortlex_key(order)) == reference_shortlex_less(u, v, order)
    assert (u.shortlex_key(order) == v.shortlex_key(order)) == (u == v)


def test_shortlex_small_cases():
    order = ["o1", "o2"]
    texts = ["o2^-1 o1", "1", "o2", "o1^-1", "o1", "o1 o2", "o1 o1", "o2^-1"]
    ranked = sorted((FreeWord.parse(t) for t in texts), key=lambda w: w.shortlex_key(order))
    assert [str(w) for w in ranked] == [
        "1", "o1", "o1^-1", "o2", "o2^-1", "o1 o1", "o1 o2", "o2^-1 o1",
    ]  # fmt: skip


def test_shortlex_errors():
    w = FreeWord.parse("o1 o3")
    with pytest.raises(ValueError, match="o3"):
        w.shortlex_key(["o1", "o2"])
    with pytest.raises(ValueError, match="repeats"):
        w.shortlex_key(["o1", "o3", "o1"])


# --- abelianize and substitute ----------------------------------------------------------------


@given(letter_lists)
def test_abelianize_counts_exponents(letters):
    w = FreeWord.from_letters(letters)
    expected = {g: sum(e for h, e in letters if h == g) for g in POOL}
    assert abelianize(w, POOL) == expected
    assert abelianize(w) == {g: expected[g] for g in dict.fromkeys(g for g, _ in w)}


@given(words, words)
def test_abelianize_is_a_homomorphism(u, v):
    a, b, c = abelianize(u, POOL), abelianize(v, POOL), abelianize(u * v, POOL)
    assert c == {g: a[g] + b[g] for g in POOL}


def test_abelianize_examples_and_errors():
    w = FreeWord.parse("o2 o1 o2")
    assert list(abelianize(w)) == ["o2", "o1"]
    assert abelianize(w, ["o9"]) == {"o9": 0}
    assert abelianize(FreeWord.identity()) == {}
    with pytest.raises(ValueError):
        abelianize(w, ["o1", "o1"])
    with pytest.raises(TypeError):
        abelianize("o1")  # type: ignore[arg-type]


mappings = st.dictionaries(names, words, max_size=len(POOL))


@given(words, words, mappings)
def test_substitute_is_a_homomorphism(u, v, mapping):
    f = functools.partial(substitute, mapping=mapping)
    assert f(u * v) == f(u) * f(v)
    assert f(u.inverse()) == f(u).inverse()
    assert f(FreeWord.identity()).is_identity


@given(words, mappings)
def test_substitute_matches_letterwise_definition(w, mapping):
    one = FreeWord.identity()
    images = [mapping.get(g, one) if e == 1 else mapping.get(g, one).inverse() for g, e in w]
    assert substitute(w, mapping) == FreeWord.product(images)


@given(words)
def test_substitute_by_generators_is_identity_map(w):
    assert substitute(w, {g: FreeWord.generator(g) for g in POOL}) == w
    assert substitute(w, {}).is_identity


def test_substitute_deletes_unmapped_generators_and_checks_types():
    w = FreeWord.parse("o1 o2 o1^-1 o3")
    keep = {"o2": FreeWord.generator("o2"), "o3": FreeWord.generator("o3")}
    assert str(substitute(w, keep)) == "o2 o3"
    assert str(substitute(w, {"o1": FreeWord.parse("o2^-1")})) == "1"
    with pytest.raises(TypeError):
        substitute(w, {"o1": "o2"})  # type: ignore[dict-item]


# --- docs -------------------------------------------------------------------------------------


@pytest.mark.parametrize("module", [freegroup, beamfilter.topology])
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0


def test_parse_caps_exponents() -> None:
    from beamfilter.topology.freegroup import MAX_EXPONENT

    assert len(FreeWord.parse(f"o1^{MAX_EXPONENT}")) == MAX_EXPONENT
    assert len(FreeWord.parse(f"o1^-{MAX_EXPONENT}")) == MAX_EXPONENT
    for token in ("o1^100000000", f"o2^-{MAX_EXPONENT + 1}", "o1^" + "9" * 5000):
        with pytest.raises(ParseError, match="too large") as info:
            FreeWord.parse(f"o3 {token}")
        assert "position 2" in str(info.value) and token[:12] in str(info.value)
        assert info.value.index == 1
    assert FreeWord.parse("o1^-0000002") == FreeWord.parse("o1^-2")
