"""Verilog export: encoding tables, option checks, and simulation with Icarus Verilog.

The simulation tests compile the generated module with a generated testbench, feed it bytes
(random words the filter accepts, plus resets, idle cycles, garbage and impossible observations)
and compare ``answer``, ``state`` and ``error`` after every cycle with a Python model built from
the :class:`QuestionFilter` itself.
"""

from __future__ import annotations

import random
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from test_reduction_strong import ring

from beamfilter.errors import VerilogExportError
from beamfilter.filters.automaton import QuestionFilter
from beamfilter.filters.export import default_labels, to_verilog, verilog_output_table
from beamfilter.filters.reduction import reduce_filter

T = frozenset({True})
F = frozenset({False})

needs_iverilog = pytest.mark.skipif(
    shutil.which("iverilog") is None or shutil.which("vvp") is None,
    reason="Icarus Verilog (iverilog, vvp) is not on PATH",
)


def fig11_reduced() -> QuestionFilter:
    """The paper's Fig. 11 question filter (two bodies, ring of three rooms), reduced."""
    r = reduce_filter(ring(3, 2), "exact")
    assert r.states_after == 4
    return r.filter


def directed_filter() -> QuestionFilter:
    """Five states, three outputs, a directed beam (a / a') and some impossible observations."""
    return QuestionFilter(
        initial=2,
        alphabet=("a", "a'", "b"),
        transitions={
            (2, "a"): 3, (3, "a'"): 2, (3, "a"): 4, (4, "b"): 0, (0, "b"): 4, (0, "a'"): 1,
            (1, "a"): 0, (1, "b"): 2, (4, "a'"): 3,
        },
        outputs=(("room", 1), ("room", 2), None, ("room", 1), ("room", 3)),
        state_labels=("s0", "s1", "start", "s3", "s4 with a long label é" * 4),
    )


# -- tables and options ------------------------------------------------------------------------


def test_output_table_follows_first_appearance() -> None:
    f = directed_filter()
    assert verilog_output_table(f) == {("room", 1): 0, ("room", 2): 1, None: 2, ("room", 3): 3}
    assert verilog_output_table(fig11_reduced()) == {T: 0, F: 1}


def test_default_labels_use_case_for_direction() -> None:
    assert default_labels(directed_filter()) == {"a": 0x61, "a'": 0x41, "b": 0x62}


@pytest.mark.parametrize(
    ("alphabet", "needle"),
    [
        (("ab",), "'ab' has no default byte"),
        (("1'",), "no upper case"),
        (("A", "a'"), "share the byte 0x41"),
        (("é",), "no default byte"),
    ],
)
def test_default_labels_errors(alphabet: tuple[str, ...], needle: str) -> None:
    f = QuestionFilter(initial=0, alphabet=alphabet, transitions={}, outputs=(0,))
    with pytest.raises(VerilogExportError) as info:
        to_verilog(f)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"module_name": "1abc"}, "not a Verilog identifier"),
        ({"module_name": "module"}, "not a Verilog identifier"),
        ({"labels": {"a": "x"}}, "no byte for observation \"a'\""),
        ({"labels": {"a": "x", "a'": "y", "b": "z", "q": "w"}}, "unknown observations ['q']"),
        ({"labels": {"a": "x", "a'": "x", "b": "z"}}, "share the byte 0x78"),
        ({"labels": {"a": 256, "a'": 1, "b": 2}}, "expected a byte 0..255"),
        ({"labels": {"a": True, "a'": 1, "b": 2}}, "expected a byte"),
        ({"labels": {"a": "xy", "a'": 1, "b": 2}}, "expected one character"),
    ],
)
def test_option_errors(kwargs: dict[str, object], needle: str) -> None:
    with pytest.raises(VerilogExportError) as info:
        to_verilog(directed_filter(), **kwargs)  # type: ignore[arg-type]
    assert needle in str(info.value)


