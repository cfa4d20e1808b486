"""Free groups on named generators: reduced words as immutable values (docs/homotopy-basis.md).

A :class:`FreeWord` is an element of the free group on the obstacle ids. It is freely reduced by
construction, so two words are equal exactly when they are the same group element, and ``==``,
``hash`` and ``len`` are structural on the reduced form.

Words are written as in docs/homotopy-basis.md: as text, tokens joined by spaces (``"o1 o2^-1"``,
the identity ``"1"``), or as JSON, a list of tokens (``["o1", "o2^-1"]``). A generator name is any
non-empty string without whitespace or ``^`` other than ``"1"`` (which would read as the identity).

Internally a letter is a signed integer code (``+c`` for a generator, ``-c`` for its inverse) from
a process-wide table of generator names, so free reduction is one stack pass over integer
comparisons. Codes never leave this module: equality, hashing within a process, ordering keys,
text, JSON and pickles are all defined by the generator names.

The module is longer than the house's ~500 lines on purpose: keeping the codes private to one
module is what guarantees they never leak, and :class:`FreeWord` (most of the file) is one class
whose every operation works on them.

Examples
--------
>>> u = FreeWord.parse("o1 o2")
>>> v = FreeWord.parse("o2^-1 o3")
>>> print(u * v)
o1 o3
>>> (u * u.inverse()).is_identity
True
>>> abelianize(FreeWord.parse("o1 o2 o1^-1 o2^-1"))
{'o1': 0, 'o2': 0}
"""

from __future__ import annotations

import re
import threading
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping, Sequence
from functools import lru_cache
from itertools import chain
from operator import attrgetter, index, neg
from typing import Any, Final, final

from beamfilter.errors import FreeGroupError, ParseError

__all__ = ["FreeWord", "Letter", "abelianize", "as_free_word", "substitute"]

Letter = tuple[str, int]
"""One letter of a word: a generator name and an exponent, ``+1`` or ``-1``."""

# The process-wide generator table. Code 0 is never a generator: the reduction loop uses it as the
# bottom-of-stack sentinel, and ``top + c == 0`` then detects cancellation with one addition.
_LOCK: Final = threading.Lock()
_CODE: dict[str, int] = {}
_NAME: list[str] = [""]
_TOKEN: dict[int, str] = {}  # signed code -> token ("o1" or "o1^-1")
_TOKEN_CODE: dict[str, int] = {}  # the inverse of _TOKEN, the fast path of parse
_NAME_BAD: Final = re.compile(r"[\s^]")
_POWER: Final = re.compile(r"(-?[0-9]+)\Z")


def _check_name(name: object) -> str | None:
    """Why ``name`` is not a valid generator name, or ``None`` when it is."""
    if not isinstance(name, str):
        return f"a generator name must be a string, not {type(name).__name__}"
    if not name:
        return "a generator name must not be empty"
    if name == "1":
        return "'1' is the identity, not a generator name"
    if _NAME_BAD.search(name):
        return "a generator name must not contain whitespace or '^'"
    return None


def _register(name: str) -> int:
    """The positive code of generator ``name``, registering it on first use.

    Raises
    ------
    FreeGroupError
        If ``name`` is not a valid generator name.
    """
    code = _CODE.get(name)
    if code is not None:
        return code
    problem = _check_name(name)
    if problem is not None:
        raise FreeGroupError(problem, where=f"generator {name!r}")
    with _LOCK:
        code = _CODE.get(name)
        if code is None:
            code = len(_NAME)
            # Publish the token tables before _CODE so that a reader who finds the code (without
            # the lock) also finds its tokens.
            _TOKEN[code] = name
            _TOKEN[-code] = name + "^-1"
            _TOKEN_CODE[name] = code
            _TOKEN_CODE[name + "^-1"] = -code
            _NAME.append(name)
            _CODE[name] = code
    return code


