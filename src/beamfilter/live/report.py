"""One-file HTML reports of a sensor word or an event log (``beamfilter report``).

The file is self-contained: the floor plan is inline SVG, the script and style are inline, and
nothing is fetched from anywhere (it opens from a USB stick on an offline machine). It shows:

- the plan, with a step slider (and a play button): after event ``k`` the regions the filter
  allows are filled, and — when the whole word is consistent — the regions still possible given
  the *whole* word (smoothing, docs/filters.md) are outlined;
- the list of events, the current one marked, impossible ones flagged;
- summaries: number of events, the final possible regions, whether the word is consistent (else
  the first impossible event and the last non-empty state), the exact number of possible region
  sequences, inputs of the log that could not be read, and — when a basepoint is given and the
  topology layer is present — the possible homotopy classes and winding numbers of the loop.

Impossible events are handled by the same policy as in ``beamfilter watch`` (default ``reset``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from html import escape
from pathlib import Path
from typing import TYPE_CHECKING, Any

from beamfilter.errors import BeamfilterError
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.io.logs import Event, event_observation
from beamfilter.io.sources.base import Received, Rejected
from beamfilter.live.counts import decimal_text, format_count
from beamfilter.live.plan import PLAN_CSS, plan_svg
from beamfilter.live.tracker import Tracker
from beamfilter.observation import Observation, Word
from beamfilter.plan import Plan
from beamfilter.words import Alphabet, parse_word

if TYPE_CHECKING:
    from beamfilter.live.store import Store

__all__ = ["ReportData", "build_report", "log_input", "report_html", "word_input"]

_SQLITE_MAGIC = b"SQLite format 3\x00"


@dataclass
class ReportData:
    """The inputs of a report: the word, the events behind it, and what could not be read."""

    word: Word
    events: list[dict[str, Any]] = field(default_factory=list)
    rejected: list[dict[str, Any]] = field(default_factory=list)
    name: str = "word"
    #: A state file's gaps (events never received) and quarantined events.
    gaps: list[dict[str, Any]] = field(default_factory=list)
    quarantined: list[dict[str, Any]] = field(default_factory=list)


def word_input(text: str, reader: Plan | Alphabet, *, bounce: bool = False) -> ReportData:
    """A report of a sensor word given as text (docs/filters.md), as the beams report it.

    With a :class:`~beamfilter.plan.Plan` the word is read over :attr:`Plan.alphabet
    <beamfilter.plan.Plan.alphabet>` and, for a plan with paired beams, paired as
    :meth:`Plan.word <beamfilter.plan.Plan.word>` pairs it (``bounce`` drops half crossings), so
    that it is a word over :attr:`Plan.graph <beamfilter.plan.Plan.graph>`; with an alphabet it
    is read as it is.

    Raises
    ------
    ParseError
        For an unknown label or a bad direction mark; :class:`~beamfilter.errors.PairingError`
        for a word paired beams cannot have produced.

    Examples
    --------
    >>> import beamfilter as bf
    >>> plan = bf.examples.plan("fig4")
    >>> [e["observation"] for e in word_input("d a b", plan).events]
    ['d', 'a']
    """
    if isinstance(reader, Plan):
        return _paired(word_input(text, reader.alphabet), reader, bounce)
    word = parse_word(text, reader)
    return ReportData(word, [{"observation": str(o)} for o in word], [], "word")


def log_input(path: str | Path, reader: Plan | Alphabet, *, bounce: bool = False) -> ReportData:
    """A report of a log file (JSON Lines, CSV, word text) or of a watcher's state file.

    Lines that cannot be read, unknown labels and bad directions are listed, not fatal. With a
    :class:`~beamfilter.plan.Plan`, a log is paired like :func:`word_input`'s word, while a state
    file, which holds the watcher's events over :attr:`Plan.graph
    <beamfilter.plan.Plan.graph>` already, is read as it is.
    """
    p = Path(path)
    if not p.exists():
        raise BeamfilterError(f"log file {str(p)!r} does not exist")
    with p.open("rb") as fh:
        head = fh.read(len(_SQLITE_MAGIC))
    if isinstance(reader, Plan):
        if head == _SQLITE_MAGIC:
            return _state_input(p, Alphabet.of(reader.paired_environment))
        return _paired(log_input(p, reader.alphabet), reader, bounce)
    alphabet = reader
    if head == _SQLITE_MAGIC:
        return _state_input(p, alphabet)
    from beamfilter.io.sources.files import FileSource

    src = FileSource(p, alphabet=alphabet)
    items = src.poll(0.0)
    src.close()
    word: list[Observation] = []
    events: list[dict[str, Any]] = []
    rejected: list[dict[str, Any]] = []
    for item in items:
        if isinstance(item, Rejected):
            rejected.append({"position": item.position, "raw": item.raw, "reason": item.reason})
            continue
        assert isinstance(item, Received)
        e = item.event
        try:
            obs = event_observation(e, alphabet, len(word))
        except BeamfilterError as exc:
            rejected.append({"position": item.position, "raw": _raw(e),
                             "reason": getattr(exc, "problem", str(exc))})
            continue
        word.append(obs)
        events.append(_event_json(e, str(obs), item.position))
    return ReportData(tuple(word), events, rejected, p.name)


def _paired(data: ReportData, plan: Plan, bounce: bool) -> ReportData:
    """``data`` (read as the beams report it) over ``plan.graph``: each pair's two crossings one
    directed crossing, at the event that completed it."""
    if not plan.paired:
        return data
    pairing = plan.pair(data.word, bounce=bounce)
    events = [{**data.events[s], "observation": str(o)}
              for s, o in zip(pairing.sources, pairing.word, strict=True)]
    return replace(data, word=pairing.word, events=events)


def _state_input(path: Path, alphabet: Alphabet) -> ReportData:
    import sqlite3

    from beamfilter.live.store import Store, damaged

    store = Store(path, readonly=True)
    try:
        store.verify()
        return _read_state(store, path, alphabet)
    except sqlite3.DatabaseError as exc:
        raise damaged(path, exc) from exc
    finally:
        store.close()


def _read_state(store: Store, path: Path, alphabet: Alphabet) -> ReportData:
    word: list[Observation] = []
    events: list[dict[str, Any]] = []
    for ev in store.events_after(0):
        word.append(alphabet.observation(ev.observation, len(word)))
        events.append({"observation": ev.observation, "seq": ev.seq, "t": ev.t,
                       "source": ev.source, "position": ev.position})
    rejected = [{"position": f"{r['source']} {r['position']}", "raw": r["raw"],
                 "reason": r["reason"]} for r in store.latest_rejected(1000)]
    return ReportData(tuple(word), events, rejected, path.name,
                      [g.to_json() for g in store.gaps()],
                      store.quarantine(1000))


def _raw(e: Event) -> str:
    return e.label + ("" if e.dir is None else f" dir {e.dir}")


def _event_json(e: Event, obs: str, position: str) -> dict[str, Any]:
    out: dict[str, Any] = {"observation": obs, "position": position}
    if e.seq is not None:
        out["seq"] = e.seq
    if e.t is not None:
        out["t"] = e.t
    if e.source is not None:
        out["source"] = e.source
    return out


def build_report(plan: Plan | RegionGraph, data: ReportData, *,
                 initial: Sequence[str] | None = None,
                 bounce: bool | frozenset[str] = False, policy: str = "reset",
                 basepoint: tuple[float, float] | None = None) -> dict[str, Any]:
    """Everything the page shows, as JSON-ready data.

    ``plan`` is the plan the report answers in (its :attr:`~beamfilter.plan.Plan.graph`: for a
    plan with paired beams, that of the paired environment, so ``data.word`` is a word over it),
    or a region graph.

    Returns ``{"regions", "steps", "summary", "events", "rejected"}``; ``steps[k]`` (``k`` from
    0, the initial state, to the number of events) has ``possible`` and ``smoothed`` as hex
    bitmasks over region indices, and ``flag``.

    Examples
    --------
    >>> import beamfilter as bf
    >>> plan = bf.examples.plan("fig7")
    >>> rep = build_report(plan, word_input("a b a'", plan.alphabet))
    >>> [s["possible"] for s in rep["steps"]], rep["summary"]["final"]
    (['f', 'a', 'a', '5'], ['r1', 'r3'])
    >>> rep["summary"]["consistent"], rep["summary"]["sequences"]
    (True, '2')
    """
    graph = plan.graph if isinstance(plan, Plan) else plan
    if isinstance(plan, Plan):  # never a bounce for a pair's own crossing, as in `filter`
        bounce = plan.bounce_labels(bool(bounce))
    tracker = Tracker(graph, initial, bounce=bounce, policy=policy)
    steps: list[dict[str, Any]] = [{"possible": format(tracker.state.mask, "x"), "flag": None}]
    first_impossible: int | None = None
    last_state: list[str] | None = None
    for k, obs in enumerate(data.word):
        before = tracker.state
        step = tracker.apply(obs, k)
        if step.impossible and first_impossible is None:
            first_impossible = k
            last_state = list(before.ids)
        steps.append({"possible": format(step.possible.mask, "x"),
                      "flag": "impossible" if step.impossible else None})
    summary: dict[str, Any] = {
        "events": len(data.word),
        "final": list(tracker.state.ids),
        "consistent": tracker.consistent,
        "impossible": tracker.impossible,
        "first_impossible": first_impossible,
        "last_state_before": last_state,
        "policy": policy,
        "rejected": len(data.rejected),
        "gaps": len(data.gaps),
        "quarantined": len(data.quarantined),
    }
    if tracker.consistent:
        h = PossibleSequences(graph, data.word, initial, bounce=bounce)
        summary["sequences"] = decimal_text(h.count())
        for k, layer in enumerate(h.smooth()):
            steps[k]["smoothed"] = format(layer.mask, "x")
    else:
        summary["sequences"] = "0"
        summary["sequences_note"] = "the whole word is impossible, so no sequence produces it"
    extras = _topology(graph, data.word, basepoint) if basepoint is not None else {}
    if extras:
        summary["topology"] = extras
    return {"regions": list(graph.region_ids), "steps": steps, "summary": summary,
            "events": data.events, "rejected": data.rejected, "gaps": data.gaps,
            "quarantine": data.quarantined}


def _topology(graph: RegionGraph, word: Word, basepoint: tuple[float, float]) -> dict[str, Any]:
    """Homotopy classes and winding numbers of the word as a loop at ``basepoint``."""
    # imported here: the topology layer is only loaded when a basepoint asks for it
    from beamfilter.topology.homotopy import homotopy_classes, winding_vectors

    try:
        classes = homotopy_classes(graph, word, basepoint)
        winding = winding_vectors(graph, word, basepoint)
    except BeamfilterError as exc:
        return {"error": str(exc)}
    out: dict[str, Any] = {
        "basepoint": list(basepoint),
        "method": classes.method,
        "classes": classes.count(),
        "examples": [str(w) for w in list(classes.classes.enumerate(5))]
        if hasattr(classes.classes, "enumerate") else [],
        "winding": winding.vectors[:20],
        "sufficient": classes.sufficient,
        "undetermined": list(classes.undetermined),
    }
    return out


_REPORT_CSS = """
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.4 system-ui, sans-serif; color: #1d2733; background: #f5f7fa; }
header { padding: .7rem 1.2rem; background: #1d3557; color: #fff; }
header h1 { margin: 0; font-size: 1.2rem; }
main { display: grid; grid-template-columns: minmax(0, 3fr) minmax(16rem, 2fr); gap: 1rem;
  padding: 1rem 1.2rem; }
.card { background: #fff; border-radius: .5rem; padding: .8rem 1rem; margin-bottom: 1rem;
  box-shadow: 0 1px 3px rgba(0,0,0,.12); }
.card h2 { font-size: 1rem; margin: 0 0 .5rem; }
.controls { display: flex; gap: .6rem; align-items: center; margin: .5rem 0; }
.controls input[type=range] { flex: 1; }
.plan .region.smoothed { stroke: #1d3557; stroke-width: 4; }
.facts { display: grid; grid-template-columns: auto 1fr; gap: .2rem .8rem; margin: 0; }
.facts dt { color: #555; } .facts dd { margin: 0; overflow-wrap: anywhere; }
.ok { color: #1e7a44; font-weight: 600; } .bad { color: #b0241b; font-weight: 600; }
table { width: 100%; border-collapse: collapse; font-size: .85rem; }
th, td { text-align: left; padding: .15rem .4rem; border-bottom: 1px solid #eef0f3; }
tr.current td { background: #ffe8cc; } tr.flagged td { color: #b0241b; }
#events-box { max-height: 24rem; overflow: auto; }
.muted { color: #667; }
@media (max-width: 800px) { main { grid-template-columns: 1fr; } }
"""

_REPORT_JS = """
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("report-data").textContent);
  const $ = (id) => document.getElementById(id);
  const paths = Array.from(document.querySelectorAll("#plan path.region"));
  const index = new Map(data.regions.map((id, i) => [id, i]));
  const bits = (hex) => BigInt("0x" + hex);
  const has = (mask, id) => ((mask >> BigInt(index.get(id))) & 1n) === 1n;
  const slider = $("step");
  const rows = Array.from(document.querySelectorAll("#events tbody tr"));
  function ids(mask) { return data.regions.filter((id) => has(mask, id)); }
  function show(k) {
    const s = data.steps[k];
    const mask = bits(s.possible);
    const smooth = s.smoothed === undefined ? null : bits(s.smoothed);
    for (const p of paths) {
      const id = p.dataset.region;
      p.classList.toggle("possible", has(mask, id));
      p.classList.toggle("smoothed", smooth !== null && has(smooth, id));
    }
    $("step-label").textContent = k === 0 ? "start" : "after event " + k + " of " +
      (data.steps.length - 1);
    const ev = k === 0 ? null : data.events[k - 1];
    $("step-obs").textContent = ev ? ev.observation + (ev.position ? " (" + ev.position + ")"
      : "") : "—";
    $("step-possible").textContent = ids(mask).join(" ") || "—";
    $("step-smoothed").textContent = smooth === null ? "(word inconsistent)" :
      ids(smooth).join(" ");
    $("step-flag").textContent = s.flag ? "impossible: policy " + data.summary.policy : "";
    rows.forEach((r, i) => r.classList.toggle("current", i === k - 1));
    if (k > 0 && rows[k - 1]) rows[k - 1].scrollIntoView({ block: "nearest" });
    document.body.dataset.step = String(k);
  }
  slider.addEventListener("input", () => show(Number(slider.value)));
  let timer = null;
  $("play").addEventListener("click", () => {
    if (timer) { clearInterval(timer); timer = null; $("play").textContent = "play"; return; }
    if (Number(slider.value) >= Number(slider.max)) slider.value = "0";
    $("play").textContent = "pause";
    timer = setInterval(() => {
      const k = Number(slider.value) + 1;
      if (k > Number(slider.max)) { clearInterval(timer); timer = null;
        $("play").textContent = "play"; return; }
      slider.value = String(k); show(k);
    }, 400);
  });
  show(Number(slider.value));
})();
"""


def _fact(dt: str, dd: str, cls: str | None = None) -> str:
    attr = f' class="{cls}"' if cls else ""
    return f"<dt>{escape(dt)}</dt><dd{attr}>{escape(dd)}</dd>"


def report_html(plan: Plan | RegionGraph, report: dict[str, Any], *, title: str) -> str:
    """The self-contained HTML page of a :func:`build_report` result, over the same plan (or
    region graph)."""
    graph = plan.graph if isinstance(plan, Plan) else plan
    s = report["summary"]
    n = len(report["steps"]) - 1
    svg = plan_svg(graph.decomposition, element_id="plan", title=title)
    facts = [_fact("events", str(s["events"])),
             _fact("possible at the end", " ".join(s["final"]) or "—")]
    gaps = s.get("gaps", 0)
    with_gaps = f", with {gaps} gap{'s' if gaps != 1 else ''}" if gaps else ""
    if s["consistent"]:
        facts.append(_fact("word", "consistent" + with_gaps, "bad" if gaps else "ok"))
    else:
        first = s["first_impossible"] + 1
        facts.append(_fact("word", f"inconsistent: first impossible event {first} "
                                   f"(of {s['events']}), {s['impossible']} in all{with_gaps}",
                           "bad"))
        facts.append(_fact("last state before it", " ".join(s["last_state_before"] or [])))
        facts.append(_fact("policy", s["policy"]))
    facts.append(_fact("possible region sequences", format_count(s["sequences"])))
    if s["rejected"]:
        facts.append(_fact("unreadable inputs", str(s["rejected"])))
    if s.get("quarantined"):
        facts.append(_fact("quarantined (seq jumps, not applied)", str(s["quarantined"])))
    topo = s.get("topology")
    if topo:
        if "error" in topo:
            facts.append(_fact("homotopy", topo["error"]))
        else:
            facts.append(_fact("homotopy classes (loop at "
                               f"{topo['basepoint'][0]:g}, {topo['basepoint'][1]:g})",
                               f"{topo['classes']} ({topo['method']} method)"))
            if topo["examples"]:
                facts.append(_fact("for example", ", ".join(topo["examples"])))
            facts.append(_fact("winding numbers", "; ".join(
                ", ".join(f"{k}: {v}" for k, v in vec.items()) for vec in topo["winding"])
                or "—"))
            if topo["undetermined"]:
                facts.append(_fact("undetermined obstacles", ", ".join(topo["undetermined"])))
    rows = []
    for k, e in enumerate(report["events"]):
        flag = report["steps"][k + 1]["flag"]
        cls = ' class="flagged"' if flag else ""
        rows.append(f"<tr{cls}><td>{k + 1}</td><td>{escape(e['observation'])}</td>"
                    f"<td>{escape(str(e.get('seq', '')))}</td>"
                    f"<td>{escape(str(e.get('position', '')))}</td>"
                    f"<td>{'impossible' if flag else ''}</td></tr>")
    rejected = "".join(f"<tr><td>{escape(r['position'])}</td><td>{escape(r['raw'])}</td>"
                       f"<td>{escape(r['reason'])}</td></tr>" for r in report["rejected"])
    missing = "".join(f"<tr><td>{escape(g['source'])}</td><td>{g['first']}</td>"
                      f"<td>{g['last']}</td><td>{g['last'] - g['first'] + 1}</td></tr>"
                      for g in report.get("gaps", ()))
    payload = json.dumps(report, allow_nan=False).replace("</", "<\\/")
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{escape(title)}</title>
<style>{PLAN_CSS}{_REPORT_CSS}</style></head>
<body>
<header><h1>{escape(title)}</h1></header>
<main>
<section class="card">
{svg}
<div class="controls">
<button id="play" type="button">play</button>
<input id="step" type="range" min="0" max="{n}" value="{n}" aria-label="step">
<span id="step-label"></span>
</div>
<dl class="facts">
<dt>observation</dt><dd id="step-obs"></dd>
<dt>possible (filter)</dt><dd id="step-possible"></dd>
<dt>possible (whole word)</dt><dd id="step-smoothed"></dd>
<dt></dt><dd id="step-flag" class="bad"></dd>
</dl>
<p class="muted">Filled: regions the filter allows after this event. Outlined: regions still
possible given the whole word (smoothing).</p>
</section>
<section>
<div class="card"><h2>Summary</h2><dl class="facts" id="summary">{"".join(facts)}</dl></div>
<div class="card"><h2>Events</h2><div id="events-box"><table id="events"><thead><tr><th>#</th>
<th>observation</th><th>seq</th><th>where</th><th></th></tr></thead><tbody>{"".join(rows)}
</tbody></table></div></div>
{"<div class='card'><h2>Gaps: events never received</h2><table id='gaps'><thead><tr>"
 "<th>source</th><th>first seq</th><th>last seq</th><th>missing</th></tr></thead><tbody>"
 + missing + "</tbody></table></div>" if missing else ""}
{"<div class='card'><h2>Unreadable inputs</h2><table id='rejected'><thead><tr><th>where</th>"
 "<th>input</th><th>reason</th></tr></thead><tbody>" + rejected + "</tbody></table></div>"
 if rejected else ""}
</section>
</main>
<script type="application/json" id="report-data">{payload}</script>
<script>{_REPORT_JS}</script>
</body></html>
"""
