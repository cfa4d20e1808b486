"""Sources: files and stdin (JSON Lines, CSV, words, follow mode), serial character maps and
decoding, debouncing, and source specifications."""

from __future__ import annotations

import io
import os
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from live_helpers import example

from beamfilter.io.logs import Event
from beamfilter.io.sources import (
    Debouncer,
    Received,
    Rejected,
    SourceError,
    open_source,
    source_kind,
)
from beamfilter.io.sources.files import FileSource, LineParser, StdinSource
from beamfilter.io.sources.mqtt import parse_mqtt_url
from beamfilter.io.sources.serial import CharMap, encode_word, split_serial_url
from beamfilter.observation import Observation
from beamfilter.words import Alphabet

ABC = Alphabet({"a": False, "b": True, "c": True})


def _events(items: list) -> list[Event]:
    return [i.event for i in items if isinstance(i, Received)]


def _poll_all(src, rounds: int = 50, timeout: float = 0.05) -> list:
    out: list = []
    for _ in range(rounds):
        out += src.poll(timeout)
        if src.finished:
            break
    return out


# --------------------------------------------------------------------------------------------
# files


def test_jsonl_file_bad_lines_are_rejected_with_their_line(tmp_path: Path) -> None:
    p = tmp_path / "log.jsonl"
    p.write_text('{"label": "a"}\n\n# a comment\n{"label": "b", "dir": 2}\nnot json\n'
                 '{"label": "c", "dir": -1, "seq": 40}\n')
    items = _poll_all(FileSource(p))
    rejected = [i for i in items if isinstance(i, Rejected)]
    assert [(r.position, "dir" in r.reason or "JSON" in r.reason) for r in rejected] == [
        ("line 3", True), ("line 4", True)]
    events = _events(items)
    # events without a seq get their line number, so reading the file again is idempotent
    assert [(e.label, e.seq) for e in events] == [("a", 0), ("c", 40)]
    assert all(e.source == f"file:{p.resolve()}" for e in events)


def test_whole_file_in_seq_order_when_every_event_has_one(tmp_path: Path) -> None:
    p = tmp_path / "log.jsonl"
    p.write_text("".join(f'{{"label": "a", "seq": {s}}}\n' for s in (3, 1, 2)))
    assert [e.seq for e in _events(_poll_all(FileSource(p)))] == [1, 2, 3]


def test_csv_and_word_files(tmp_path: Path) -> None:
    csv_file = tmp_path / "log.csv"
    csv_file.write_text("t,label,dir\n0.5,b,-1\n1,a,\n2,,1\n")
    items = _poll_all(FileSource(csv_file))
    assert [(e.label, e.dir, e.t) for e in _events(items)] == [("b", -1, 0.5), ("a", None, 1.0)]
    assert [r.position for r in items if isinstance(r, Rejected)] == ["line 3"]
    word = tmp_path / "w.txt"
    word.write_text("ab'c\nzz a\n")
    items = _poll_all(FileSource(word, alphabet=ABC))
    assert [(e.label, e.dir, e.seq) for e in _events(items)] == [
        ("a", None, 0), ("b", -1, 1), ("c", 1, 2), ("a", None, 4)]
    assert [(r.position, r.raw) for r in items if isinstance(r, Rejected)] == [
        ("token 3 (line 1)", "zz")]


def test_follow_mode_waits_for_whole_lines(tmp_path: Path) -> None:
    p = tmp_path / "grows.jsonl"
    src = open_source(f"file:{p}?follow=1")
    assert src.poll(0.05) == [] and not src.finished  # the file does not exist yet
    with p.open("w") as fh:
        fh.write('{"label": "a"}\n{"label": ')
        fh.flush()
        assert [e.label for e in _events(src.poll(0.2))] == ["a"]
        fh.write('"b"}\n')
        fh.flush()
        assert [e.label for e in _events(src.poll(0.5))] == ["b"]
    assert not src.finished
    src.close()


def test_stdin_source_reads_a_stream_to_its_end() -> None:
    stream = io.BytesIO(b'{"label": "a"}\n\xff\xfe\n{"label": "b", "dir": 1}\n')
    src = StdinSource(stream)
    items = _poll_all(src, timeout=0.5)
    assert src.finished
    assert [e.label for e in _events(items)] == ["a", "b"]
    assert [(r.position, r.reason.startswith("not UTF-8")) for r in items
            if isinstance(r, Rejected)] == [("line 1", True)]
    # no seq from a pipe: the store numbers them, since a pipe cannot be recognised again
    assert all(e.seq is None for e in _events(items))