def _reduce(codes: Iterable[int]) -> tuple[int, ...]:
    """Freely reduce a sequence of signed codes in one stack pass."""
    # The top of the stack lives in a local and the list holds what is below it, starting with the
    # sentinel 0: the fastest form of this loop among those measured on CPython 3.11.
    below: list[int] = []
    push = below.append
    pop = below.pop
    top = 0
    for c in codes:
        if top + c:
            push(top)
            top = c
        else:
            top = pop()
    push(top)
    return tuple(below[1:])


def _power_codes(codes: tuple[int, ...], n: int) -> tuple[int, ...]:
    """The reduced codes of ``w**n`` for reduced ``w`` and ``n >= 1``."""
    # w = a c a^-1 with c cyclically reduced, so w^n = a c^n a^-1 with no cancellation inside c^n.
    i, j = 0, len(codes) - 1
    while i < j and codes[i] == -codes[j]:
        i += 1
        j -= 1
    head = codes[:i]
    core = codes[i : j + 1]
    return head + core * n + tuple(map(neg, reversed(head)))


@lru_cache(maxsize=64)
def _rank_table(order: tuple[str, ...]) -> dict[int, int]:
    if len(set(order)) != len(order):
        raise FreeGroupError(f"the generator order {list(order)!r} repeats a generator")
    table: dict[int, int] = {}
    for position, name in enumerate(order):
        code = _register(name)
        table[code] = 2 * position
        table[-code] = 2 * position + 1
    return table


#: The largest ``|n|`` in a token ``g^n``: a power is expanded into letters, one per unit.
MAX_EXPONENT = 10**6


def _parse_token(token: str, position: int) -> tuple[int, int]:
    """Read one token as ``(positive code, exponent)``; the identity token gives ``(0, 0)``."""
    name, caret, power = token.partition("^")
    if token == "1":
        return 0, 0
    if not caret:
        exponent = 1
    elif not power:
        raise ParseError(position, token, "missing exponent after '^'")
    elif _POWER.match(power) is None:
        raise ParseError(position, token, "the exponent must be an integer such as 2 or -1")
    else:
        # checked on the digits first: a huge literal would be slow even to convert
        digits = power.lstrip("+-").lstrip("0")
        if len(digits) > len(str(MAX_EXPONENT)) or abs(int(power)) > MAX_EXPONENT:
            raise ParseError(position, token,
                             f"the exponent is too large (at most {MAX_EXPONENT} either way)")
        exponent = int(power)
    if name == "1":
        raise ParseError(position, token, "the identity '1' takes no exponent")
    problem = _check_name(name)
    if problem is not None:
        raise ParseError(position, token, problem)
    return _register(name), exponent


def _codes_of_tokens(tokens: Sequence[object]) -> tuple[int, ...]:
    try:
        # Fast path: every token is a plain letter of a known generator.
        return _reduce(map(_TOKEN_CODE.__getitem__, tokens))  # type: ignore[arg-type]
    except (KeyError, TypeError):
        pass
    letters: list[int] = []
    for position, token in enumerate(tokens):
        if not isinstance(token, str):
            raise ParseError(position, repr(token), "a token must be a string")
        code, exponent = _parse_token(token, position)
        if exponent > 0:
            letters.extend([code] * exponent)
        elif exponent < 0:
            letters.extend([-code] * -exponent)
    return _reduce(letters)


