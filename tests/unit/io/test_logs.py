"""Event logs (docs/filters.md): JSON Lines, CSV, word text; ordering; errors naming line and
token."""

from __future__ import annotations

import io
import json
from datetime import UTC, datetime
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamfilter.errors import ParseError
from beamfilter.io.logs import (
    Event,
    event_from_observation,
    event_observation,
    events_to_word,
    format_event,
    parse_event,
    read_events,
    read_word_log,
    sniff_format,
)
from beamfilter.observation import Observation
from beamfilter.words import Alphabet

ABC = Alphabet({"a": True, "b": False, "c": True})


def test_parse_event_fields() -> None:
    e = parse_event({"label": "a", "dir": -1, "t": 3, "seq": 9, "source": "door"}, 5)
    assert e == Event("a", -1, 3.0, 9, "door", 5)


def test_iso_time_is_epoch_seconds() -> None:
    e = parse_event('{"label": "a", "t": "2024-03-01T12:00:00+01:00"}', 0)
    assert e.t == datetime(2024, 3, 1, 11, 0, tzinfo=UTC).timestamp()
    naive = parse_event({"label": "a", "t": "2024-03-01T11:00:00"}, 0)
    assert naive.t == e.t  # no offset means UTC


@pytest.mark.parametrize(
    ("obj", "token", "words"),
    [
        ('{"label": "a", ', '{"label": "a",', "not valid JSON"),
        ("[1, 2]", "[1, 2]", "JSON object"),
        ('{"dir": 1}', "", "no 'label'"),
        ('{"label": 3}', "3", "'label' must be a string"),
        ('{"label": "a b"}', "a b", "without spaces"),
        ('{"label": "a", "dir": 0}', "0", "'dir'"),
        ('{"label": "a", "dir": true}', "true", "'dir'"),
        ('{"label": "a", "t": "yesterday"}', "yesterday", "ISO-8601"),
        ('{"label": "a", "seq": 1.5}', "1.5", "'seq'"),
        ('{"label": "a", "source": [1]}', "[1]", "'source'"),
    ],
)
def test_parse_event_errors_name_index_and_token(obj: str, token: str, words: str) -> None:
    with pytest.raises(ParseError) as info:
        parse_event(obj, 11, source_name="log.jsonl")
    assert info.value.index == 11
    assert info.value.token == token
    assert words in info.value.problem
    assert "log.jsonl" in str(info.value)


def test_jsonl_skips_blank_and_comment_lines_and_keeps_line_numbers() -> None:
    text = '# header\n{"label": "a", "dir": 1}\n\n{"label": "b"}\n'
    events = read_events(io.StringIO(text))
    assert [(e.label, e.index) for e in events] == [("a", 1), ("b", 3)]


def test_jsonl_error_names_the_line() -> None:
    text = '{"label": "a", "dir": 1}\n\n{"label": "b", "dir": 5}\n'
    with pytest.raises(ParseError) as info:
        read_events(io.StringIO(text), "jsonl")
    assert info.value.index == 2


def test_sorted_by_seq_only_when_every_event_has_one() -> None:
    all_seq = '{"label":"a","seq":3}\n{"label":"b","seq":1}\n{"label":"c","seq":2}\n'
    assert [e.label for e in read_events(io.StringIO(all_seq))] == ["b", "c", "a"]
    some = '{"label":"a","seq":3}\n{"label":"b"}\n{"label":"c","seq":2}\n'
    assert [e.label for e in read_events(io.StringIO(some))] == ["a", "b", "c"]


def test_equal_seq_keeps_file_order() -> None:
    text = '{"label":"a","seq":2}\n{"label":"b","seq":1}\n{"label":"c","seq":2}\n'
    assert [e.label for e in read_events(io.StringIO(text))] == ["b", "a", "c"]


def test_csv_any_column_order_and_empty_cells() -> None:
    text = "seq,dir,label,t,extra\n2,-1,a,1.5,x\n1,,b,2024-01-01T00:00:00Z,y\n"
    events = read_events(io.StringIO(text), "csv")
    assert [(e.label, e.dir, e.seq, e.index) for e in events] == [("b", None, 1, 2),
                                                                  ("a", -1, 2, 1)]
    assert events[0].t == datetime(2024, 1, 1, tzinfo=UTC).timestamp()


def test_csv_errors() -> None:
    with pytest.raises(ParseError, match="no 'label' column"):
        read_events(io.StringIO("t,dir\n1,1\n"), "csv")
    with pytest.raises(ParseError) as info:
        read_events(io.StringIO("label,dir\na,1\nb,2\n"), "csv")
    assert (info.value.index, info.value.token) == (2, "2")
    with pytest.raises(ParseError, match="cells"):
        read_events(io.StringIO("label\na,1\n"), "csv")


def test_word_format_with_and_without_alphabet() -> None:
    assert [(e.label, e.dir) for e in read_events(io.StringIO("a b' c"), "word")] == [
        ("a", 1), ("b", -1), ("c", 1)]
    events = read_events(io.StringIO("ab c'"), "word", alphabet=ABC)
    assert [(e.label, e.dir, e.index) for e in events] == [("a", 1, 0), ("b", None, 1),
                                                           ("c", -1, 2)]
    with pytest.raises(ParseError) as info:
        read_events(io.StringIO("a b'"), "word", alphabet=ABC)
    assert (info.value.index, info.value.token) == (1, "b'")


