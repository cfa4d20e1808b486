"""The dashboard and the report in a real headless Chromium (Playwright, the Debian browser):
the page shows the plan and follows the watcher as events arrive."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest
from live_helpers import example

from beamfilter.filters.region_filter import RegionFilter
from beamfilter.io.sources import open_source
from beamfilter.live.report import build_report, report_html, word_input
from beamfilter.live.server import Dashboard
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher
from beamfilter.simulate import simulate
from beamfilter.words import format_word, parse_word

pytestmark = pytest.mark.services
expect = pytest.importorskip("playwright.sync_api").expect

TIMEOUT_MS = 15_000


def _highlighted(page: Any) -> list[str]:
    return sorted(page.eval_on_selector_all(
        "#plan path.region.possible", "els => els.map(e => e.dataset.region)"))


def test_the_page_shows_the_plan_and_follows_events(chromium: Any, tmp_path: Path) -> None:
    loaded = example("fig3b")
    log = tmp_path / "log.jsonl"
    log.touch()
    watcher = Watcher(loaded.graph, open_source(f"file:{log}?follow=1"),
                      Store(tmp_path / "s.sqlite"))
    thread = threading.Thread(target=watcher.run, kwargs={"poll": 0.02}, daemon=True)
    thread.start()
    try:
        with Dashboard(watcher, loaded.decomposition, title="fig3b live") as dash:
            page = chromium.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(dash.url)
            page.wait_for_selector("#plan svg path.region", timeout=TIMEOUT_MS)
            assert page.locator("#plan path.region").count() == len(loaded.decomposition.regions)
            assert page.locator("#plan line.beam").count() == len(loaded.environment.beams)
            # the page's strict CSP forbids eval, so waits go through locators, not functions
            expect(page.locator("#link")).to_have_text("live", timeout=TIMEOUT_MS)
            assert page.text_content("#events-count") == "0"
            assert _highlighted(page) == list(loaded.graph.region_ids)  # anywhere at first
            word = parse_word("e a b", loaded.alphabet)
            with log.open("a") as fh:
                fh.write('{"label": "e"}\n{"label": "a", "dir": 1}\n{"label": "b"}\n')
                fh.write("garbage\n")
            expect(page.locator("#events-count")).to_have_text("3", timeout=TIMEOUT_MS)
            expect(page.locator("#rejected-count")).to_have_text("1", timeout=TIMEOUT_MS)
            expected = list(RegionFilter(loaded.graph).run(word).final.ids)
            assert _highlighted(page) == expected == list(watcher.snapshot().possible)
            chips = page.eval_on_selector_all("#possible .chip",
                                              "els => els.map(e => e.textContent)")
            assert chips == expected
            assert page.locator("#latest tbody tr").count() == 3
            assert page.text_content("#consistent") == "consistent"
            # an impossible event turns the verdict and shows the policy
            with log.open("a") as fh:
                fh.write('{"label": "e"}\n')
            expect(page.locator("#events-count")).to_have_text("4", timeout=TIMEOUT_MS)
            assert "inconsistent" in page.text_content("#consistent")
            assert page.is_visible("#impossible-card")
            assert errors == []
    finally:
        watcher.stop()
        thread.join(timeout=10)


def test_a_token_protected_page(chromium: Any, tmp_path: Path) -> None:
    loaded = example("fig1")
    watcher = Watcher(loaded.graph, open_source(f"file:{tmp_path / 'none.jsonl'}?follow=1"),
                      Store(None))
    with Dashboard(watcher, loaded.decomposition, token="t0k3n") as dash:
        page = chromium.new_page()
        response = page.goto(dash.url.split("?")[0])
        assert response is not None and response.status == 401
        page.goto(dash.url)
        page.wait_for_selector("#plan svg path.region", timeout=TIMEOUT_MS)
        expect(page.locator("#link")).to_have_text("live", timeout=TIMEOUT_MS)


def test_the_report_slider(chromium: Any, tmp_path: Path) -> None:
    loaded = example("fig3b")
    text = format_word(simulate(loaded.decomposition, 8, seed=3).word)
    rep = build_report(loaded.graph, word_input(text, loaded.alphabet))
    out = tmp_path / "report.html"
    out.write_text(report_html(loaded.graph, rep, title="slider"))
    page = chromium.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(out.as_uri())
    run = RegionFilter(loaded.graph).run(parse_word(text, loaded.alphabet))
    assert page.get_attribute("body", "data-step") == str(len(run.word))
    for k in (0, 2, 1, len(run.word)):
        page.eval_on_selector("#step", "(el, k) => { el.value = String(k); "
                              "el.dispatchEvent(new Event('input')); }", k)
        assert page.get_attribute("body", "data-step") == str(k)
        assert _highlighted(page) == list(run.states[k].ids)
    page.eval_on_selector("#step", "el => { el.value = '0'; "
                          "el.dispatchEvent(new Event('input')); }")
    page.click("#play")
    expect(page.locator("body")).not_to_have_attribute("data-step", "0", timeout=TIMEOUT_MS)
    page.click("#play")  # pause
    k = int(page.get_attribute("body", "data-step") or "-1")
    assert 0 < k <= len(run.word) and _highlighted(page) == list(run.states[k].ids)
    assert errors == []