@final
class FreeWord:
    """An element of the free group on named generators, always freely reduced.

    Build words with :meth:`parse`, :meth:`from_json`, :meth:`from_letters`, :meth:`generator`,
    :meth:`identity` or :meth:`product`; ``FreeWord(letters)`` is :meth:`from_letters`. Words are
    immutable and hashable; ``==`` compares reduced forms.

    Parameters
    ----------
    letters
        Letters ``(generator, exponent)`` with exponent ``+1`` or ``-1``, in order; they need not
        be reduced.

    Raises
    ------
    ParseError
        If a letter is not a pair of a valid generator name and ``±1`` (naming its position).

    See Also
    --------
    abelianize : exponent sums (winding numbers).
    substitute : the homomorphism defined by images of the generators.

    Examples
    --------
    >>> w = FreeWord([("o1", 1), ("o2", 1), ("o2", -1), ("o3", -1)])
    >>> w
    FreeWord.parse('o1 o3^-1')
    >>> len(w), w.letters
    (2, (('o1', 1), ('o3', -1)))
    >>> w * w.inverse() == FreeWord.identity()
    True
    >>> print(FreeWord.parse("o1 o2") ** 3)
    o1 o2 o1 o2 o1 o2
    """

    __slots__ = ("_codes", "_hash")

    _codes: tuple[int, ...]
    _hash: int | None

    def __init__(self, letters: Iterable[Letter] = ()) -> None:
        object.__setattr__(self, "_codes", _codes_of_letters(letters))
        object.__setattr__(self, "_hash", None)

    @classmethod
    def _make(cls, codes: tuple[int, ...]) -> FreeWord:
        """Wrap codes that are already reduced, without checking."""
        word = object.__new__(cls)
        object.__setattr__(word, "_codes", codes)
        object.__setattr__(word, "_hash", None)
        return word

    # --- construction ---------------------------------------------------------------------

    @classmethod
    def identity(cls) -> FreeWord:
        """The identity element (the empty word).

        Examples
        --------
        >>> print(FreeWord.identity())
        1
        >>> FreeWord.identity().is_identity
        True
        """
        return _IDENTITY

    @classmethod
    def generator(cls, name: str) -> FreeWord:
        """The one-letter word of generator ``name``.

        Raises
        ------
        FreeGroupError
            If ``name`` is not a valid generator name.

        Examples
        --------
        >>> FreeWord.generator("o2").inverse()
        FreeWord.parse('o2^-1')
        """
        return cls._make((_register(name),))

    @classmethod
    def from_letters(cls, letters: Iterable[Letter]) -> FreeWord:
        """The reduced word of a sequence of letters.

        Parameters
        ----------
        letters
            Pairs ``(generator, exponent)`` with exponent ``+1`` or ``-1``.

        Returns
        -------
        FreeWord
            The freely reduced product of the letters, in order.

        Raises
        ------
        ParseError
            If a letter is not such a pair; ``index`` is its position.

        Examples
        --------
        >>> print(FreeWord.from_letters([("o1", 1), ("o2", -1), ("o2", 1)]))
        o1
        >>> FreeWord.from_letters([("o1", 2)])
        Traceback (most recent call last):
        ...
        beamfilter.errors.ParseError: position 1: "('o1', 2)": the exponent of a letter must be ...
        """
        return cls._make(_codes_of_letters(letters))

    @classmethod
    def parse(cls, text: str) -> FreeWord:
        """Read a word in the text form of docs/homotopy-basis.md.

        Tokens are separated by whitespace. A token is a generator ``o1``, an inverse ``o1^-1``,
        a power ``o1^3`` or ``o1^-2`` (also ``o1^1`` and ``o1^0``), or the identity ``1``. The
        empty string is the identity too. The word need not be reduced.

        Parameters
        ----------
        text
            The word.

        Returns
        -------
        FreeWord
            The reduced word.

        Raises
        ------
        beamfilter.errors.ParseError
            With the 0-based token ``index``, the ``token`` and the ``problem``.

        Examples
        --------
        >>> print(FreeWord.parse("o1 o2^2 o2^-1 o3^-1"))
        o1 o2 o3^-1
        >>> FreeWord.parse("1") == FreeWord.parse("") == FreeWord.identity()
        True
        >>> FreeWord.parse("o1 o2^")
        Traceback (most recent call last):
        ...
        beamfilter.errors.ParseError: position 2: 'o2^': missing exponent after '^'
        """
        if not isinstance(text, str):
            raise TypeError(f"FreeWord.parse expects a str, not {type(text).__name__}")
        return cls._make(_codes_of_tokens(text.split()))

    @classmethod
    def from_json(cls, tokens: Sequence[str]) -> FreeWord:
        """Read a word in the JSON form of docs/homotopy-basis.md: a list of tokens.

        Tokens such as ``["o1", "o2^-1"]``.

        Each entry is one token of the text form (see :meth:`parse`); ``[]`` is the identity.

        Parameters
        ----------
        tokens
            The decoded JSON list.

        Returns
        -------
        FreeWord
            The reduced word.

        Raises
        ------
        TypeError
            If ``tokens`` is a string or not a sequence.
        beamfilter.errors.ParseError
            If an entry is not a valid token, with its index.

        Examples
        --------
        >>> print(FreeWord.from_json(["o1", "o2^-1"]))
        o1 o2^-1
        >>> FreeWord.from_json(["o1", 2])
        Traceback (most recent call last):
        ...
        beamfilter.errors.ParseError: position 2: '2': a token must be a string
        """
        if isinstance(tokens, str | bytes) or not isinstance(tokens, Sequence):
            raise TypeError(
                f"FreeWord.from_json expects a list of tokens, not {type(tokens).__name__}"
            )
        return cls._make(_codes_of_tokens(tokens))

    @classmethod
    def product(cls, words: Iterable[FreeWord]) -> FreeWord:
        """The product of many words, in linear time.

        ``FreeWord.product(ws)`` equals ``functools.reduce(operator.mul, ws, identity)`` but does
        one reduction pass over all letters instead of copying the partial product each time.

        Raises
        ------
        TypeError
            If an item is not a :class:`FreeWord`.

        Examples
        --------
        >>> o1, o2 = FreeWord.generator("o1"), FreeWord.generator("o2")
        >>> print(FreeWord.product([o1, o2, o1.inverse(), o2.inverse()]))
        o1 o2 o1^-1 o2^-1
        """
        items = words if isinstance(words, list | tuple) else list(words)
        # FreeWord is final, so an exact type check is the isinstance check, done at C speed.
        if not set(map(type, items)) <= {FreeWord}:
            bad = next(item for item in items if not isinstance(item, FreeWord))
            raise TypeError(f"FreeWord.product: not a FreeWord: {bad!r}")
        return cls._make(_reduce(chain.from_iterable(map(_CODES_OF, items))))

    # --- views ----------------------------------------------------------------------------

    @property
    def letters(self) -> tuple[Letter, ...]:
        """The letters of the reduced word, as ``(generator, ±1)`` pairs."""
        name = _NAME
        return tuple((name[c], 1) if c > 0 else (name[-c], -1) for c in self._codes)

    @property
    def generators(self) -> frozenset[str]:
        """The generators that occur in the reduced word.

        Examples
        --------
        >>> sorted(FreeWord.parse("o1 o2 o1^-1").generators)
        ['o1', 'o2']
        """
        name = _NAME
        return frozenset(name[abs(c)] for c in set(self._codes))

    @property
    def is_identity(self) -> bool:
        """Whether this is the identity (the empty word)."""
        return not self._codes

    def to_json(self) -> list[str]:
        """The JSON form of docs/homotopy-basis.md: one token per letter, ``"o1"`` or ``"o1^-1"``.

        Examples
        --------
        >>> FreeWord.parse("o1^2 o2^-1").to_json()
        ['o1', 'o1', 'o2^-1']
        >>> FreeWord.identity().to_json()
        []
        """
        return list(map(_TOKEN.__getitem__, self._codes))

    def shortlex_key(self, order: Sequence[str]) -> tuple[int, tuple[int, ...]]:
        """A sort key for the shortlex order: shorter words first, then letter by letter.

        Letters compare by the position of their generator in ``order``, and a generator comes
        just before its inverse: ``g1 < g1^-1 < g2 < g2^-1 < …``.

        Parameters
        ----------
        order
            Every generator of the word, each once, in the order to use.

        Returns
        -------
        tuple
            ``(length, letter ranks)``; compare keys of words with the same ``order`` only.

        Raises
        ------
        FreeGroupError
            If a generator of the word is missing from ``order`` or ``order`` repeats one.

        Examples
        --------
        >>> words = [FreeWord.parse(t) for t in ["o2", "o1^-1 o2", "o1^-1", "o1"]]
        >>> [str(w) for w in sorted(words, key=lambda w: w.shortlex_key(["o1", "o2"]))]
        ['o1', 'o1^-1', 'o2', 'o1^-1 o2']
        """
        table = _rank_table(tuple(order))
        try:
            ranks = tuple(map(table.__getitem__, self._codes))
        except KeyError:
            missing = sorted(self.generators.difference(order))
            raise FreeGroupError(
                f"generators {missing!r} of {str(self)!r} are not in the order {list(order)!r}"
            ) from None
        return len(ranks), ranks

    # --- group operations -----------------------------------------------------------------

    def inverse(self) -> FreeWord:
        """The inverse word: letters reversed and inverted.

        Examples
        --------
        >>> print(FreeWord.parse("o1 o2^-1").inverse())
        o2 o1^-1
        """
        return FreeWord._make(tuple(map(neg, reversed(self._codes))))

    def __mul__(self, other: FreeWord) -> FreeWord:
        if not isinstance(other, FreeWord):
            return NotImplemented
        a, b = self._codes, other._codes
        if not a:
            return other
        if not b:
            return self
        # Both factors are reduced, so cancellation happens only at the junction.
        k, limit, last = 0, min(len(a), len(b)), len(a) - 1
        while k < limit and a[last - k] == -b[k]:
            k += 1
        return FreeWord._make(a[: len(a) - k] + b[k:] if k else a + b)

    def __pow__(self, exponent: int) -> FreeWord:
        try:
            n = index(exponent)
        except TypeError:
            return NotImplemented
        if n == 0 or not self._codes:
            return _IDENTITY
        if n < 0:
            return FreeWord._make(_power_codes(self.inverse()._codes, -n))
        return FreeWord._make(_power_codes(self._codes, n))

    # --- value protocol -------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._codes)

    def __iter__(self) -> Iterator[Letter]:
        return iter(self.letters)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FreeWord):
            return NotImplemented
        return self._codes == other._codes

    def __hash__(self) -> int:
        h = self._hash
        if h is None:
            h = hash(("FreeWord", self._codes))
            object.__setattr__(self, "_hash", h)
        return h

    def __str__(self) -> str:
        if not self._codes:
            return "1"
        return " ".join(map(_TOKEN.__getitem__, self._codes))

    def __repr__(self) -> str:
        return f"FreeWord.parse({str(self)!r})"

    def __reduce__(self) -> tuple[Any, tuple[list[str]]]:
        # Codes are private to a process; pickle by names.
        return (FreeWord.from_json, (self.to_json(),))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"FreeWord is immutable: cannot set {name!r}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"FreeWord is immutable: cannot delete {name!r}")


