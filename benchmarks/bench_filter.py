"""Single-body region filter (issue 3): throughput against automata-lib, a plain set simulation
and hmmlearn, and exact counting of possible region sequences.

Fixtures (the same model and the same word for every contender):

- **(a) DDD**: a ring of 32 rooms around an obstacle cut by 32 distinguishable directed beams
  (``ring_environment(32, directed=True)``); the word is a random walk on ``G`` of 10^7
  crossings, held as integer codes. Ours: ``RegionFilter.run_codes`` (vectorised, every code
  fixes the region). Peers run on a prefix of the same word (they are far slower) and are
  compared by throughput.
- **(b) ambiguous**: a 16 × 16 grid of cells cut by 30 undirected beams whose labels are drawn
  from just two letters (indistinguishable beams); on a random walk word about 230 of the 256
  regions stay possible at every step. Ours: ``RegionFilter.run`` (bitmask kernel with its
  ``(state, observation)`` memo, and with the memo off).
- **hmmlearn**: ``CategoricalHMM`` whose hidden states are the edges of ``G`` (the observation
  labels a transition, an HMM emits from a state), uniform probabilities over the allowed moves;
  the support of its posteriors (forward–backward) is compared with our smoothing
  (``PossibleSequences`` layers) and must agree.
- **(c) counting**: the exact number of possible region sequences of a 10^5-crossing random-walk
  word on the paper's Fig. 3b (indistinguishable beams ``b``, ``c``) and on a 4 × 4 grid of
  indistinguishable beams (all 16 regions stay possible, the count has ~70 000 bits), against
  the plain forward pass over Python integers.

Parsing (text → observations) and log reading (JSON Lines → word) are reported separately.
"""

from __future__ import annotations

import io
import json
import math
import random
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from beamfilter import examples
from beamfilter.environment import Beam, Environment
from beamfilter.filters.region_filter import RegionFilter
from beamfilter.filters.sequences import PossibleSequences
from beamfilter.filters.tables import TransitionTables, encode_word
from beamfilter.geometry.decomposition import decompose
from beamfilter.graph.region_graph import RegionGraph, region_graph
from beamfilter.io.logs import event_from_observation, events_to_word, format_event, read_events
from beamfilter.simulate_bodies import ring_environment
from beamfilter.words import Alphabet, format_word, parse_word


