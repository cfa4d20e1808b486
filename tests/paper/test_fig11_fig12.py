"""The paper's Figs. 11 and 12 (Sec. 4.2): two bodies in a ring of three rooms.

Fig. 11(b) is a 4-state filter found by hand that tells whether the two bodies are together: T, or
apart with beam a, b or c between them. beamfilter builds the question's filter from the bodies'
information states and reduces it; these tests check it finds exactly that filter, and that plain
minimisation (Hopcroft, impossible observations as a dead state) does not.

Which start the paper means: its T state is "together in some room", and it says the filter needs
the initial information state; both readings are tested. Starting in a known room (``r1,r1``) the
question filter has 7 states and Hopcroft keeps 6 (dead state included): the known room makes
some observations impossible at first, which only the don't-care reduction ignores. Starting
together in an unknown room (``together``, i.e. ``r1,r1;r2,r2;r3,r3``) every observation is always
possible, and Hopcroft already reaches 4.
"""

from __future__ import annotations

import itertools
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from beamfilter import examples
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.bodies import BodiesFilter
from beamfilter.filters.export import default_labels, to_verilog, verilog_output_table
from beamfilter.filters.questions import explore_question, question_filter
from beamfilter.filters.reduction import hopcroft_minimize, reduce_filter
from beamfilter.geometry.decomposition import Decomposition
from beamfilter.graph.region_graph import RegionGraph
from beamfilter.plan import Plan
from beamfilter.simulate_bodies import ring_environment, simulate_bodies


@pytest.fixture(scope="module")
def plan11() -> Plan:
    return examples.plan("fig11")


@pytest.fixture(scope="module")
def fig11(plan11: Plan) -> Decomposition:
    return plan11.decomposition


@pytest.fixture(scope="module")
def g11(plan11: Plan) -> RegionGraph:
    return plan11.graph


def sides(g: RegionGraph) -> dict[str, frozenset[str]]:
    """For each beam label, the two rooms it separates (read from G's edges)."""
    out: dict[str, set[str]] = {}
    for e in g.edges:
        out.setdefault(str(e.observation), set()).update(
            {g.region_ids[e.source], g.region_ids[e.target]})
    return {k: frozenset(v) for k, v in out.items()}


def paper_filter(beams: tuple[str, ...]) -> QuestionFilter:
    """Fig. 11(b) from its description: T -x-> D_x, D_x -x-> T, D_x -y-> D_z (z the third)."""
    t = {(0, x): 1 + i for i, x in enumerate(beams)}
    for i, x in enumerate(beams):
        t[(1 + i, x)] = 0
        for y in beams:
            if y != x:
                (z,) = set(beams) - {x, y}
                t[(1 + i, y)] = 1 + beams.index(z)
    return QuestionFilter(initial=0, alphabet=beams, transitions=t,
                          outputs=(frozenset({True}),) + (frozenset({False}),) * 3,
                          state_labels=("T", *(f"D{x}" for x in beams)))


def test_fig11_is_a_ring_of_three_rooms(g11: RegionGraph) -> None:
    assert g11.n_regions == 3 and [str(o) for o in g11.alphabet] == ["a", "b", "c"]
    walls = sides(g11)
    assert all(len(s) == 2 for s in walls.values())
    assert set(walls.values()) == {frozenset(p) for p in itertools.combinations(g11.region_ids,
                                                                                2)}


@pytest.mark.parametrize("labelled", [False, True])
@pytest.mark.parametrize("start", ["r1,r1", "r2,r2", "r3,r3", "together"])
def test_fig11_together_reduces_to_four_states(g11: RegionGraph, labelled: bool,
                                               start: str) -> None:
    bf = BodiesFilter(g11, 2, labelled=labelled)
    f = question_filter(bf, start, "together")
    r = reduce_filter(f, "exact")
    assert r.states_after == 4 and r.minimal and r.method == "exact"
    assert reduce_filter(f).states_after == 4  # "auto" too
    hop = hopcroft_minimize(f)
    if start == "together":
        # every observation is possible in every state: nothing for don't-cares to gain
        assert hop.dead_state is None and hop.n_states == 4
    else:
        assert hop.dead_state is not None
        assert hop.n_states > r.states_after
        assert hop.without_dead().n_states > r.states_after


@pytest.mark.parametrize("start", ["r1,r1", "together"])
def test_fig11_reduced_filter_is_the_papers(g11: RegionGraph, start: str) -> None:
    bf = BodiesFilter(g11, 2)
    ex = explore_question(bf, start, "together")
    r = reduce_filter(ex.filter, "exact")
    beams = ("a", "b", "c")
    paper = paper_filter(beams)
    # the paper's filter answers the question correctly from this start ...
    assert ex.filter.counterexample(paper, strict=False) is None
    # ... and the one beamfilter found is the same machine
    assert r.filter.is_equivalent(paper)
    # D_x means "apart, with beam x between them": check against the information states
    red = r.filter
    walls = sides(g11)
    t = red.initial
    assert red.outputs[t] == frozenset({True})
    for x in beams:
        dx = red.step(t, x)
        assert dx is not None and red.outputs[dx] == frozenset({False})
        for s, cs in enumerate(r.relation):
            if dx in cs:
                for config in ex.states[s].assignments():
                    assert frozenset(config) == walls[x]