_CODES_OF: Final = attrgetter("_codes")
_IDENTITY: Final = FreeWord._make(())


def _letter_problem(letter: Any) -> str | None:
    """Why ``letter`` is not a letter, or ``None`` when it is (the checks of the fast loop)."""
    try:
        name, exponent = letter
    except (TypeError, ValueError):
        return "a letter must be a pair (generator, 1 or -1)"
    problem = _check_name(name)
    if problem is not None:
        return problem
    if not (exponent == 1 or exponent == -1):
        return "the exponent of a letter must be 1 or -1"
    return None


def _codes_of_letters(letters: Iterable[Letter]) -> tuple[int, ...]:
    if isinstance(letters, FreeWord):
        return letters._codes
    if isinstance(letters, str | bytes):
        raise TypeError("letters must be (generator, ±1) pairs; use FreeWord.parse for text")
    # A list can be scanned again to say which letter is bad, so the loop needs no counter.
    sequence = letters if isinstance(letters, list | tuple) else list(letters)
    code = _CODE
    below: list[int] = []
    push = below.append
    pop = below.pop
    top = 0
    # The same loop as _reduce with the name lookup inlined: a separate conversion pass costs
    # more than the reduction itself.
    try:
        for name, exponent in sequence:
            try:
                c = code[name]
            except KeyError:
                c = _register(name)
            if exponent == -1:
                c = -c
            elif exponent != 1:
                raise FreeGroupError("the exponent of a letter must be 1 or -1")
            if top + c:
                push(top)
                top = c
            else:
                top = pop()
    except (TypeError, ValueError):
        for position, letter in enumerate(sequence):
            problem = _letter_problem(letter)
            if problem is not None:
                raise ParseError(position, repr(letter), problem) from None
        raise
    push(top)
    return tuple(below[1:])


