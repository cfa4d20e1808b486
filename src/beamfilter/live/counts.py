"""Counts of possible region sequences, which grow exponentially with the word, as text.

Python refuses to turn integers of more than 4300 digits into decimal text with ``str`` (a guard
against denial of service, ``sys.set_int_max_str_digits``); a live run reaches that after a few
thousand ambiguous events. :func:`decimal_text` writes any size exactly, by splitting the number
into pieces ``str`` accepts; :func:`format_count` gives people a short form without converting the
whole number.
"""

from __future__ import annotations

import math
import sys

__all__ = ["count_digits", "decimal_text", "format_count"]

_LOG10_2 = math.log10(2)


def _safe_bits() -> int:
    limit = sys.get_int_max_str_digits() if hasattr(sys, "get_int_max_str_digits") else 0
    return 1 << 62 if limit == 0 else int((limit - 1) / _LOG10_2) - 8


def decimal_text(n: int) -> str:
    """The exact decimal text of ``n``, however many digits it has.

    Examples
    --------
    >>> decimal_text(12345)
    '12345'
    >>> big = 7 ** 20000          # 16,902 digits: more than ``str`` converts
    >>> text = decimal_text(big)
    >>> len(text), int(text[:12]) == int(str(big // 10 ** (len(text) - 12)))
    (16902, True)
    """
    if n < 0:
        return "-" + decimal_text(-n)
    if n.bit_length() <= _safe_bits():
        return str(n)
    half = int(n.bit_length() * _LOG10_2) // 2
    hi, lo = divmod(n, 10**half)
    return decimal_text(hi) + decimal_text(lo).rjust(half, "0")


def count_digits(n: int) -> int:
    """Number of decimal digits of ``n >= 0`` (exact; no conversion to text).

    Examples
    --------
    >>> [count_digits(x) for x in (0, 9, 10, 10**50 - 1, 10**50)]
    [1, 1, 2, 50, 51]
    """
    if n < 10:
        return 1
    guess = int((n.bit_length() - 1) * _LOG10_2) + 1
    if n >= 10**guess:
        return guess + 1
    if n < 10 ** (guess - 1):
        return guess - 1
    return guess


def format_count(n: int | str | None) -> str:
    """A possibly huge count for people: exact up to 30 digits, else mantissa, exponent and the
    number of digits.

    Examples
    --------
    >>> format_count(12345), format_count(10**40 * 3), format_count(None)
    ('12345', '≈3.00e40 (41 digits)', '—')
    >>> format_count(7 ** 20000)
    '≈9.14e16901 (16902 digits)'
    """
    if n is None:
        return "—"
    if isinstance(n, str):
        if len(n) <= 30:
            return n
        return f"≈{n[0]}.{n[1:3]}e{len(n) - 1} ({len(n)} digits)"
    if n < 10**30:
        return str(n)
    digits = count_digits(n)
    shift = max(0, n.bit_length() - 60)
    log = math.log10(n >> shift) + shift * _LOG10_2
    mantissa = 10 ** (log - (digits - 1))
    if mantissa >= 9.995:  # rounding would show 10.00
        mantissa = 9.99
    return f"≈{mantissa:.2f}e{digits - 1} ({digits} digits)"
