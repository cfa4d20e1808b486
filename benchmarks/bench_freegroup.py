"""Benchmark: free reduction of long words, :class:`FreeWord` against sympy's free groups.

Two kinds of random word over 5 generators, both seeded:

- ``uniform``: independent uniform letters (10 choices), so about 1 letter in 10 cancels its
  predecessor and the reduced word keeps about 80% of the letters;
- ``backtrack``: a random walk on the Cayley graph that retraces its last step with probability
  0.3 and otherwise takes a uniform letter, so cancellation is heavy and nested (about 74% of the
  letters cancel, some after long detours).

Each implementation reduces the same words and the results are checked equal. FreeWord builds
from ``(generator, ±1)`` pairs, from text, or as the product of one-letter elements. sympy has no
linear-time way to reduce a word: its elements are reduced only through multiplication (building
an element from an array form does not reduce it, checked below), so it is timed multiplying
generator elements one by one, as its users write it, which is quadratic and is run on shorter
words, and as a balanced product tree, which is O(n log n) and is run at full size. Ratios are of
throughput (letters per second); the sizes of each row are in the table.

Run with ``python -m benchmarks.bench_freegroup [--quick]`` from the repository root.
"""

from __future__ import annotations

import gc
import os
import platform
import random
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

try:
    from beamfilter.topology.freegroup import FreeWord
except ModuleNotFoundError:  # a checkout that is not installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from beamfilter.topology.freegroup import FreeWord

GENERATORS = ["o1", "o2", "o3", "o4", "o5"]
LETTERS = [(g, e) for g in GENERATORS for e in (1, -1)]


def random_word(n: int, kind: str, seed: int) -> list[tuple[str, int]]:
    """``n`` random letters of the given kind (see the module docstring)."""
    rng = random.Random(seed)
    if kind == "uniform":
        return [rng.choice(LETTERS) for _ in range(n)]
    if kind != "backtrack":
        raise ValueError(kind)
    out: list[tuple[str, int]] = []
    reduced: list[tuple[str, int]] = []
    for _ in range(n):
        if reduced and rng.random() < 0.3:
            g, e = reduced[-1]
            letter = (g, -e)
        else:
            letter = rng.choice(LETTERS)
        out.append(letter)
        if reduced and reduced[-1] == (letter[0], -letter[1]):
            reduced.pop()
        else:
            reduced.append(letter)
    return out