def _check_word(word: object, caller: str) -> None:
    if not isinstance(word, FreeWord):
        raise TypeError(f"{caller} expects a FreeWord, not {type(word).__name__}")


def as_free_word(item: FreeWord | str | Sequence[str]) -> FreeWord:
    """A class as the topology functions take it: a :class:`FreeWord`, its text or its JSON form.

    Examples
    --------
    >>> as_free_word("o1 o2^-1") == as_free_word(["o1", "o2^-1"]) == FreeWord.parse("o1 o2^-1")
    True
    """
    if isinstance(item, FreeWord):
        return item
    if isinstance(item, str):
        return FreeWord.parse(item)
    return FreeWord.from_json(list(item))


def abelianize(word: FreeWord, generators: Sequence[str] | None = None) -> dict[str, int]:
    """The exponent sum of each generator: the image of ``word`` in the free abelian group.

    For a loop's word in the basis of docs/homotopy-basis.md these are its winding numbers around
    the obstacles.

    Parameters
    ----------
    word
        The word.
    generators
        The generators to report, in this order, zeros included. Generators of ``word`` that are
        not listed are left out (their sums do not affect the others). By default, the generators
        that occur in ``word``, in order of first occurrence.

    Returns
    -------
    dict of str to int
        Exponent sum of each generator.

    Raises
    ------
    FreeGroupError
        If ``generators`` repeats a name.

    Examples
    --------
    >>> w = FreeWord.parse("o1 o2 o1 o3^-1 o2^-1")
    >>> abelianize(w)
    {'o1': 2, 'o2': 0, 'o3': -1}
    >>> abelianize(w, ["o3", "o4"])
    {'o3': -1, 'o4': 0}
    """
    _check_word(word, "abelianize")
    counts = Counter(word._codes)
    if generators is None:
        first = dict.fromkeys(map(abs, word._codes))
        return {_NAME[c]: counts[c] - counts[-c] for c in first}
    names = list(generators)
    if len(set(names)) != len(names):
        raise FreeGroupError(f"generators {names!r} repeat a name")
    result: dict[str, int] = {}
    for name in names:
        c = _CODE.get(name)
        result[name] = 0 if c is None else counts[c] - counts[-c]
    return result


