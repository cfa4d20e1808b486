"""Export of question filters to hardware: a synthesizable Verilog-2001 Moore machine.

The paper's prototype (Sec. 7) runs the 4-state filter of its Fig. 11 on an Altera MAX II CPLD
that receives one ASCII character per beam crossing. :func:`to_verilog` writes such a machine for
any :class:`~beamfilter.filters.automaton.QuestionFilter`:

- inputs ``clk``, ``rst`` (synchronous, back to the initial state), ``en`` (clock enable: one
  observation per enabled cycle) and ``data[7:0]`` (the observation's byte);
- outputs ``state`` (the state number, binary), ``answer`` (the code of the state's output,
  binary, see :func:`verilog_output_table`) and ``error``.

``error`` goes high on an enabled cycle whose byte is not an observation label, or is an observation
impossible in the current state; the state then holds (the byte is ignored, as the live mode of
docs/live.md ignores garbage). It stays high until ``rst``, so a monitor reading it later still
learns that something was lost.

Reduce the filter first (:func:`~beamfilter.filters.reduction.reduce_filter`): every state given
is implemented, reachable or not.
"""

from __future__ import annotations

import re
from collections.abc import Hashable, Mapping
from typing import Final

from beamfilter.errors import VerilogExportError
from beamfilter.filters.automaton import QuestionFilter, Symbol, format_output

__all__ = [
    "default_labels",
    "to_verilog",
    "verilog_output_table",
]

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_$]*")
_KEYWORDS: Final = frozenset(
    {
        "always", "and", "assign", "automatic", "begin", "buf", "bufif0", "bufif1", "case",
        "casex", "casez", "cell", "cmos", "config", "deassign", "default", "defparam", "design",
        "disable", "edge", "else", "end", "endcase", "endconfig", "endfunction", "endgenerate",
        "endmodule", "endprimitive", "endspecify", "endtable", "endtask", "event", "for",
        "force", "forever", "fork", "function", "generate", "genvar", "highz0", "highz1", "if",
        "ifnone", "incdir", "include", "initial", "inout", "input", "instance", "integer",
        "join", "large", "liblist", "library", "localparam", "macromodule", "medium", "module",
        "nand", "negedge", "nmos", "nor", "noshowcancelled", "not", "notif0", "notif1", "or",
        "output", "parameter", "pmos", "posedge", "primitive", "pull0", "pull1", "pulldown",
        "pullup", "pulsestyle_onevent", "pulsestyle_ondetect", "rcmos", "real", "realtime",
        "reg", "release", "repeat", "rnmos", "rpmos", "rtran", "rtranif0", "rtranif1",
        "scalared", "showcancelled", "signed", "small", "specify", "specparam", "strong0",
        "strong1", "supply0", "supply1", "table", "task", "time", "tran", "tranif0", "tranif1",
        "tri", "tri0", "tri1", "triand", "trior", "trireg", "unsigned", "use", "uwire",
        "vectored", "wait", "wand", "weak0", "weak1", "while", "wire", "wor", "xnor", "xor",
    }
)
_COMMENT_WIDTH: Final = 60


def verilog_output_table(f: QuestionFilter) -> dict[Hashable, int]:
    """The code ``answer`` takes for each output value of ``f``.

    Codes follow the first appearance of each output by state number, so the initial state of a
    breadth-first numbered filter outputs code 0.

    Examples
    --------
    >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1, (1, "a"): 0},
    ...                    outputs=(frozenset({True}), frozenset({False})))
    >>> verilog_output_table(f)
    {frozenset({True}): 0, frozenset({False}): 1}
    """
    return {value: code for code, value in enumerate(f.distinct_outputs())}


def default_labels(f: QuestionFilter) -> dict[Symbol, int]:
    """The byte of each observation when none is given: its own character, upper case if negative.

    An undirected or positive observation ``a`` is sent as ``"a"``; a negative directed one
    ``a'`` as ``"A"`` (the upper/lower case convention of docs/live.md).

    Raises
    ------
    VerilogExportError
        If an observation is not one ASCII character (plus ``'``), or two observations would
        share a byte; pass explicit ``labels`` to :func:`to_verilog` then.

    Examples
    --------
    >>> f = QuestionFilter(initial=0, alphabet=("a", "a'", "b"), transitions={}, outputs=(0,))
    >>> default_labels(f)
    {'a': 97, "a'": 65, 'b': 98}
    """
    out: dict[Symbol, int] = {}
    for y in f.alphabet:
        base, negative = (y[:-1], True) if y.endswith("'") else (y, False)
        if len(base) != 1 or not base.isascii() or not base.isprintable():
            raise VerilogExportError(
                f"observation {y!r} has no default byte (not one ASCII character); "
                "pass labels={symbol: byte}"
            )
        char = base.upper() if negative else base
        if negative and char == base:
            raise VerilogExportError(
                f"observation {y!r}: {base!r} has no upper case for the negative direction; "
                "pass labels={symbol: byte}"
            )
        out[y] = ord(char)
    _check_unique(out)
    return out


def _check_unique(labels: Mapping[Symbol, int]) -> None:
    seen: dict[int, Symbol] = {}
    for y, b in labels.items():
        if b in seen:
            raise VerilogExportError(
                f"observations {seen[b]!r} and {y!r} share the byte 0x{b:02x}; "
                "pass labels={symbol: byte}"
            )
        seen[b] = y