def test_header_documents_the_encoding() -> None:
    src = to_verilog(directed_filter(), module_name="dir5", labels={"a": "+", "a'": "-", "b": 7})
    assert src.isascii()
    header = src.split("module dir5 (")[0]
    assert "States: 5, state code = state number, 3 bit(s); initial (reset) state: 2." in header
    assert "//   2     2       start" in header
    assert "Answer codes (2 bit(s)):" in header and "//   3     (room, 3)" in header
    assert "//   8'h2b '+' -> observation a" in header
    assert "//   8'h2d '-' -> observation a'" in header
    assert "//   8'h07 -> observation b" in header
    assert all(len(line) <= 100 for line in src.splitlines())
    assert "output reg  [2:0] state," in src and "output reg  [1:0] answer," in src
    assert "localparam [2:0] INITIAL = 3'd2;" in src


# -- simulation --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Step:
    kind: str  # "feed" (en high), "idle" (en low, data changes), "reset"
    byte: int = 0


def python_model(
    f: QuestionFilter, labels: dict[str, int], steps: list[Step]
) -> list[tuple[int, int, int]]:
    """Expected (answer, state, error) after each step, from the filter and the documented rules."""
    table = verilog_output_table(f)
    by_byte = {b: y for y, b in labels.items()}
    state, error = f.initial, 0
    out = []
    for step in steps:
        if step.kind == "reset":
            state, error = f.initial, 0
        elif step.kind == "feed":
            y = by_byte.get(step.byte)
            nxt = f.step(state, y) if y is not None else None
            if nxt is None:
                error = 1
            else:
                state = nxt
        out.append((table[f.outputs[state]], state, error))
    return out


def make_testbench(module: str, f: QuestionFilter, steps: list[Step]) -> str:
    sw = max(1, (f.n_states - 1).bit_length())
    aw = max(1, (len(verilog_output_table(f)) - 1).bit_length())
    lines = [
        "module tb;",
        "    reg clk = 1'b0;",
        "    reg rst = 1'b1;",
        "    reg en = 1'b0;",
        "    reg [7:0] data = 8'h00;",
        f"    wire [{aw - 1}:0] answer;",
        f"    wire [{sw - 1}:0] state;",
        "    wire error;",
        f"    {module} dut (.clk(clk), .rst(rst), .en(en), .data(data), .state(state),",
        "        .answer(answer), .error(error));",
        "    always #5 clk = ~clk;",
        "    initial begin",
        "        @(posedge clk); #1;",
        "        rst = 1'b0;",
    ]
    for step in steps:
        if step.kind == "reset":
            lines.append("        rst = 1'b1; en = 1'b0;")
        elif step.kind == "feed":
            lines.append(f"        data = 8'h{step.byte:02x}; en = 1'b1;")
        else:
            lines.append(f"        data = 8'h{step.byte:02x}; en = 1'b0;")
        lines.append("        @(posedge clk); #1;")
        lines.append("        rst = 1'b0; en = 1'b0;")
        lines.append('        $display("%0d %0d %0d", answer, state, error);')
    lines += ["        $finish;", "    end", "endmodule", ""]
    return "\n".join(lines)


