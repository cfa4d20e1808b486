"""Sensor words as text (docs/filters.md): separated and compact forms, errors naming index and
token."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter.errors import ParseError
from beamfilter.observation import Observation
from beamfilter.words import Alphabet, format_word, parse_word, tokenize

ONE_CHAR = Alphabet({"a": True, "b": False, "c": True})
LONG = Alphabet({"door": True, "hall": False, "x": False})


def strs(text: str, alphabet: Alphabet = ONE_CHAR) -> list[str]:
    return [str(o) for o in parse_word(text, alphabet)]


def test_separated_forms() -> None:
    assert strs("a b c'") == ["a", "b", "c'"]
    assert strs("a, b  c'\n a'") == ["a", "b", "c'", "a'"]
    assert strs("door' hall,x", LONG) == ["door'", "hall", "x"]


def test_compact_form_only_with_one_character_labels() -> None:
    assert strs("ab c'a'") == ["a", "b", "c'", "a'"]
    assert strs("abc'") == ["a", "b", "c'"]
    with pytest.raises(ParseError) as info:
        parse_word("doorhall", LONG)
    assert info.value.index == 0 and info.value.token == "doorhall"


def test_empty_word() -> None:
    assert parse_word("", ONE_CHAR) == () and parse_word("  \n", ONE_CHAR) == ()


@pytest.mark.parametrize(
    ("text", "index", "token", "words"),
    [
        ("a z c", 1, "z", "unknown beam label"),
        ("a b'", 1, "b'", "undirected"),
        ("a c''", 1, "c''", ""),
        ("ab'", 1, "b'", "undirected"),
    ],
)
def test_errors_name_index_and_token(text: str, index: int, token: str, words: str) -> None:
    with pytest.raises(ParseError) as info:
        parse_word(text, ONE_CHAR)
    assert (info.value.index, info.value.token) == (index, token)
    assert words in info.value.problem


def test_tokens_instead_of_text() -> None:
    assert parse_word(["door'", "x"], LONG) == (Observation("door", True), Observation("x"))


_obs = st.sampled_from([Observation("a"), Observation("a", True), Observation("b"),
                        Observation("c"), Observation("c", True)])


@given(st.lists(_obs, max_size=30), st.booleans())
def test_format_then_parse_round_trips(word: list[Observation], compact: bool) -> None:
    text = format_word(word, compact=compact)
    assert parse_word(text, ONE_CHAR) == tuple(word)


@given(st.lists(st.sampled_from([Observation("door"), Observation("door", True),
                                 Observation("hall")]), max_size=20))
def test_multi_character_labels_round_trip(word: list[Observation]) -> None:
    assert parse_word(format_word(word), LONG) == tuple(word)


_label = st.text(alphabet="abcdefgh", min_size=1, max_size=4)
_token = st.builds(lambda label, mark: label + mark, _label, st.sampled_from(["", "'"]))
_separator = st.lists(st.sampled_from([" ", ",", "\n", "\t"]), min_size=1, max_size=3).map("".join)


@given(st.lists(st.tuples(_token, _separator), max_size=8), _separator)
def test_tokenize_splits_at_any_run_of_whitespace_and_commas(
        pieces: list[tuple[str, str]], lead: str) -> None:
    text = lead + "".join(token + sep for token, sep in pieces)
    assert tokenize(text) == [token for token, _ in pieces]


def test_tokenize_compact_reads_one_character_labels_with_their_marks() -> None:
    assert tokenize("ab'c, a", compact=True) == ["a", "b'", "c", "a"]
    assert tokenize("c'' a", compact=True) == ["c''", "a"]  # one label: kept whole for the error


def test_the_word_separator_is_written_in_one_place() -> None:
    """Every reader splits words with :func:`tokenize`; nobody else writes the separator."""
    import beamfilter

    root = Path(next(iter(beamfilter.__path__)))
    spelled = {p.relative_to(root).as_posix() for p in root.rglob("*.py")
               if any(s in p.read_text(encoding="utf-8")
                      for s in (r'r"[\s,]+"', 'replace(",", " ").split()'))}
    assert spelled == {"words.py"}
