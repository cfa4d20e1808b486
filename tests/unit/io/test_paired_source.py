"""PairedSource: a live stream over a plan with paired beams, paired as `pair_word` pairs words."""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import beamfilter as bf
from beamfilter.cli import app
from beamfilter.io.logs import Event
from beamfilter.io.sources.base import Item, Received, Rejected, Source
from beamfilter.io.sources.paired import PairedSource
from beamfilter.simulate import simulate

PLAN = bf.examples.plan("fig4")  # pair a|b (a first), c and d unpaired


class Feed(Source):
    """Hands out the events in the chunks given, one chunk per poll; records commits."""

    def __init__(self, labels: Sequence[str], cuts: Sequence[int] = ()) -> None:
        items = [Received(Event(x, seq=i, source="s"), 0.0, f"#{i}", token=i)
                 for i, x in enumerate(labels)]
        bounds = [0, *sorted(set(c for c in cuts if 0 < c < len(items))), len(items)]
        self.chunks = [items[a:b] for a, b in itertools.pairwise(bounds)]
        self.committed: list[Any] = []
        self.name = "s"

    def poll(self, timeout: float) -> list[Item]:
        return list(self.chunks.pop(0)) if self.chunks else []

    @property
    def finished(self) -> bool:  # type: ignore[override]
        return not self.chunks

    def commit(self, items: Sequence[Item]) -> None:
        self.committed.extend(i.token for i in items)

    def position(self) -> tuple[str, dict[str, Any]] | None:
        return ("s", {"chunks": len(self.chunks)})


def drain(src: Source) -> list[Item]:
    out: list[Item] = []
    for _ in range(100):
        out.extend(src.poll(0))
        if src.finished:
            break
    return out


def observations(items: list[Item]) -> list[str]:
    out = []
    for i in items:
        if isinstance(i, Received):
            e = i.event
            out.append(f"{e.label}'" if e.dir == -1 else e.label)
    return out


@settings(max_examples=40)
@given(seed=st.integers(0, 10_000), steps=st.integers(1, 16),
       cuts=st.lists(st.integers(0, 40), max_size=6))
def test_a_simulated_stream_pairs_as_the_word_does(seed: int, steps: int,
                                                   cuts: list[int]) -> None:
    """A body through the beams as drawn; however the stream is cut into polls, the source
    gives the word pair_word gives with bounce (a half crossing is never applied)."""
    raw_d = PLAN.beams_decomposition
    sim = simulate(raw_d, steps, seed=seed)
    # a body that starts between the two beams of the pair crosses one of them to get out,
    # which the pair model does not describe (pair_word refuses it)
    start = raw_d.regions[raw_d.index_of(sim.regions[0])]
    assume(not 5.9 < start.sample[0] < 6.1)
    labels = [o.label for o in sim.word]
    src = PairedSource(Feed(labels, cuts), PLAN.pairs, PLAN.alphabet)
    items = drain(src)
    assert observations(items) == [str(o) for o in PLAN.word(sim.word, bounce=True)]
    # nothing is lost: every raw event is in exactly one item (a combined one counts twice)
    covered = sum(2 if isinstance(i, Received) and i.event.label == "a" else 1 for i in items)
    assert covered == len(labels)


def test_directions_seqs_and_acknowledgements() -> None:
    feed = Feed(["d", "a", "b", "b", "a", "c"], cuts=[2])
    src = PairedSource(feed, PLAN.pairs, PLAN.alphabet)
    first = src.poll(0)
    assert observations(first) == ["d"]
    assert src.position() is None  # "a" waits for "b": resuming after it would lose it
    second = src.poll(0)
    assert observations(second) == ["a", "a'", "c"]
    combined = [i for i in second if isinstance(i, Received) and i.event.label == "a"]
    assert [(i.event.seq, i.event.dir, i.position) for i in combined] == [(2, 1, "#2"),
                                                                          (4, -1, "#4")]
    assert src.position() == ("s", {"chunks": 0})
    src.commit([*first, *second])
    assert sorted(feed.committed) == [0, 1, 2, 3, 4, 5]  # both halves of each pair


def test_half_crossings_and_unpaired_halves_are_reported_not_applied() -> None:
    items = drain(PairedSource(Feed(["a", "a", "b", "c", "b"]), PLAN.pairs, PLAN.alphabet))
    assert observations(items) == ["c"]
    rejected = [i for i in items if isinstance(i, Rejected)]
    assert [(r.position, r.reason.split(":")[0]) for r in rejected] == [
        ("#0", "half crossing of the paired beams a|b"),
        ("#1", "half crossing of the paired beams a|b"),
        ("#2", "unpaired half"),
        ("#4", "unpaired half")]
    assert "stream ended" in rejected[-1].reason and "'c' crossed" in rejected[2].reason


def test_a_member_with_a_direction_is_rejected_with_the_beams_own_reason() -> None:
    feed = Feed([])
    feed.chunks = [[Received(Event("b", dir=-1, seq=0, source="s"), 0.0, "#0")]]
    (item,) = drain(PairedSource(feed, PLAN.pairs, PLAN.alphabet))
    assert isinstance(item, Rejected) and "undirected" in item.reason


def test_a_restart_between_the_two_halves_loses_nothing(tmp_path: Path) -> None:
    """The watcher stops while the body is between a and b (a followed file); the state file
    must not have moved past "a", so that "b", written later, completes the crossing."""
    log = tmp_path / "door.jsonl"
    state = tmp_path / "door.sqlite"
    log.write_text("".join(json.dumps({"label": x}) + "\n" for x in ["d", "a"]))
    runner = CliRunner()
    args = ["watch", str(bf.examples.path("fig4")), "--source", f"file:{log}?follow=1",
            "--state", str(state), "--until-idle", "0.4", "--start", "1,1", "--no-view",
            "--json"]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.stderr
    assert json.loads(first.stdout)["possible"] == ["r2"]
    with log.open("a") as fh:
        fh.write(json.dumps({"label": "b"}) + "\n")
    second = runner.invoke(app, args)
    assert second.exit_code == 0, second.stderr
    doc = json.loads(second.stdout)
    assert doc["possible"] == ["r3"] and doc["events"] == 2 and doc["rejected"] == 0


@pytest.mark.parametrize("labels", [["a", "b"], ["b", "a"]])
def test_the_stream_and_the_word_agree_on_the_direction(labels: list[str]) -> None:
    items = drain(PairedSource(Feed(labels), PLAN.pairs, PLAN.alphabet))
    assert observations(items) == [str(o) for o in PLAN.word(" ".join(labels))]