def substitute(word: FreeWord, mapping: Mapping[str, FreeWord]) -> FreeWord:
    """Apply the homomorphism that sends each generator ``g`` to ``mapping[g]``.

    Generators that are not keys of ``mapping`` go to the identity, so their letters are deleted:
    substituting with a partial mapping both renames and projects. Keys that do not occur in
    ``word`` are ignored.

    Parameters
    ----------
    word
        The word to map.
    mapping
        The image of each generator kept.

    Returns
    -------
    FreeWord
        The reduced image of ``word``.

    Raises
    ------
    TypeError
        If a value of ``mapping`` is not a :class:`FreeWord`.

    Examples
    --------
    >>> w = FreeWord.parse("a b a^-1")
    >>> print(substitute(w, {"a": FreeWord.parse("o1 o2"), "b": FreeWord.parse("o3")}))
    o1 o2 o3 o2^-1 o1^-1
    >>> print(substitute(w, {"b": FreeWord.parse("o3")}))
    o3
    """
    _check_word(word, "substitute")
    images: dict[int, tuple[int, ...]] = {}
    for name, image in mapping.items():
        if not isinstance(image, FreeWord):
            raise TypeError(f"the image of {name!r} is not a FreeWord: {image!r}")
        c = _CODE.get(name)
        if c is not None:
            images[c] = image._codes
            images[-c] = image.inverse()._codes
    for c in set(word._codes):
        images.setdefault(c, ())
    return FreeWord._make(_reduce(chain.from_iterable(map(images.__getitem__, word._codes))))