@pytest.mark.parametrize("start", [("r1", "r1"), ("r3", "r3")])
def test_fig11_reduced_filter_tracks_simulated_bodies(fig11: Decomposition, g11: RegionGraph,
                                                      start: tuple[str, str]) -> None:
    r = reduce_filter(question_filter(BodiesFilter(g11, 2), ",".join(start), "together"))
    seen = set()
    for seed in range(8):
        sim = simulate_bodies(fig11, 2, steps=8, seed=seed, start_regions=list(start))
        outputs = r.filter.run([str(y) for y in sim.word])
        truth = [frozenset({a[0] == a[1]}) for a in sim.assignments]
        assert outputs == truth
        seen.update(truth)
    assert seen == {frozenset({True}), frozenset({False})}  # both answers were exercised


def test_fig12_counts(g11: RegionGraph) -> None:
    lab = BodiesFilter(g11, 2, labelled=True).initial("any")
    occ = BodiesFilter(g11, 2).initial("any")
    assert len(lab) == 9 and len(occ) == 6
    # the paper's list of the nine assignments (r, r'), and the six occupancies
    assert lab.assignments() == [(f"r{i}", f"r{j}") for i in (1, 2, 3) for j in (1, 2, 3)]
    occupancies = {tuple(sorted(o.items())) for o in occ.occupancies()}
    assert occupancies == {tuple(sorted({f"r{i}": 2}.items())) for i in (1, 2, 3)} | {
        tuple(sorted({f"r{i}": 1, f"r{j}": 1}.items())) for i, j in [(1, 2), (1, 3), (2, 3)]}


@pytest.mark.parametrize("m,n", [(3, 2), (3, 4), (5, 3), (7, 2), (2, 7)])
def test_fig12_counts_in_general(m: int, n: int) -> None:
    g = Plan(ring_environment(m)).graph
    assert len(BodiesFilter(g, n, labelled=True).any()) == m**n
    assert len(BodiesFilter(g, n).any()) == math.comb(m + n - 1, n)


def test_fig12_only_the_counts_matter(fig11: Decomposition, g11: RegionGraph) -> None:
    """Along any word, the unlabelled state is the set of occupancies of the labelled one."""
    lab, occ = BodiesFilter(g11, 2, labelled=True), BodiesFilter(g11, 2)
    for seed in range(5):
        sim = simulate_bodies(fig11, 2, steps=8, seed=seed)
        start = ",".join(sim.assignments[0])
        for sl, so in zip(lab.run(sim.word, start).states, occ.run(sim.word, start).states,
                          strict=True):
            assert sorted(map(sorted, (o.items() for o in sl.occupancies()))) == \
                sorted(map(sorted, (o.items() for o in so.occupancies())))


def parity_machine(g: RegionGraph, start_counts: tuple[int, ...]) -> QuestionFilter:
    """One bit per region: the parity vector, each crossing flipping the two rooms it joins."""
    m = g.n_regions
    flips = {}
    for e in g.edges:
        vec = [0] * m
        vec[e.source] ^= 1
        vec[e.target] ^= 1
        flips.setdefault(str(e.observation), set()).add(tuple(vec))
    assert all(len(v) == 1 for v in flips.values()), "every observation flips one pair"
    vectors = list(itertools.product((0, 1), repeat=m))
    index = {v: i for i, v in enumerate(vectors)}
    symbols = tuple(str(o) for o in g.alphabet)
    t = {}
    for v in vectors:
        for y in symbols:
            (flip,) = flips[y]
            t[(index[v], y)] = index[tuple(a ^ b for a, b in zip(v, flip, strict=True))]
    start = tuple(c % 2 for c in start_counts)
    return QuestionFilter(initial=index[start], alphabet=symbols, transitions=t,
                          outputs=tuple(frozenset({v}) for v in vectors))


@pytest.mark.parametrize("k,n", [(3, 2), (3, 3), (4, 2), (4, 3), (5, 2)])
def test_parity_keeps_one_bit_per_region(k: int, n: int) -> None:
    ring = Plan(ring_environment(k))
    d, g = ring.decomposition, ring.graph
    bf = BodiesFilter(g, n)
    start = ",".join(["r1"] * n)
    f = question_filter(bf, start, "parity")
    r = reduce_filter(f)
    assert r.states_after <= 2**g.n_regions
    # every output is one parity vector: the filter knows each room's parity
    assert all(len(o) == 1 for o in r.filter.outputs)  # type: ignore[arg-type]
    # the paper's one-bit-per-region filter is a correct reduction of the question's filter
    counts = tuple(n if i == 0 else 0 for i in range(g.n_regions))
    assert f.counterexample(parity_machine(g, counts), strict=False) is None
    # and the reduced filter reports the true parities of simulated bodies
    rng = np.random.default_rng(k * 10 + n)
    for _ in range(3):
        sim = simulate_bodies(d, n, steps=6, seed=int(rng.integers(2**31)),
                              start_regions=["r1"] * n)
        for out, occ in zip(r.filter.run([str(y) for y in sim.word]),
                            sim.occupancies(g.n_regions), strict=True):
            assert out == frozenset({tuple(c % 2 for c in occ)})


