"""The Magnus expansion of free-group words, and the winding invariants it gives (docs/homotopy.md).

The Magnus map sends generator ``σ_i`` to ``1 + X_i`` and ``σ_i^-1`` to
``1 - X_i + X_i^2 - …`` in the ring of power series in non-commuting variables ``X_i`` with
integer coefficients. It is an injective homomorphism, so the coefficients of a loop's word are
invariants of its homotopy class. Degree 1 gives the winding numbers; degree 2 gives the order-2
winding numbers ``c_ij = -μ(ji)``, the exponents of the commutators ``[σ_i, σ_j]`` when the word
is collected modulo the third term of the lower central series.

A monomial is written as a tuple of generator names, left to right: ``("o2", "o1")`` is
``X_o2 X_o1``.

Examples
--------
>>> from beamfilter.topology.freegroup import FreeWord
>>> loop = FreeWord.parse("o1 o2 o1^-1 o2^-1")  # the paper's Fig. 19
>>> winding_numbers(loop, ["o1", "o2"])
{'o1': 0, 'o2': 0}
>>> order2_invariants(loop, ["o1", "o2"])
{('o1', 'o2'): 1}
"""

from __future__ import annotations

from collections.abc import Sequence
from math import comb
from operator import index
from typing import Any

import numpy as np

from beamfilter.errors import FreeGroupError, WindingError
from beamfilter.topology.freegroup import FreeWord, abelianize

__all__ = ["magnus_coefficients", "order2_invariants", "winding_numbers"]

# Above this many coefficients (all degrees together) the dense tables would be too large, and the
# sparse form, which only stores nonzero coefficients, is used instead.
_DENSE_LIMIT = 1 << 22

_INT64_MAX = (1 << 63) - 1

Syllable = tuple[int, int]  # (generator index, nonzero exponent)


def _syllables(word: FreeWord, position: dict[str, int]) -> list[Syllable]:
    """The word with unlisted generators deleted, as reduced syllables ``(index, exponent)``."""
    # Deleting letters is the homomorphism X_j -> 0 for unlisted j, so it leaves the coefficients
    # of monomials in the listed generators unchanged; it can make neighbours merge or cancel.
    out: list[list[int]] = []
    for name, exponent in word.letters:
        i = position.get(name)
        if i is None:
            continue
        if out and out[-1][0] == i:
            out[-1][1] += exponent
            if not out[-1][1]:
                out.pop()
        else:
            out.append([i, exponent])
    return [(i, e) for i, e in out]