def test_line_parser_waits_for_a_csv_header() -> None:
    p = LineParser("x", "csv")
    assert isinstance(p.feed("t,dir", 0)[0], Rejected)
    assert p.feed("label,dir", 1) == []
    assert _events(p.feed("a,-1", 2))[0].dir == -1


# --------------------------------------------------------------------------------------------
# specifications


def test_source_specifications() -> None:
    assert [source_kind(s) for s in ("-", "mqtt://h/t", "serial:/dev/x", "file:a")] == [
        "stdin", "mqtt", "serial", "file"]
    with pytest.raises(SourceError, match="unknown source"):
        source_kind("http://example.org")
    spec = parse_mqtt_url("mqtt://[::1]:1999/site/+/beams?qos=0&client_id=w&clean=0")
    assert (spec.host, spec.port, spec.topic, spec.qos, spec.client_id, spec.clean_session) == (
        "::1", 1999, "site/+/beams", 0, "w", False)
    assert parse_mqtt_url("mqtt://broker/a%23").topic == "a#"
    assert parse_mqtt_url("mqtt://broker/t").port == 1883
    for bad, what in [("mqtt://h:1883", "no topic"), ("mqtt://h:x/t", "port"),
                      ("mqtt://h/t?qos=2", "qos"), ("mqtt://h/t?foo=1", "unknown option")]:
        with pytest.raises(SourceError, match=what):
            parse_mqtt_url(bad)
    assert parse_mqtt_url("mqtt://[::1]/t").name == "mqtt://[::1]:1883/t"