def simulate(
    tmp_path: Path, f: QuestionFilter, labels: dict[str, int] | None, steps: list[Step]
) -> list[tuple[int, int, int]]:
    module = "qf"
    (tmp_path / "dut.v").write_text(to_verilog(f, module_name=module, labels=labels))
    (tmp_path / "tb.v").write_text(make_testbench(module, f, steps))
    compiled = subprocess.run(
        ["iverilog", "-g2001", "-Wall", "-o", str(tmp_path / "sim"),
         str(tmp_path / "tb.v"), str(tmp_path / "dut.v")],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert compiled.returncode == 0, compiled.stderr
    assert "dut.v" not in compiled.stderr, compiled.stderr  # no warnings about the module
    ran = subprocess.run(
        ["vvp", "-n", str(tmp_path / "sim")],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert ran.returncode == 0, ran.stderr
    rows = [line.split() for line in ran.stdout.splitlines() if line and line[0].isdigit()]
    return [(int(a), int(s), int(e)) for a, s, e in rows]


def random_steps(
    f: QuestionFilter, labels: dict[str, int], rng: random.Random, n_words: int, length: int
) -> list[Step]:
    """Random accepted words separated by resets, with idle cycles sprinkled in."""
    steps: list[Step] = []
    for _ in range(n_words):
        state = f.initial
        for _ in range(length):
            options = sorted(f.successors(state).items())
            if not options:
                break
            y, state = rng.choice(options)
            if rng.random() < 0.15:
                steps.append(Step("idle", rng.randrange(256)))  # ignored: en is low
            steps.append(Step("feed", labels[y]))
        steps.append(Step("reset"))
    return steps


@pytest.mark.services
@needs_iverilog
def test_fig11_filter_in_verilog_matches_python(tmp_path: Path) -> None:
    f = fig11_reduced()
    labels = default_labels(f)
    steps = random_steps(f, labels, random.Random(11), n_words=6, length=25)
    got = simulate(tmp_path, f, None, steps)
    assert got == python_model(f, labels, steps)
    # The Python filter's own output sequence, word by word, is what answer showed.
    table = verilog_output_table(f)
    by_byte = {b: y for y, b in labels.items()}
    word: list[str] = []
    for step, (answer, _, error) in zip(steps, got, strict=True):
        assert error == 0
        if step.kind == "feed":
            word.append(by_byte[step.byte])
            assert answer == table[f.run(word)[-1]]
        elif step.kind == "reset":
            word = []


@pytest.mark.services
@needs_iverilog
def test_errors_hold_the_state_until_reset(tmp_path: Path) -> None:
    f = directed_filter()
    labels = default_labels(f)
    a, neg, b = labels["a"], labels["a'"], labels["b"]
    steps = [
        Step("feed", a),  # 2 -> 3
        Step("feed", b),  # impossible in 3: error, state holds
        Step("feed", a),  # still processed: 3 -> 4, error stays
        Step("idle", 0xFF),
        Step("reset"),  # back to 2, error cleared
        Step("feed", 0xFF),  # not a label
        Step("feed", a),
        Step("reset"),
        Step("feed", a), Step("feed", a), Step("feed", b), Step("feed", neg), Step("feed", a),
        Step("feed", b), Step("feed", b), Step("feed", neg), Step("feed", b),
    ]
    expected = python_model(f, labels, steps)
    assert [e for _, _, e in expected] == [0, 1, 1, 1, 0, 1, 1, 0] + [0] * 9
    assert simulate(tmp_path, f, None, steps) == expected


@pytest.mark.services
@needs_iverilog
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_filters_in_verilog_match_python(tmp_path: Path, seed: int) -> None:
    rng = random.Random(seed)
    n = rng.randint(1, 12)
    alphabet = ("a", "b", "c", "d")[: rng.randint(1, 4)]
    transitions = {
        (s, y): rng.randrange(n) for s in range(n) for y in alphabet if rng.random() < 0.6
    }
    f = QuestionFilter(
        initial=rng.randrange(n),
        alphabet=alphabet,
        transitions=transitions,
        outputs=tuple(rng.choice([T, F, T | F, "x", 3]) for _ in range(n)),
    )
    # Custom labels, including bytes that are not printable.
    labels = {y: b for y, b in zip(alphabet, rng.sample(range(256), len(alphabet)), strict=True)}
    steps = random_steps(f, labels, rng, n_words=4, length=20)
    steps += [Step("feed", rng.randrange(256)) for _ in range(10)]  # garbage and impossibles
    assert simulate(tmp_path, f, labels, steps) == python_model(f, labels, steps)


@pytest.mark.services
@needs_iverilog
def test_single_state_filter(tmp_path: Path) -> None:
    f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 0}, outputs=(T,))
    steps = [Step("feed", ord("a")), Step("feed", ord("b")), Step("reset")]
    assert simulate(tmp_path, f, None, steps) == [(0, 0, 0), (0, 0, 1), (0, 0, 0)]