def _binomials(exponent: int, degree: int) -> list[int]:
    """Coefficients of ``X^0 … X^degree`` in ``(1 + X)^exponent``, for any integer exponent."""
    b = [1]
    for j in range(1, degree + 1):
        # b_{j-1} (e - j + 1) = j C(e, j) exactly, so the floor division is exact.
        b.append(b[-1] * (exponent - j + 1) // j)
    return b


def _dense(syllables: list[Syllable], m: int, degree: int) -> list[np.ndarray]:
    """Coefficients by degree, as flat arrays indexed by monomials read in base ``m``."""
    letters = sum(abs(e) for _, e in syllables)
    # The coefficients of degree k of a product of L letter series have absolute values summing to
    # at most C(L + k - 1, k) (every letter series has coefficients in {-1, 0, 1}); this bounds
    # every intermediate value too, so int64 is exact whenever the bound fits.
    bound = comb(letters + degree - 1, degree) if letters else 1
    dtype: Any = np.int64 if bound <= _INT64_MAX else object
    table = [np.zeros(m**k, dtype=dtype) for k in range(degree + 1)]
    table[0][0] = 1
    # ends[k][i] views the coefficients of degree k of the monomials that end with X_i.
    ends = [
        [table[k].reshape(-1, m)[:, i] for i in range(m)] if k else [] for k in range(degree + 1)
    ]
    for i, e in syllables:
        if e == 1:
            # S (1 + X_i): the new degree k+1 part adds the old degree k part times X_i, so go
            # down in degree to read each old part before it changes.
            for k in range(degree - 1, -1, -1):
                ends[k + 1][i] += table[k]
        elif e == -1:
            # S' = S (1 + X_i)^-1 solves S' = S - S' X_i: go up in degree, reading new parts.
            for k in range(degree):
                ends[k + 1][i] -= table[k]
        else:
            b = _binomials(e, degree)
            for k in range(degree, 0, -1):
                for j in range(1, k + 1):
                    # Monomials p X_i^j sit at column i (m^j - 1) / (m - 1) of rows of width m^j.
                    column = i * ((m**j - 1) // (m - 1)) if m > 1 else 0
                    table[k].reshape(-1, m**j)[:, column] += b[j] * table[k - j]
    return table


def _sparse(syllables: list[Syllable], degree: int) -> dict[tuple[int, ...], int]:
    """The same computation as :func:`_dense`, storing only nonzero coefficients."""
    table: list[dict[tuple[int, ...], int]] = [{} for _ in range(degree + 1)]
    table[0][()] = 1

    def add(target: dict[tuple[int, ...], int], key: tuple[int, ...], value: int) -> None:
        total = target.get(key, 0) + value
        if total:
            target[key] = total
        else:
            target.pop(key, None)

    for i, e in syllables:
        if e == 1 or e == -1:
            tail: tuple[int, ...] = (i,)
            degrees = range(degree - 1, -1, -1) if e == 1 else range(degree)
            for k in degrees:
                upper = table[k + 1]
                for p, c in table[k].items():
                    add(upper, p + tail, e * c)
        else:
            b = _binomials(e, degree)
            for k in range(degree, 0, -1):
                for j in range(1, k + 1):
                    tail = (i,) * j
                    for p, c in table[k - j].items():
                        add(table[k], p + tail, b[j] * c)
    result: dict[tuple[int, ...], int] = {}
    for part in table:
        result.update(sorted(part.items()))
    return result


def _positions(generators: Sequence[str]) -> dict[str, int]:
    names = list(generators)
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"a generator name must be a string, not {name!r}")
    position = {name: i for i, name in enumerate(names)}
    if len(position) != len(names):
        raise FreeGroupError(f"generators {names!r} repeat a name")
    return position


def magnus_coefficients(
    word: FreeWord, generators: Sequence[str], degree: int
) -> dict[tuple[str, ...], int]:
    """The nonzero coefficients of the Magnus expansion of ``word`` up to total ``degree``.

    The expansion is ``M(w) = Σ μ(m) m`` over monomials ``m`` in non-commuting ``X_g``, with
    ``M(σ_g) = 1 + X_g`` and ``M(σ_g^-1) = 1 - X_g + X_g^2 - …``. It is computed in one pass over
    the letters, each letter updating only the monomials that end with its generator, in time
    ``O(len(word) · degree · (number of monomials) / len(generators))``. Coefficients are exact
    integers at any size.

    Parameters
    ----------
    word
        The word.
    generators
        The generators whose monomials to report. Letters of other generators do not change these
        coefficients (they amount to setting their ``X`` to 0) and are skipped.
    degree
        The highest total degree, ``>= 0``.

    Returns
    -------
    dict of tuple of str to int
        ``μ(m)`` for every monomial ``m`` of degree at most ``degree`` with ``μ(m) != 0``, the
        constant term ``() -> 1`` included; ordered by degree, then lexicographically in the
        order of ``generators``.

    Raises
    ------
    WindingError
        If ``degree`` is negative.
    FreeGroupError
        If ``generators`` repeats a name.
    TypeError
        If ``word`` is not a :class:`~beamfilter.topology.freegroup.FreeWord`.

    See Also
    --------
    winding_numbers : the degree-1 coefficients.
    order2_invariants : the order-2 winding numbers, from the degree-2 coefficients.

    Examples
    --------
    >>> from beamfilter.topology.freegroup import FreeWord
    >>> magnus_coefficients(FreeWord.parse("o1^-1"), ["o1"], 3)
    {(): 1, ('o1',): -1, ('o1', 'o1'): 1, ('o1', 'o1', 'o1'): -1}
    >>> magnus_coefficients(FreeWord.parse("o1 o2 o1^-1 o2^-1"), ["o1", "o2"], 2)
    {(): 1, ('o1', 'o2'): 1, ('o2', 'o1'): -1}
    """
    if not isinstance(word, FreeWord):
        raise TypeError(f"magnus_coefficients expects a FreeWord, not {type(word).__name__}")
    d = index(degree)
    if d < 0:
        raise WindingError(f"degree must be >= 0, not {d}")
    position = _positions(generators)
    # Only generators that occur can appear in a nonzero monomial: work over those alone, in the
    # given order so that table order is the documented output order.
    used = word.generators
    names = [name for name in position if name in used]
    syllables = _syllables(word, {name: i for i, name in enumerate(names)})
    m = len(names)
    if not syllables or d == 0:
        return {(): 1}
    if sum(m**k for k in range(d + 1)) > _DENSE_LIMIT:
        return {tuple(names[i] for i in key): c for key, c in _sparse(syllables, d).items()}
    table = _dense(syllables, m, d)
    result: dict[tuple[str, ...], int] = {(): 1}
    name_array = np.array(names, dtype=object)
    for k in range(1, d + 1):
        nonzero = np.flatnonzero(table[k])
        if not len(nonzero):
            continue
        digits = np.unravel_index(nonzero, (m,) * k)
        keys = zip(*(name_array[digit].tolist() for digit in digits), strict=True)
        result.update(zip(keys, table[k][nonzero].tolist(), strict=True))
    return result


def winding_numbers(word: FreeWord, generators: Sequence[str]) -> dict[str, int]:
    """The winding numbers: the exponent sum of each generator (degree-1 Magnus coefficients).

    For a loop's word in the basis of docs/homotopy-basis.md, the value of obstacle ``o`` is the
    number of counterclockwise turns of the loop around ``o``.

    Parameters
    ----------
    word
        The word.
    generators
        The generators to report, in this order; zeros are included.

    Returns
    -------
    dict of str to int

    Raises
    ------
    FreeGroupError
        If ``generators`` repeats a name.

    See Also
    --------
    beamfilter.topology.freegroup.abelianize : the same, with a default for ``generators``.

    Examples
    --------
    >>> from beamfilter.topology.freegroup import FreeWord
    >>> winding_numbers(FreeWord.parse("o1 o2 o1"), ["o1", "o2", "o3"])
    {'o1': 2, 'o2': 1, 'o3': 0}
    """
    if not isinstance(word, FreeWord):
        raise TypeError(f"winding_numbers expects a FreeWord, not {type(word).__name__}")
    _positions(generators)
    return abelianize(word, generators)


def order2_invariants(word: FreeWord, generators: Sequence[str]) -> dict[tuple[str, str], int]:
    """The order-2 winding numbers ``c_ij = -μ(ji)`` for ``i < j`` in the order of ``generators``.

    ``μ(ji)`` is the Magnus coefficient of ``X_j X_i``. Collecting ``word`` modulo the third term
    ``γ3`` of the lower central series as ``σ_1^a1 … σ_n^an · Π_{i<j} [σ_i, σ_j]^c_ij``, with
    ``[σ_i, σ_j] = σ_i σ_j σ_i^-1 σ_j^-1``, gives exactly these exponents (docs/homotopy.md).

    Parameters
    ----------
    word
        The word.
    generators
        The generators, in the order that decides which of a pair is ``i``.

    Returns
    -------
    dict of (str, str) to int
        ``c_ij`` for every pair ``(g_i, g_j)`` with ``i < j``, zeros included.

    Raises
    ------
    FreeGroupError
        If ``generators`` repeats a name.

    Examples
    --------
    >>> from beamfilter.topology.freegroup import FreeWord
    >>> order2_invariants(FreeWord.parse("o1 o2 o1^-1 o2^-1"), ["o1", "o2"])
    {('o1', 'o2'): 1}
    >>> order2_invariants(FreeWord.parse("o1 o2 o1^-1 o2^-1"), ["o2", "o1"])
    {('o2', 'o1'): -1}
    """
    names = list(_positions(generators))
    mu = magnus_coefficients(word, names, 2)
    return {(gi, gj): -mu.get((gj, gi), 0) for a, gi in enumerate(names) for gj in names[a + 1 :]}
