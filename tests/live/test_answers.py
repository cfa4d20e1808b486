"""Dashboard extras: several bodies and homotopy classes / winding numbers of the loop."""

from __future__ import annotations

from pathlib import Path

from live_helpers import example

from beamfilter.filters.bodies import BodiesFilter
from beamfilter.io.logs import event_from_observation, format_event
from beamfilter.io.sources import open_source
from beamfilter.live.answers import LiveAnswers
from beamfilter.live.store import Store
from beamfilter.live.watcher import Watcher
from beamfilter.simulate import simulate
from beamfilter.topology.homotopy import homotopy_classes, winding_vectors


def _finish(answers: LiveAnswers, possible: tuple[str, ...] | None = None) -> dict[str, str]:
    answers.answers(possible)
    if answers._worker is not None:
        answers._worker.join(timeout=60)
    return answers.answers(possible)


def test_homotopy_and_winding_of_a_loop(tmp_path: Path) -> None:
    loaded = example("fig3b")
    d, g = loaded.decomposition, loaded.graph
    sim = simulate(d, 12, seed=21, closed=True)
    base = sim.path[0]
    log = tmp_path / "log.jsonl"
    log.write_text("".join(format_event(event_from_observation(o, loaded.alphabet)) + "\n"
                           for o in sim.word))
    answers = LiveAnswers(g, basepoint=base, bodies=2, every=0.0)
    w = Watcher(g, open_source(f"file:{log}"), Store(tmp_path / "s.sqlite"), answers=answers)
    w.run()
    got = _finish(answers, w.snapshot().possible)
    classes = homotopy_classes(g, sim.word, base)
    key = next(k for k in got if k.startswith("homotopy classes"))
    assert got[key].startswith(f"{classes.count()}:")
    vectors = winding_vectors(g, sim.word, base).vectors
    assert got["winding numbers"].split(";")[0] == ", ".join(
        f"{k} {v:+d}" for k, v in vectors[0].items())
    assert got["bodies"] == str(BodiesFilter(g, 2).run(sim.word, "any").final)
    # a restart reads the log again: the same answers
    w.store.close()
    again = LiveAnswers(g, basepoint=base, bodies=2, every=0.0)
    w2 = Watcher(g, open_source(f"file:{log}"), Store(tmp_path / "s.sqlite"), answers=again)
    w2.run()
    assert _finish(again, w2.snapshot().possible) == got


def test_not_a_loop_and_too_long() -> None:
    loaded = example("fig3b")
    g = loaded.graph
    base = loaded.decomposition.region("r1").sample
    answers = LiveAnswers(g, basepoint=base, every=0.0, max_events=3)
    for o in simulate(loaded.decomposition, 6, seed=2).word[:2]:
        answers.observe(o)
    assert "cannot be back in r1" in _finish(answers, ("r5",))["homotopy"]
    for o in simulate(loaded.decomposition, 6, seed=2).word[:3]:
        answers.observe(o)
    assert "longer than 3" in _finish(answers, ("r1",))["homotopy"]


def test_bodies_restart_after_an_impossible_event() -> None:
    g = example("fig11").graph
    answers = LiveAnswers(g, bodies=2, bodies_start="r1,r1")
    from beamfilter.observation import Observation

    answers.observe(Observation("a"))  # two bodies in r1: nobody is at beam a
    got = answers.answers()
    assert "impossible for the bodies" in got["bodies note"]
    assert got["bodies"] == str(BodiesFilter(g, 2).run("a", "any").final)
