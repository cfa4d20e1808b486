"""KISS2, the LGSynth91 format of finite-state machines that SIS, ABC, STAMINA and MeMin read.

A file is a few headers and one line per transition::

    .i 1          input bits
    .o 1          output bits
    .p 4          transitions (optional; checked when given)
    .s 2          states (optional; checked when given)
    .r s0         reset state (optional; default: the first state named)
    0 s0 s1 1     input cube, current state, next state, output cube
    1 s0 s0 -
    - s1 * 0
    .e

Cubes are strings over ``0``, ``1`` and ``-`` (don't care). A next state ``*`` (or ``-``) is
unspecified; a current state ``*`` stands for every state. ``#`` starts a comment. Lines
``.ilb``, ``.ob``, ``.type``, ``.model``, ``.start_kiss`` and ``.end_kiss`` are accepted and
ignored. See docs/bodies.md, "KISS2".
"""

from __future__ import annotations

import re
from pathlib import Path

from beamfilter.errors import Kiss2Error
from beamfilter.filters.mealy import MealyMachine, Row

__all__ = ["dump_kiss2", "load_kiss2", "parse_kiss2"]

_CUBE = re.compile(r"[01-]*\Z")
_IGNORED = {".ilb", ".ob", ".type", ".model", ".start_kiss", ".end_kiss", ".latch", ".code"}
_ANY = "*"


def parse_kiss2(text: str, *, source: str | None = None) -> MealyMachine:
    """Read a KISS2 machine from text.

    Parameters
    ----------
    text
        The file's contents.
    source
        A name for the input, used in error messages.

    Raises
    ------
    Kiss2Error
        Naming the line and what is wrong with it.

    Examples
    --------
    >>> m = parse_kiss2(".i 1\\n.o 1\\n0 a b 1\\n1 a a -\\n- b * 0\\n.e\\n")
    >>> m.states, m.initial, [(r.inputs, r.state, r.next, r.outputs) for r in m.rows]
    (('a', 'b'), 0, [('0', 0, 1, '1'), ('1', 0, 0, '-'), ('-', 1, None, '0')])
    """

    def bad(line: int | None, problem: str) -> Kiss2Error:
        txt = lines[line - 1] if line is not None else ""
        return Kiss2Error(line, txt, problem, source=source)

    lines = text.splitlines()
    header: dict[str, tuple[int, int]] = {}  # name -> (value, line)
    reset: tuple[str, int] | None = None
    names: dict[str, int] = {}
    raw: list[tuple[str, str, str, str, int]] = []
    ended = False
    for number, full in enumerate(lines, start=1):
        body = full.split("#", 1)[0].strip()
        if not body:
            continue
        if ended:
            raise bad(number, "text after .e")
        fields = body.split()
        key = fields[0]
        if key.startswith("."):
            if key in (".e", ".end"):
                ended = True
                continue
            if key in _IGNORED:
                continue
            if key in (".i", ".o", ".p", ".s"):
                if key in header:
                    raise bad(number, f"{key} given twice (first on line {header[key][1]})")
                if raw:
                    raise bad(number, f"{key} after the first transition")
                if len(fields) != 2 or not fields[1].isdigit():
                    raise bad(number, f"{key} needs one non-negative whole number")
                header[key] = (int(fields[1]), number)
                continue
            if key == ".r":
                if len(fields) != 2:
                    raise bad(number, ".r needs one state name")
                if fields[1] == _ANY:
                    raise bad(number, "the reset state cannot be '*'")
                reset = (fields[1], number)
                continue
            raise bad(number, f"unknown directive {key}")
        for key in (".i", ".o"):
            if key not in header:
                raise bad(number, f"transition before the {key} header")
        n_in, n_out = header[".i"][0], header[".o"][0]
        expected = 2 + (n_in > 0) + (n_out > 0)
        if len(fields) != expected:
            raise bad(number, f"a transition has {expected} fields (input cube, current state, "
                              f"next state, output cube, without empty cubes); found "
                              f"{len(fields)}")
        inp = fields[0] if n_in else ""
        cur, nxt = fields[(n_in > 0)], fields[(n_in > 0) + 1]
        out = fields[-1] if n_out else ""
        for what, cube, width in (("input", inp, n_in), ("output", out, n_out)):
            if not _CUBE.match(cube):
                raise bad(number, f"{what} cube {cube!r} may hold only 0, 1 and -")
            if len(cube) != width:
                raise bad(number, f"{what} cube {cube!r} has {len(cube)} bits, the header says "
                                  f"{width}")
        if nxt == "-":
            nxt = _ANY
        for name in (cur, nxt):
            if name != _ANY:
                names.setdefault(name, len(names))
        raw.append((inp, cur, nxt, out, number))
    if ".i" not in header or ".o" not in header:
        missing = ".i" if ".i" not in header else ".o"
        raise bad(None, f"no {missing} header")
    if reset is not None:
        names.setdefault(reset[0], len(names))  # a reset state without transitions: allowed
    if not names:
        raise bad(None, "no states: the machine has no transition naming a state, and no .r")
    if ".p" in header and header[".p"][0] != len(raw):
        raise bad(header[".p"][1], f".p says {header['.p'][0]} transitions, the file has "
                                   f"{len(raw)}")
    if ".s" in header and header[".s"][0] != len(names):
        raise bad(header[".s"][1], f".s says {header['.s'][0]} states, the file names "
                                   f"{len(names)}")
    rows: list[Row] = []
    for inp, cur, nxt, out, number in raw:
        targets = range(len(names)) if cur == _ANY else (names[cur],)
        to = None if nxt == _ANY else names[nxt]
        rows.extend(Row(inp, s, to, out, number) for s in targets)
    return MealyMachine(
        n_inputs=header[".i"][0],
        n_outputs=header[".o"][0],
        states=tuple(names),
        initial=names[reset[0]] if reset is not None else 0,
        rows=tuple(rows),
    )


def load_kiss2(path: str | Path) -> MealyMachine:
    """Read a KISS2 file (``"-"``: standard input); errors name the file and the line."""
    import sys

    if str(path) == "-":
        return parse_kiss2(sys.stdin.read(), source="<stdin>")
    return parse_kiss2(Path(path).read_text(), source=str(path))


def dump_kiss2(m: MealyMachine) -> str:
    """The KISS2 text of a machine (with its comments as ``#`` lines).

    States that appear in no row and are not the reset state cannot be written; ``.s`` counts
    the others.

    Examples
    --------
    >>> print(dump_kiss2(parse_kiss2(".i 1\\n.o 1\\n0 a b 1\\n- b * 0\\n")), end="")
    .i 1
    .o 1
    .p 2
    .s 2
    .r a
    0 a b 1
    - b * 0
    .e
    """
    named = {m.initial} | {r.state for r in m.rows} | {r.next for r in m.rows} - {None}
    out = [f"# {c}" for c in m.comments]
    out += [f".i {m.n_inputs}", f".o {m.n_outputs}", f".p {len(m.rows)}", f".s {len(named)}",
            f".r {m.states[m.initial]}"]
    for r in m.rows:
        fields = [r.inputs] if m.n_inputs else []
        fields += [m.states[r.state], m.states[r.next] if r.next is not None else _ANY]
        fields += [r.outputs] if m.n_outputs else []
        out.append(" ".join(fields))
    out.append(".e")
    return "\n".join(out) + "\n"