TESTBENCH = """
module tb;
  reg clk = 0, rst = 0, en = 0;
  reg [7:0] data = 0;
  wire [{sw}:0] state;
  wire [{aw}:0] answer;
  wire error;
  reg [8:0] stim [0:{last}];
  integer i;
  fig11 dut (.clk(clk), .rst(rst), .en(en), .data(data), .state(state), .answer(answer),
             .error(error));
  always #5 clk = ~clk;
  initial begin
    $readmemh("{stim}", stim);
    for (i = 0; i <= {last}; i = i + 1) begin
      @(negedge clk);
      rst = stim[i][8];
      en = ~stim[i][8];
      data = stim[i][7:0];
      @(posedge clk); #1;
      rst = 0; en = 0;
      $display("%0d %0d", answer, error);
    end
    $finish;
  end
endmodule
"""


def simulate_verilog(f: QuestionFilter, words: list[list[str]], workdir: Path) -> list[str]:
    """Run the exported machine under Icarus Verilog: reset, then each word; one line a step."""
    byte = default_labels(f)
    stim = []
    for word in words:
        stim.append(0x100)  # reset
        stim.extend(byte[y] for y in word)
    (workdir / "fig11.v").write_text(to_verilog(f, module_name="fig11"))
    (workdir / "stim.hex").write_text("\n".join(f"{x:03x}" for x in stim) + "\n")
    width = max(1, (f.n_states - 1).bit_length()) - 1
    awidth = max(1, (len(verilog_output_table(f)) - 1).bit_length()) - 1
    (workdir / "tb.v").write_text(TESTBENCH.format(sw=width, aw=awidth, last=len(stim) - 1,
                                                   stim=workdir / "stim.hex"))
    subprocess.run(["iverilog", "-g2001", "-o", str(workdir / "sim"), str(workdir / "fig11.v"),
                    str(workdir / "tb.v")], check=True, capture_output=True, text=True)
    out = subprocess.run(["vvp", "-n", str(workdir / "sim")], check=True, capture_output=True,
                         text=True, cwd=workdir).stdout
    return [line for line in out.splitlines() if line and line[0].isdigit()]


def random_words(f: QuestionFilter, count: int, length: int, seed: int) -> list[list[str]]:
    rng = np.random.default_rng(seed)
    words = []
    for _ in range(count):
        state, word = f.initial, []
        for _ in range(int(rng.integers(1, length))):
            options = list(f.successors(state).items())
            y, state = options[int(rng.integers(len(options)))]
            word.append(y)
        words.append(word)
    return words


@pytest.mark.services
@pytest.mark.skipif(shutil.which("iverilog") is None or shutil.which("vvp") is None,
                    reason="Icarus Verilog (Debian package iverilog) is not installed")
def test_fig11_filter_in_verilog_matches_python(g11: RegionGraph, tmp_path: Path) -> None:
    original = question_filter(BodiesFilter(g11, 2), "r1,r1", "together")
    reduced = reduce_filter(original).filter
    assert reduced.n_states == 4
    words = random_words(original, 12, 40, seed=11)
    lines = simulate_verilog(reduced, words, tmp_path)
    codes = verilog_output_table(reduced)
    expected = []
    for word in words:
        outputs = original.run(word)  # the unreduced Python filter is the reference
        expected.extend(f"{codes[o]} 0" for o in outputs)  # after reset, then each step
    assert lines == expected
    assert {line.split()[0] for line in lines} == {"0", "1"}  # both answers were produced


@pytest.mark.services
@pytest.mark.skipif(shutil.which("iverilog") is None or shutil.which("vvp") is None,
                    reason="Icarus Verilog (Debian package iverilog) is not installed")
def test_unreduced_fig11_filter_flags_impossible_bytes(g11: RegionGraph, tmp_path: Path) -> None:
    # the 7-state filter from r1,r1 knows a is impossible at first (a separates r2 from r3)
    original = question_filter(BodiesFilter(g11, 2), "r1,r1", "together")
    assert original.step(original.initial, "a") is None
    lines = simulate_verilog(original, [["a", "b"], ["b", "b"]], tmp_path)
    codes = verilog_output_table(original)
    true, false = codes[frozenset({True})], codes[frozenset({False})]
    # error rises on the impossible a and stays; the state holds, so b still separates them
    assert lines == [f"{true} 0", f"{true} 1", f"{false} 1", f"{true} 0", f"{false} 0",
                     f"{true} 0"]
