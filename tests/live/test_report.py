"""HTML reports: self-contained, every step equal to the filter and to smoothing, logs with bad
lines, state files as input."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st
from live_helpers import example

from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.io.logs import event_from_observation, format_event
from beamfilter.io.sources import open_source
from beamfilter.live.report import build_report, log_input, report_html, word_input
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher
from beamfilter.plan import Plan
from beamfilter.simulate import simulate
from beamfilter.words import Alphabet, format_word
from strategies import environments


class _Links(HTMLParser):
    """Every URL the page could fetch: src, href, action attributes and CSS url()."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []
        self.scripts_with_src = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for k, v in attrs:
            if k in ("src", "href", "action", "xlink:href", "data") and v:
                self.urls.append(v)
        if tag == "script" and any(k == "src" for k, _ in attrs):
            self.scripts_with_src += 1


def _mask(hex_text: str) -> set[str]:
    m = int(hex_text, 16)
    return {f"r{i + 1}" for i in range(m.bit_length()) if m >> i & 1}


def _payload(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="report-data">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1).replace("<\\/", "</"))


@settings(max_examples=15)
@given(env=environments(), seed=st.integers(0, 10_000))
def test_every_step_is_the_filter_and_the_smoothing(env, seed: int) -> None:
    plan = Plan(env)
    d, g = plan.decomposition, plan.graph
    sim = simulate(d, 15, seed=seed)
    rep = build_report(g, word_input(format_word(sim.word), Alphabet.of(env)))
    run = RegionFilter(g).run(sim.word)
    smooth = PossibleSequences(g, sim.word).smooth()
    assert len(rep["steps"]) == len(sim.word) + 1
    for k, step in enumerate(rep["steps"]):
        assert _mask(step["possible"]) == set(run.states[k].ids)
        assert _mask(step["smoothed"]) == set(smooth[k].ids)
        assert sim.regions[k] in _mask(step["smoothed"])  # the truth is never ruled out
    assert rep["summary"]["consistent"] and rep["summary"]["final"] == list(run.final.ids)
    assert int(rep["summary"]["sequences"]) == PossibleSequences(g, sim.word).count()


def test_the_page_is_self_contained(tmp_path: Path) -> None:
    loaded = example("fig3b")
    rep = build_report(loaded.graph, word_input("a' b e", loaded.alphabet), basepoint=(1, 1))
    html = report_html(loaded.graph, rep, title="a </script> title")
    links = _Links()
    links.feed(html)
    assert links.urls == [] and links.scripts_with_src == 0
    assert not re.search(r"url\((?!#)", html) and "@import" not in html  # url(#arrow) is local
    # the only "http" is the SVG namespace, which browsers never fetch
    assert set(re.findall(r"https?://[^\s\"'<>]+", html)) == {"http://www.w3.org/2000/svg"}
    assert html.count('<path class="region') == len(loaded.decomposition.regions)
    assert _payload(html)["summary"]["events"] == 3
    assert "a &lt;/script&gt; title" in html


def test_an_inconsistent_word_is_flagged_with_the_last_good_state() -> None:
    loaded = example("fig3b")
    # r1 holds the dangling beam e and borders a and b, not c
    start = ("r1",)
    rep = build_report(loaded.graph, word_input("e c c", loaded.alphabet), initial=start)
    s = rep["summary"]
    assert not s["consistent"] and s["first_impossible"] == 1 and s["impossible"] == 1
    assert s["last_state_before"] == ["r1"] and s["sequences"] == "0"
    assert [st["flag"] for st in rep["steps"]] == [None, None, "impossible", None]
    assert all("smoothed" not in st for st in rep["steps"])
    html = report_html(loaded.graph, rep, title="bad")
    assert "inconsistent: first impossible event 2" in html


def test_a_log_with_bad_lines_and_a_state_file(tmp_path: Path) -> None:
    loaded = example("fig1")
    sim = simulate(loaded.decomposition, 10, seed=5)
    log = tmp_path / "log.jsonl"
    lines = [format_event(event_from_observation(o, loaded.alphabet)) for o in sim.word]
    log.write_text("\n".join([*lines[:2], "{broken", '{"label": "nope"}', *lines[2:]]) + "\n")
    data = log_input(log, loaded.alphabet)
    assert data.word == sim.word
    assert [r["position"] for r in data.rejected] == ["line 2", "line 3"]
    rep = build_report(loaded.graph, data)
    assert rep["summary"]["rejected"] == 2 and sim.regions[-1] in rep["summary"]["final"]
    # a watcher's state file is a log too
    state = tmp_path / "s.sqlite"
    Watcher(loaded.graph, open_source(f"file:{log}"), Store(state)).run()
    from_state = log_input(state, loaded.alphabet)
    assert from_state.word == sim.word and len(from_state.rejected) == 2