def _normalise_labels(
    f: QuestionFilter, labels: Mapping[Symbol, int | str] | None
) -> dict[Symbol, int]:
    if labels is None:
        return default_labels(f)
    unknown = sorted(set(labels) - set(f.alphabet))
    if unknown:
        raise VerilogExportError(f"labels for unknown observations {unknown}")
    out: dict[Symbol, int] = {}
    for y in f.alphabet:
        if y not in labels:
            raise VerilogExportError(f"no byte for observation {y!r} in labels")
        value = labels[y]
        if isinstance(value, str):
            if len(value) != 1 or ord(value) > 0xFF:
                raise VerilogExportError(
                    f"label of {y!r} is {value!r}; expected one character (code below 256)"
                )
            byte = ord(value)
        elif isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 0xFF:
            byte = value
        else:
            raise VerilogExportError(f"label of {y!r} is {value!r}; expected a byte 0..255")
        out[y] = byte
    _check_unique(out)
    return out


def _comment_text(text: str) -> str:
    # Comments must stay on one line and in ASCII whatever the labels or outputs contain.
    clean = "".join(c if c.isascii() and c.isprintable() else "?" for c in text)
    if len(clean) > _COMMENT_WIDTH:
        clean = clean[: _COMMENT_WIDTH - 3] + "..."
    return clean


def _width(count: int) -> int:
    return max(1, (count - 1).bit_length())


def to_verilog(
    f: QuestionFilter,
    *,
    module_name: str = "question_filter",
    labels: Mapping[Symbol, int | str] | None = None,
) -> str:
    """Verilog-2001 source of ``f`` as a clocked Moore machine (see the module docstring).

    Parameters
    ----------
    f
        The filter; every one of its states is implemented.
    module_name
        The Verilog module name (an identifier, not a keyword).
    labels
        The byte of each observation, as an ``int`` or a one-character string. Default:
        :func:`default_labels`.

    Returns
    -------
    str
        The source; a header comment lists the state codes, the ``answer`` codes (those of
        :func:`verilog_output_table`) and the input bytes.

    Raises
    ------
    VerilogExportError
        For a bad module name, a missing, unknown or repeated byte.

    Examples
    --------
    >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1, (1, "a"): 0},
    ...                    outputs=("even", "odd"))
    >>> src = to_verilog(f, module_name="parity")
    >>> "module parity (" in src and "8'h61: begin next_state = 1'd1; valid = 1'b1; end" in src
    True
    """
    if not _IDENTIFIER.fullmatch(module_name) or module_name in _KEYWORDS:
        raise VerilogExportError(f"module name {module_name!r} is not a Verilog identifier")
    codes = _normalise_labels(f, labels)
    table = verilog_output_table(f)
    n = f.n_states
    sw = _width(n)
    aw = _width(len(table))

    lines: list[str] = [
        f"// {module_name}: question filter as a Moore machine, generated by beamfilter.",
        "//",
        "// Ports: clk; rst (synchronous, back to the initial state); en (clock enable: one",
        "// observation byte on data[7:0] per enabled cycle); state (the state code); answer",
        "// (the output code of the current state); error (set by a byte that is no label or an",
        "// observation impossible in the current state, which then holds; cleared by rst).",
        "//",
        f"// States: {n}, state code = state number, {sw} bit(s); initial (reset) state: "
        f"{f.initial}.",
        "//   code  answer  label",
    ]
    for s in range(n):
        lines.append(
            f"//   {s:<5} {table[f.outputs[s]]:<7} {_comment_text(f.label(s))}"
        )
    lines.append(f"// Answer codes ({aw} bit(s)):")
    for value, code in table.items():
        lines.append(f"//   {code:<5} {_comment_text(format_output(value))}")
    lines.append("// Input bytes:")
    for y in f.alphabet:
        b = codes[y]
        shown = f" {chr(b)!r}" if 0x20 <= b < 0x7F else ""
        lines.append(f"//   8'h{b:02x}{shown} -> observation {_comment_text(y)}")

    def state_lit(s: int) -> str:
        return f"{sw}'d{s}"

    lines += [
        "",
        f"module {module_name} (",
        "    input  wire clk,",
        "    input  wire rst,",
        "    input  wire en,",
        "    input  wire [7:0] data,",
        f"    output reg  [{sw - 1}:0] state,",
        f"    output reg  [{aw - 1}:0] answer,",
        "    output reg  error",
        ");",
        f"    localparam [{sw - 1}:0] INITIAL = {state_lit(f.initial)};",
        "",
        f"    reg [{sw - 1}:0] next_state;",
        "    reg valid;",
        "",
        "    // Next state: every defined transition; anything else leaves valid low.",
        "    always @(*) begin",
        "        next_state = state;",
        "        valid = 1'b0;",
        "        case (state)",
    ]
    for s in range(n):
        succ = f.successors(s)
        if not succ:
            continue
        lines.append(f"            {state_lit(s)}:")
        lines.append("                case (data)")
        for y in f.alphabet:
            t = succ.get(y)
            if t is not None:
                lines.append(
                    f"                    8'h{codes[y]:02x}: begin next_state = {state_lit(t)}; "
                    "valid = 1'b1; end"
                )
        lines.append("                    default: ;")
        lines.append("                endcase")
    lines += [
        "            default: ;",
        "        endcase",
        "    end",
        "",
        "    always @(posedge clk) begin",
        "        if (rst) begin",
        "            state <= INITIAL;",
        "            error <= 1'b0;",
        "        end else if (en) begin",
        "            if (valid)",
        "                state <= next_state;",
        "            else",
        "                error <= 1'b1;",
        "        end",
        "    end",
        "",
        "    // Moore output: a function of the state only.",
        "    always @(*) begin",
        "        case (state)",
    ]
    for s in range(n):
        lines.append(f"            {state_lit(s)}: answer = {aw}'d{table[f.outputs[s]]};")
    lines += [
        f"            default: answer = {aw}'d0;",
        "        endcase",
        "    end",
        "endmodule",
        "",
    ]
    return "\n".join(lines)