def test_mqtt_credentials_and_tls_in_the_url(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("BEAMFILTER_MQTT_PASSWORD", raising=False)
    spec = parse_mqtt_url("mqtts://door:p%40ss@broker.lan/beams?ca=/etc/ca.pem&insecure=1")
    assert (spec.username, spec.password, spec.tls, spec.port, spec.ca, spec.insecure) == (
        "door", "p@ss", True, 8883, "/etc/ca.pem", True)
    assert spec.name == "mqtts://broker.lan:8883/beams" and "p@ss" not in repr(spec)
    assert parse_mqtt_url("mqtt://door@h/t").password is None
    monkeypatch.setenv("BEAMFILTER_MQTT_PASSWORD", "from-env")
    assert parse_mqtt_url("mqtt://door@h/t").password == "from-env"
    assert parse_mqtt_url("mqtt://door:given@h/t").password == "given"
    assert source_kind("mqtts://h/t") == "mqtt"
    # errors show the URL without its password
    for bad, what in [("mqtt://door:hunter2@h/t?qos=7", "qos"),
                      ("mqtt://door:hunter2@h/t?ca=x.pem", "TLS options"),
                      ("mqtt://:hunter2@h/t", "no user name")]:
        with pytest.raises(SourceError, match=what) as info:
            parse_mqtt_url(bad)
        assert "hunter2" not in str(info.value)


def test_serial_specifications() -> None:
    assert split_serial_url("/dev/ttyUSB0?baud=115200") == ("/dev/ttyUSB0", {"baudrate": 115200})
    with pytest.raises(SourceError, match="baud"):
        split_serial_url("/dev/ttyUSB0?baud=fast")
    with pytest.raises(SourceError, match="unknown option"):
        split_serial_url("/dev/ttyUSB0?parity=E")
    with pytest.raises(SourceError, match="does not exist"):
        open_source("file:/no/such/file.jsonl")
    with pytest.raises(SourceError, match="cannot open serial port"):
        open_source("serial:/no/such/tty", alphabet=ABC)


# --------------------------------------------------------------------------------------------
# serial character maps


def test_charmap_presets_and_entries() -> None:
    m = CharMap.parse(None, ABC)
    assert m.single == {"a": ("a", None), "b": ("b", 1), "B": ("b", -1), "c": ("c", 1),
                        "C": ("c", -1)}
    pair = CharMap.parse("pair,c=+/-", ABC)
    assert pair.pairs == {"b": ("b", "B")} and pair.single["-"] == ("c", -1)
    assert CharMap.parse("c=+-", ABC).pairs["c"] == ("+", "-")
    for spec, what in [("case,a=b", "used by both"), ("zz", "unknown preset"),
                       ("q=x", "unknown label"), ("b=x", "needs P/N"), ("b=xx", "different"),
                       ("a=\x01", "printable")]:
        with pytest.raises(SourceError, match=what):
            CharMap.parse(spec, ABC)
    with pytest.raises(SourceError, match="longer than one character"):
        CharMap.parse(None, Alphabet({"door": False}))
    with pytest.raises(SourceError, match="no other case"):
        CharMap.parse(None, Alphabet({"1": True}))
    assert CharMap.parse("door=d", Alphabet({"door": False})).single == {"d": ("door", None)}


def _obs(label: str, negative: bool) -> Observation:
    return Observation(label, negative and ABC.directed[label])


observations = st.builds(_obs, st.sampled_from(["a", "b", "c"]), st.booleans())


@given(word=st.lists(observations, max_size=40), preset=st.sampled_from(["case", "pair"]),
       noise=st.lists(st.binary(min_size=0, max_size=3), max_size=40),
       chunk=st.integers(min_value=1, max_value=7))
def test_decoding_gives_back_the_word_and_counts_every_garbage_byte(
        word: list[Observation], preset: str, noise: list[bytes], chunk: int) -> None:
    m = CharMap.parse(preset, ABC)
    known = {ord(c) for c in m.characters} | set(b"\r\n \t")
    junk = [bytes(b for b in n if b not in known) for n in noise]
    stream = b""
    for k, o in enumerate(word):
        stream += m.encode(o).encode() + (junk[k] if k < len(junk) else b"")
    d = m.decoder("test")
    items: list = []
    for i in range(0, len(stream), chunk):  # however the bytes are split across reads
        items += d.feed(stream[i:i + chunk], 0.0)
    items += d.flush(0.0)
    got = [Observation(e.label, e.dir == -1) for e in _events(items)]
    assert got == word
    garbage = sum(r.count for r in items if isinstance(r, Rejected))
    assert garbage == sum(len(j) for j in junk[:len(word)]) == d.garbage


def test_unpaired_halves_are_reported_not_applied() -> None:
    m = CharMap.parse("pair", ABC)
    d = m.decoder("t")
    items = d.feed(b"bb" + b"cC" + b"c" + b"a" + b"Bb", 0.0) + d.flush(0.0)
    assert [(e.label, e.dir) for e in _events(items)] == [("c", 1), ("a", None), ("b", -1)]
    reasons = [r.reason for r in items if isinstance(r, Rejected)]
    assert len(reasons) == 2 and all("unpaired half" in r for r in reasons)
    assert "backed out" in reasons[0] and "another beam" in reasons[1]


def test_loop_serial_source_end_to_end() -> None:
    loaded = example("fig3b")
    src = open_source("serial:loop://?baud=115200", alphabet=loaded.alphabet)
    word = (Observation("a"), Observation("a", True), Observation("b"))
    src.port.write(encode_word(word, CharMap.parse(None, loaded.alphabet)) + b"\x00!")
    items: list = []
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not any(isinstance(i, Rejected) for i in items):
        items += src.poll(0.1)
    src.close()
    assert [Observation(e.label, e.dir == -1) for e in _events(items)] == list(word)
    assert src.stats["garbage_bytes"] == 2
    assert [r.position for r in items if isinstance(r, Rejected)] == ["byte 3"]


def test_serial_source_reports_garbage_held_back_when_the_line_goes_quiet() -> None:
    import serial

    port = serial.serial_for_url("loop://", timeout=0.05)
    from beamfilter.io.sources.serial import SerialSource

    src = SerialSource(port, CharMap.parse(None, ABC), quiet=0.0)
    port.write(b"a??")
    items = src.poll(0.1)
    items += src.poll(0.05)
    assert [e.label for e in _events(items)] == ["a"]
    assert [r.count for r in items if isinstance(r, Rejected)] == [2]


# --------------------------------------------------------------------------------------------
# debouncing


def test_debounce_is_a_lockout_per_source_and_label() -> None:
    d = Debouncer(0.05)
    stream = [("a", "s1", 0.0), ("a", "s1", 0.02), ("b", "s1", 0.03), ("a", "s2", 0.03),
              ("a", "s1", 0.049), ("a", "s1", 0.051), ("a", "s1", 0.08)]
    kept = [d.check(Event(label, source=src, t=t), t) is None for label, src, t in stream]
    assert kept == [True, False, True, True, False, True, False]
    assert Debouncer(0).check(Event("a", t=0.0), 0.0) is None
    with pytest.raises(SourceError):
        Debouncer(-1)


def test_debounce_uses_receipt_time_without_t() -> None:
    d = Debouncer(1.0)
    assert d.check(Event("a"), 10.0) is None
    assert d.check(Event("a"), 10.5) is not None
    assert d.check(Event("a"), 11.2) is None


def test_file_source_env_unrelated_files_are_closed(tmp_path: Path) -> None:
    p = tmp_path / "x.jsonl"
    p.write_text('{"label": "a"}\n')
    src = FileSource(p)
    _poll_all(src)
    assert src.finished and src._fh is None
    os.remove(p)  # nothing keeps the file open


def test_absurd_lines_are_rejected_not_fatal(tmp_path: Path) -> None:
    log = tmp_path / "bad.jsonl"
    log.write_text('{"label":"a","dir":1,"t":1' + "0" * 400 + "}\n" + "[" * 200_000 + "\n"
                   '{"label":"b","dir":1,"seq":9223372036854775808}\n{"label":"a"}\n')
    src = FileSource(log)
    items = src.poll(0.1)
    rejected = [i for i in items if isinstance(i, Rejected)]
    assert [r.position for r in rejected] == ["line 0", "line 1", "line 2"]
    # the replay key names the line in this file: its position and the file's incarnation
    ids = {r.replay_key.partition("@")[2] for r in rejected if r.replay_key}
    assert len(ids) == 1 and len(ids.pop()) == 10
    assert all(r.replay_key and r.replay_key.startswith(r.position + "@") for r in rejected)
    assert [e.label for e in _events(items)] == ["a"]


def test_any_exception_from_one_line_becomes_a_rejected_record(monkeypatch) -> None:
    import beamfilter.io.sources.lines as lines

    def broken(*args, **kwargs):
        raise KeyError("surprise")

    monkeypatch.setattr(lines, "parse_event", broken)
    p = LineParser("demo", "jsonl")
    items = p.feed('{"label": "a"}', 4, 1.0)
    assert len(items) == 1 and isinstance(items[0], Rejected)
    assert items[0].position == "line 4" and items[0].replay_key == "line 4"
    assert "KeyError" in items[0].reason


def test_mqtt_absurd_messages_are_rejected_not_fatal() -> None:
    from beamfilter.io.sources.mqtt import MqttSource, _fast_event

    assert _fast_event('{"label":"a","dir":1,"t":1' + "0" * 400 + "}", 0) is None
    assert _fast_event("[" * 200_000, 0) is None
    assert _fast_event('{"label":"a","dir":1,"seq":9223372036854775808}', 0) is None
    assert _fast_event('{"label":"a","dir":1,"t":3,"seq":2}', 0) == Event("a", 1, 3.0, 2)
    src = MqttSource.__new__(MqttSource)  # no broker needed: only the message decoding runs
    src.name, src._messages = "mqtt", 0
    payloads = [b'{"label":"a","dir":1,"t":1' + b"0" * 400 + b"}", b"[" * 200_000,
                b'{"label":"a","dir":1,"seq":9223372036854775808}',
                b'{"label":"a","dir":1,"source":"\\ud83d"}', b'{"label":"a","dir":1}']
    items = [src._item((1, p, k, 1, "beams", 0.0)) for k, p in enumerate(payloads)]
    assert [type(i).__name__ for i in items] == ["Rejected"] * 4 + ["Received"]
    assert "not valid Unicode" in items[3].reason
    assert all(i.token == (1, k, 1) for k, i in enumerate(items))  # so they get acknowledged


def test_mqtt_any_exception_from_one_message_is_rejected(monkeypatch) -> None:
    import beamfilter.io.sources.mqtt as mqtt_mod

    def broken(*args, **kwargs):
        raise KeyError("surprise")

    monkeypatch.setattr(mqtt_mod, "_fast_event", broken)
    src = mqtt_mod.MqttSource.__new__(mqtt_mod.MqttSource)
    src.name, src._messages = "mqtt", 0
    item = src._item((1, b'{"label":"a"}', 7, 1, "beams", 0.0))
    assert isinstance(item, Rejected) and "KeyError" in item.reason and item.token == (1, 7, 1)