def test_sniffing() -> None:
    assert sniff_format("", "x.JSONL") == "jsonl"
    assert sniff_format("label,t\n", None) == "csv"
    assert sniff_format("\n# c\n{}", None) == "jsonl"
    assert sniff_format("a b", "x.log") == "word"


def test_read_events_from_paths(tmp_path: Path) -> None:
    p = tmp_path / "log.csv"
    p.write_text("\ufefflabel,dir\na,1\n", encoding="utf-8")
    assert read_events(p) == [Event("a", 1, index=1)]
    q = tmp_path / "w.txt"
    q.write_text("a c'\n")
    assert [str(o) for o in read_word_log(str(q), ABC)] == ["a", "c'"]
    with pytest.raises(ValueError, match="unknown log format"):
        read_events(p, "xml")


def test_event_observation_rules() -> None:
    assert event_observation(Event("a", 1), ABC, 0) == Observation("a")
    assert event_observation(Event("a", -1), ABC, 0) == Observation("a", True)
    assert event_observation(Event("b", None), ABC, 0) == Observation("b")
    assert event_observation(Event("b", 1), ABC, 0) == Observation("b")
    for bad, token in [(Event("a"), "a"), (Event("b", -1), "b'"), (Event("z", 1), "z")]:
        with pytest.raises(ParseError) as info:
            event_observation(bad, ABC, 4)
        assert (info.value.index, info.value.token) == (4, token)


def test_events_to_word_error_names_the_events_own_line() -> None:
    # the line in the log is where a reader finds the event, also after sorting by seq
    events = [Event("a", 1, index=10), Event("b", index=12), Event("q", index=13)]
    with pytest.raises(ParseError) as info:
        events_to_word(events, ABC)
    assert info.value.index == 13


def test_a_log_that_is_not_utf8_names_its_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(b'{"label": "a", "dir": 1}\n\xff\xfe\n')
    with pytest.raises(ParseError, match="not UTF-8") as info:
        read_events(bad)
    assert info.value.index == 1 and info.value.source == str(bad)


_events = st.builds(
    Event,
    label=st.sampled_from(["a", "b", "door_1", "x9"]),
    dir=st.sampled_from([1, -1, None]),
    t=st.none() | st.floats(-1e9, 1e9, allow_nan=False),
    seq=st.none() | st.integers(0, 10**6),  # a live state file needs 0 <= seq < 2**63
    source=st.none() | st.text(min_size=1, max_size=8),
    index=st.integers(0, 1000),
)


@given(_events)
def test_format_event_round_trips(e: Event) -> None:
    assert parse_event(format_event(e), e.index) == e
    assert json.loads(format_event(e))["label"] == e.label


@given(st.lists(st.sampled_from([Observation("a"), Observation("a", True), Observation("b"),
                                 Observation("c", True)]), max_size=20))
def test_observations_round_trip_through_events(word: list[Observation]) -> None:
    events = [event_from_observation(o, ABC, index=i) for i, o in enumerate(word)]
    text = "\n".join(format_event(e) for e in events)
    assert events_to_word(read_events(io.StringIO(text), "jsonl"), ABC) == tuple(word)


# a single absurd input is a ParseError naming its line, never another exception (issue 6)
_HUGE = "1" + "0" * 400


@pytest.mark.parametrize(("line", "problem"), [
    ('{"label": "a", "dir": 1, "t": ' + _HUGE + "}", "'t' must be finite"),
    ("[" * 200_000, "nested too deeply"),
    ('{"label": "a", "seq": ' + "9" * 5000 + "}", "not valid JSON"),
    ('{"label": "a", "dir": 1, "seq": 9223372036854775808}', "between 0 and 2**63 - 1"),
    ('{"label": "a", "dir": 1, "seq": -1}', "between 0 and 2**63 - 1"),
    # a lone surrogate cannot be stored, logged or printed: bad input, not a crash later
    ('{"label": "a", "dir": 1, "source": "door\\ud800"}', "'source' is not valid Unicode"),
    ('{"label": "a\\udfff", "dir": 1}', "'label' is not valid Unicode"),
])
def test_absurd_lines_are_parse_errors(line: str, problem: str) -> None:
    with pytest.raises(ParseError, match="position 4") as info:  # index 3, counted from 1
        parse_event(line, 3)
    assert problem in info.value.problem and info.value.index == 3


def test_text_beyond_ascii_is_kept() -> None:
    e = parse_event('{"label": "\u00e9", "dir": 1, "source": "porte d\u2019entr\u00e9e"}', 0)
    assert (e.label, e.source) == ("é", "porte d’entrée")


def test_seq_range_edges_are_kept() -> None:
    assert parse_event('{"label": "a", "seq": 9223372036854775807}', 0).seq == 2**63 - 1
    assert parse_event({"label": "a", "seq": "0"}, 0).seq == 0


def test_huge_integer_time_in_a_mapping_is_not_spelled_out() -> None:
    with pytest.raises(ParseError, match="an integer of") as info:
        parse_event({"label": "a", "t": 10**5000}, 1)
    assert len(str(info.value)) < 200