def _timed(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Best wall time of ``repeat`` calls, with the garbage collector off as timeit does."""
    best, result = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            start = time.perf_counter()
            result = fn()
            best = min(best, time.perf_counter() - start)
        finally:
            gc.enable()
    return best, result


def _sympy_letters(element: Any) -> list[tuple[str, int]]:
    return [
        (str(sym), 1 if exp > 0 else -1) for sym, exp in element.array_form for _ in range(abs(exp))
    ]


def _balanced_product(elements: list[Any]) -> Any:
    while len(elements) > 1:
        pairs = [a * b for a, b in zip(elements[0::2], elements[1::2], strict=False)]
        if len(elements) % 2:
            pairs.append(elements[-1])
        elements = pairs
    return elements[0]


def run(quick: bool = False) -> dict[str, Any]:
    """Time the reductions and return the figures.

    Parameters
    ----------
    quick
        Use words of 10^5 letters (sympy one-by-one: 10^3 and 2·10^3) instead of 10^6 (sympy
        one-by-one: 2.5·10^3 and 10^4), for a run of a few seconds.

    Returns
    -------
    dict
        ``rows``: one dict per measurement (``impl``, ``method``, ``word``, ``letters``,
        ``seconds``, ``letters_per_second``, ``reduced_length``); ``ratios``: FreeWord
        ``from_letters`` throughput over each sympy row's, per word kind; ``machine`` and
        ``notes``.
    """
    import sympy
    from sympy.combinatorics.free_groups import free_group

    n = 100_000 if quick else 1_000_000
    fold_sizes = [1_000, 2_000] if quick else [2_500, 10_000]
    repeat = 3
    group, *sym_gens = free_group(" ".join(GENERATORS))
    sym_of = {(g, 1): x for g, x in zip(GENERATORS, sym_gens, strict=True)}
    sym_of.update({(g, -1): x**-1 for g, x in zip(GENERATORS, sym_gens, strict=True)})
    ours_of = {(g, e): FreeWord.from_letters([(g, e)]) for g, e in LETTERS}

    # sympy's constructor from an array form keeps the word as given: not a reduction.
    x = sym_gens[0]
    array_form_reduces = group.dtype(((x.array_form[0][0], 1), (x.array_form[0][0], -1))) == (
        group.identity
    )

    rows: list[dict[str, Any]] = []

    def record(impl: str, method: str, kind: str, size: int, seconds: float, word: Any) -> None:
        rows.append(
            {
                "impl": impl,
                "method": method,
                "word": kind,
                "letters": size,
                "seconds": seconds,
                "letters_per_second": size / seconds,
                "reduced_length": len(word),
            }
        )

    def fold(elements: list[Any], one: Any) -> Any:
        w = one
        for g in elements:
            w = w * g
        return w

    for seed, kind in enumerate(["uniform", "backtrack"]):
        letters = random_word(n, kind, seed)
        text = " ".join(g if e == 1 else g + "^-1" for g, e in letters)
        ours_elems = [ours_of[letter] for letter in letters]

        t, ref = _timed(lambda letters=letters: FreeWord.from_letters(letters), repeat)
        record("FreeWord", "from_letters (pairs)", kind, n, t, ref)
        t, w = _timed(lambda text=text: FreeWord.parse(text), repeat)
        assert w == ref
        record("FreeWord", "parse (text)", kind, n, t, w)
        t, w = _timed(lambda e=ours_elems: FreeWord.product(e), repeat)
        assert w == ref
        record("FreeWord", "product of 1-letter words", kind, n, t, w)

        sym_elems = [sym_of[letter] for letter in letters]
        t, w = _timed(lambda e=sym_elems: _balanced_product(e), 1)
        assert _sympy_letters(w) == list(ref.letters)
        record("sympy", "balanced product tree", kind, n, t, w)

        for size in fold_sizes:
            expected = FreeWord.from_letters(letters[:size])
            t, w = _timed(lambda e=ours_elems[:size]: fold(e, FreeWord.identity()), repeat)
            assert w == expected
            record("FreeWord", "w = w * g, one by one", kind, size, t, w)
            t, w = _timed(lambda e=sym_elems[:size]: fold(e, group.identity), 1)
            assert _sympy_letters(w) == list(expected.letters)
            record("sympy", "w = w * g, one by one", kind, size, t, w)

    ratios: dict[str, float] = {}
    for kind in ["uniform", "backtrack"]:
        base = next(r for r in rows if r["word"] == kind and r["method"].startswith("from_letters"))
        for r in rows:
            if r["word"] == kind and r["impl"] == "sympy":
                key = f"{kind}: from_letters@{base['letters']} / sympy {r['method']}@{r['letters']}"
                ratios[key] = base["letters_per_second"] / r["letters_per_second"]
    # One-by-one multiplication is quadratic: scale the largest measured size to n, for scale only.
    extrapolated = {}
    for kind in ["uniform", "backtrack"]:
        largest = max(
            (
                r
                for r in rows
                if r["word"] == kind and r["impl"] == "sympy" and "one" in r["method"]
            ),
            key=lambda r: r["letters"],
        )
        extrapolated[kind] = largest["seconds"] * (n / largest["letters"]) ** 2
    result: dict[str, Any] = {
        "benchmark": "freegroup",
        "extrapolated_sympy_one_by_one_seconds": extrapolated,
        "quick": quick,
        "rows": rows,
        "ratios": ratios,
        "machine": {
            "python": platform.python_version(),
            "implementation": platform.python_implementation(),
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "sympy": sympy.__version__,
        },
        "notes": [
            "Times are the best of 3 runs for FreeWord and of 1 run for sympy, gc disabled.",
            "sympy one-by-one multiplication is quadratic (each product copies the partial word),"
            " so it is timed on shorter words; its throughput falls further as words grow.",
            f"sympy element built from an array form is reduced: {array_form_reduces}.",
        ],
    }
    result["markdown"] = to_markdown(result)
    return result


def to_markdown(result: dict[str, Any]) -> str:
    """The rows of :func:`run` as a markdown table, then the ratios."""
    base = {
        r["word"]: r["letters_per_second"]
        for r in result["rows"]
        if r["method"].startswith("from_letters")
    }
    lines = [
        "| implementation | method | word | letters | time (s) | letters/s "
        "| from_letters is × faster |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['impl']} | {r['method']} | {r['word']} | {r['letters']:,} | "
            f"{r['seconds']:.4g} | {r['letters_per_second']:,.0f} | "
            f"{base[r['word']] / r['letters_per_second']:,.1f} |"
        )
    lines.append("")
    lines.extend(f"- {note}" for note in result["notes"])
    n = max(r["letters"] for r in result["rows"])
    for kind, seconds in result["extrapolated_sympy_one_by_one_seconds"].items():
        lines.append(
            f"- sympy one by one on the {kind} word of {n:,} letters, extrapolated quadratically: "
            f"~{seconds:,.0f} s."
        )
    m = result["machine"]
    lines.append(
        f"- Machine: {m['processor']}, {m['cpus']} CPUs, {m['platform']}, "
        f"{m['implementation']} {m['python']}, sympy {m['sympy']}."
    )
    return "\n".join(lines)


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv[1:])["markdown"])