def _best(fn: Callable[[], Any], repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


# --------------------------------------------------------------------------------------------
# fixtures


def ddd_ring(n: int = 32) -> RegionGraph:
    return region_graph(decompose(ring_environment(n, directed=True)))


def ring_walk(g: RegionGraph, k: int, seed: int = 0) -> np.ndarray:
    """A random walk around the ring, vectorised: ±1 steps, then the code of each move."""
    n = g.n_regions
    nxt: dict[int, list[tuple[int, int]]] = {}
    for e in g.edges:
        nxt.setdefault(e.source, []).append((e.target, g.code[e.observation]))
    # order the rooms around the ring
    order = [0]
    while len(order) < n:
        here = order[-1]
        cand = [t for t, _ in nxt[here] if t not in order]
        order.append(cand[0])
    pos_of = {r: i for i, r in enumerate(order)}
    code_fw = np.zeros(n, dtype=np.int64)
    code_bw = np.zeros(n, dtype=np.int64)
    for u, moves in nxt.items():
        for v, c in moves:
            if pos_of[v] == (pos_of[u] + 1) % n:
                code_fw[pos_of[u]] = c
            else:
                code_bw[pos_of[u]] = c
    rng = np.random.default_rng(seed)
    steps = rng.integers(0, 2, size=k, dtype=np.int8)
    pos = np.concatenate([[0], np.cumsum(np.where(steps == 1, 1, -1), dtype=np.int64)]) % n
    codes = np.where(steps == 1, code_fw[pos[:-1]], code_bw[pos[:-1]])
    return codes.astype(np.uint8)


def ambiguous_grid(n: int = 15, seed: int = 0) -> RegionGraph:
    rng = np.random.default_rng(seed)
    beams = []
    for i in range(1, n + 1):
        beams.append(Beam(f"v{i}", (i, 0), (i, n + 1), label="ab"[int(rng.integers(2))]))
        beams.append(Beam(f"h{i}", (0, i), (n + 1, i), label="ab"[int(rng.integers(2))]))
    env = Environment(boundary=((0, 0), (n + 1, 0), (n + 1, n + 1), (0, n + 1)),
                      beams=tuple(beams))
    return region_graph(decompose(env))


def uniform_grid(n: int) -> RegionGraph:
    beams = []
    for i in range(1, n + 1):
        beams.append(Beam(f"v{i}", (i, 0), (i, n + 1), label="v"))
        beams.append(Beam(f"h{i}", (0, i), (n + 1, i), label="h"))
    env = Environment(boundary=((0, 0), (n + 1, 0), (n + 1, n + 1), (0, n + 1)),
                      beams=tuple(beams))
    return region_graph(decompose(env))


def walk(g: RegionGraph, k: int, seed: int = 0) -> np.ndarray:
    rng = random.Random(seed)
    out: dict[int, list[tuple[int, int]]] = {}
    for e in g.edges:
        out.setdefault(e.source, []).append((g.code[e.observation], e.target))
    u, codes = 0, []
    for _ in range(k):
        c, u = rng.choice(out[u])
        codes.append(c)
    return np.array(codes, dtype=np.uint8)


# --------------------------------------------------------------------------------------------
# peers


def set_filter(g: RegionGraph, codes: list[int]) -> frozenset[int]:
    """The filter as a plain Python set simulation (docs/filters.md read literally)."""
    succ: dict[tuple[int, int], set[int]] = {}
    for e in g.edges:
        succ.setdefault((e.source, g.code[e.observation]), set()).add(e.target)
    state = set(range(g.n_regions))
    for c in codes:
        nxt: set[int] = set()
        for u in state:
            nxt |= succ.get((u, c), set())
        state = nxt
        if not state:
            break
    return frozenset(state)


def automata_nfa(g: RegionGraph) -> Any:
    from automata.fa.nfa import NFA

    symbols = {chr(0x100 + c) for c in range(len(g.alphabet))}
    states = {f"r{i}" for i in range(g.n_regions)} | {"start"}
    trans: dict[str, dict[str, set[str]]] = {s: {} for s in states}
    for e in g.edges:
        trans[f"r{e.source}"].setdefault(chr(0x100 + g.code[e.observation]), set()).add(
            f"r{e.target}")
    trans["start"][""] = {f"r{i}" for i in range(g.n_regions)}
    return NFA(states=states, input_symbols=symbols, transitions=trans, initial_state="start",
               final_states=states - {"start"})


def automata_run(nfa: Any, codes: list[int]) -> Any:
    last = None
    for state in nfa.read_input_stepwise("".join(chr(0x100 + c) for c in codes)):
        last = state
    return last


def hmm_support(g: RegionGraph, codes: np.ndarray) -> list[frozenset[int]]:
    """Regions with positive posterior after each observation, from hmmlearn (edge states)."""
    import warnings

    from hmmlearn.hmm import CategoricalHMM

    keys = sorted({(e.source, g.code[e.observation], e.target) for e in g.edges})
    s = len(keys)
    trans = np.zeros((s, s))
    for i, (_, _, v) in enumerate(keys):
        for j, (u2, _, _) in enumerate(keys):
            if u2 == v:
                trans[i, j] = 1.0
    trans /= trans.sum(axis=1, keepdims=True)
    emit = np.zeros((s, len(g.alphabet)))
    for i, (_, c, _) in enumerate(keys):
        emit[i, c] = 1.0
    model = CategoricalHMM(n_components=s, n_features=len(g.alphabet), init_params="",
                           params="")
    model.startprob_ = np.full(s, 1.0 / s)
    model.transmat_ = trans
    model.emissionprob_ = emit
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        post = model.predict_proba(codes.reshape(-1, 1).astype(np.int64))
    return [frozenset(keys[i][2] for i in np.flatnonzero(row > 0)) for row in post]


def forward_count(g: RegionGraph, codes: list[int]) -> int:
    """The plain forward pass of Python integers over all regions (no layers, no blocks)."""
    succ: dict[tuple[int, int], list[int]] = {}
    for e in g.edges:
        key = (e.source, g.code[e.observation])
        if e.target not in succ.setdefault(key, []):
            succ[key].append(e.target)
    counts = dict.fromkeys(range(g.n_regions), 1)
    for c in codes:
        nxt: dict[int, int] = {}
        for u, x in counts.items():
            for v in succ.get((u, c), ()):
                nxt[v] = nxt.get(v, 0) + x
        counts = nxt
    return sum(counts.values())


# --------------------------------------------------------------------------------------------


def _rate(n: int, seconds: float) -> str:
    r = n / seconds
    for unit, div in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if r >= div:
            return f"{r / div:.3g} {unit}obs/s"
    return f"{r:.3g} obs/s"


def run(quick: bool = False) -> dict[str, Any]:
    """Run every measurement; ``quick`` shrinks sizes to a few seconds in all."""
    k_ddd = 200_000 if quick else 10_000_000
    k_amb = 3_000 if quick else 50_000
    k_count = 5_000 if quick else 100_000
    peer_ddd = 20_000 if quick else 200_000
    peer_nfa = 1_000 if quick else 20_000
    peer_hmm_ddd = 1_000 if quick else 10_000
    peer_hmm_amb = 20 if quick else 300
    grid_n = 8 if quick else 15
    repeat = 1 if quick else 3
    rows: list[tuple[str, str, str, str, str]] = []
    results: dict[str, Any] = {}

    # (a) DDD
    g = ddd_ring(32)
    codes = ring_walk(g, k_ddd, seed=1)
    f = RegionFilter(g)
    res = f.run_codes(codes)
    assert res.consistent
    t_ours = _best(lambda: f.run_codes(codes), repeat)
    prefix = codes[:peer_ddd].tolist()
    t_set = _best(lambda: set_filter(g, prefix), 1)
    assert set_filter(g, prefix) == frozenset(f.run_codes(codes[:peer_ddd]).last_state)
    nfa = automata_nfa(g)
    small = codes[:peer_nfa].tolist()
    t_nfa = _best(lambda: automata_run(nfa, small), 1)
    t_hmm = _best(lambda: hmm_support(g, codes[:peer_hmm_ddd]), 1)
    r_ours = k_ddd / t_ours
    results["ddd_obs_per_s"] = r_ours
    rows += [
        ("(a) DDD ring, 32 regions", f"ours run_codes, {k_ddd:,} obs", _rate(k_ddd, t_ours),
         "1", "—"),
        ("", f"plain set simulation, {peer_ddd:,} obs", _rate(peer_ddd, t_set),
         f"{r_ours / (peer_ddd / t_set):,.0f}×", ""),
        ("", f"automata-lib NFA.read_input_stepwise, {peer_nfa:,} obs",
         _rate(peer_nfa, t_nfa), f"{r_ours / (peer_nfa / t_nfa):,.0f}×", ""),
        ("", f"hmmlearn CategoricalHMM posteriors, {peer_hmm_ddd:,} obs",
         _rate(peer_hmm_ddd, t_hmm), f"{r_ours / (peer_hmm_ddd / t_hmm):,.0f}×", ""),
    ]
    results["ddd_vs_automata"] = r_ours / (peer_nfa / t_nfa)

    # parsing and log reading, separately
    alphabet = Alphabet.of(g.decomposition.environment)
    n_parse = 20_000 if quick else 1_000_000
    word = tuple(g.alphabet[c] for c in codes[:n_parse].tolist())
    text = format_word(word)
    t_parse = _best(lambda: parse_word(text, alphabet), 1)
    t_encode = _best(lambda: encode_word(g, word), 1)
    n_log = 5_000 if quick else 200_000
    log = "\n".join(format_event(event_from_observation(o, alphabet, seq=i, t=float(i)))
                    for i, o in enumerate(word[:n_log]))

    def read_log() -> Any:
        return events_to_word(read_events(io.StringIO(log), "jsonl"), alphabet)

    assert read_log() == word[:n_log]
    t_log = _best(read_log, 1)
    rows += [
        ("parsing (separate)", f"parse_word, {n_parse:,} tokens of text", _rate(n_parse, t_parse),
         "", ""),
        ("", f"encode_word (observations → codes), {n_parse:,}", _rate(n_parse, t_encode), "",
         ""),
        ("", f"read_events + events_to_word, {n_log:,} JSON lines", _rate(n_log, t_log), "", ""),
    ]

    # (b) ambiguous
    g2 = ambiguous_grid(grid_n, seed=0)
    codes2 = walk(g2, k_amb, seed=3)
    f2 = RegionFilter(g2)
    run2 = f2.run(codes2.tolist())
    sizes = [len(s) for s in run2.states]
    t_b = _best(lambda: RegionFilter(g2).run(codes2.tolist()), repeat)
    bare = RegionFilter(g2)
    bare._tables = TransitionTables(g2, False)
    bare._tables.memoise = False
    bare.run(codes2[:200].tolist())  # build its lookup tables outside the timing, as for memo
    t_bare = _best(lambda: bare.run(codes2.tolist()), 1)
    prefix2 = codes2[:peer_nfa].tolist()
    t_set2 = _best(lambda: set_filter(g2, prefix2), 1)
    assert set_filter(g2, prefix2) == frozenset(RegionFilter(g2).run(prefix2).last_state)
    nfa2 = automata_nfa(g2)
    small2 = codes2[: peer_nfa // 4].tolist()
    t_nfa2 = _best(lambda: automata_run(nfa2, small2), 1)
    nfa_final = {int(x[1:]) for x in automata_run(nfa2, small2) if x != "start"}
    assert nfa_final == set(RegionFilter(g2).run(small2).last_state)
    hmm_codes = codes2[:peer_hmm_amb]
    t_hmm2 = _best(lambda: hmm_support(g2, hmm_codes), 1)
    h = PossibleSequences(g2, hmm_codes)
    t_smooth = _best(lambda: PossibleSequences(g2, hmm_codes).smooth(), repeat)
    agree = hmm_support(g2, hmm_codes) == [frozenset(s) for s in h.layers[1:]]
    r_b = k_amb / t_b
    r_nfa2 = len(small2) / t_nfa2
    results["ambiguous_vs_automata"] = r_b / r_nfa2
    results["ambiguous_bare_vs_automata"] = (k_amb / t_bare) / r_nfa2
    results["hmm_support_agrees"] = agree
    rows += [
        (f"(b) grid, {g2.n_regions} regions, 2 labels; mean {np.mean(sizes):.0f} possible",
         f"ours run (memo), {k_amb:,} obs", _rate(k_amb, t_b), "1", ""),
        ("", f"ours run (memo off), {k_amb:,} obs", _rate(k_amb, t_bare),
         f"{r_b / (k_amb / t_bare):.3g}×", ""),
        ("", f"plain set simulation, {len(prefix2):,} obs", _rate(len(prefix2), t_set2),
         f"{r_b / (len(prefix2) / t_set2):,.0f}×", ""),
        ("", f"automata-lib NFA.read_input_stepwise, {len(small2):,} obs", _rate(len(small2),
                                                                                  t_nfa2),
         f"{r_b / r_nfa2:,.0f}× (memo off: {(k_amb / t_bare) / r_nfa2:,.1f}×)", "goal ≥ 10×"),
        ("", f"ours smoothing (PossibleSequences layers), {len(hmm_codes)} obs",
         _rate(len(hmm_codes), t_smooth), "1", ""),
        ("", f"hmmlearn posteriors ({len({(e.source, e.observation, e.target) for e in g2.edges})}"
             f" edge states), {len(hmm_codes)} obs",
         _rate(len(hmm_codes), t_hmm2),
         f"{(len(hmm_codes) / t_smooth) / (len(hmm_codes) / t_hmm2):,.0f}×",
         f"support agrees: {'yes' if agree else 'NO'}"),
    ]

    # (c) counting
    for name, graph in (("fig3b (paper)", examples.plan("fig3b").graph),
                        ("4 × 4 grid", uniform_grid(3))):
        cw = walk(graph, k_count, seed=7)

        def ours(graph: RegionGraph = graph, cw: np.ndarray = cw) -> int:
            return PossibleSequences(graph, cw).count()

        n = ours()
        t_c = _best(ours, repeat)
        plain = cw.tolist()
        t_f = _best(lambda graph=graph, plain=plain: forward_count(graph, plain), 1)
        assert forward_count(graph, plain) == n
        width = max(len(s) for s in PossibleSequences(graph, cw).layers)
        results[f"count_seconds[{name}]"] = t_c
        rows += [
            (f"(c) count, {name}, {k_count:,} obs", f"ours: H + exact count ({n.bit_length():,}"
             f" bits, widest layer {width})", f"{t_c:.3f} s", "1", "goal < 1 s"),
            ("", "plain forward pass, Python ints", f"{t_f:.3f} s", f"{t_f / t_c:.3g}×", ""),
        ]

    lines = ["| fixture | contender | throughput / time | ours ÷ peer | note |",
             "| --- | --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows]
    results["markdown"] = "\n".join(lines)
    results["rows"] = rows
    return results


if __name__ == "__main__":
    out = run()
    print(out["markdown"])
    print(json.dumps({k: v for k, v in out.items() if k not in ("markdown", "rows")}, indent=1))
