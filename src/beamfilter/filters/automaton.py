"""Question filters as abstract deterministic Moore machines (docs/bodies.md).

A *question filter* is the deterministic automaton whose states are the reachable information
states of a combinatorial filter and whose output in each state is the set of answers that state
allows. Nothing here knows about geometry: a :class:`QuestionFilter` is only

- states ``0 .. n-1`` and an ``initial`` state,
- an ``alphabet`` of observation strings (``"a"``, ``"b"``, ``"a'"`` …),
- a *partial* transition function: a missing ``(state, symbol)`` entry means that observation is
  impossible in that state (and a "don't care" for :mod:`beamfilter.filters.reduction`),
- one hashable output value per state, and optional display labels.

Output sequences follow the Moore convention: :meth:`QuestionFilter.run` returns the output of the
initial state followed by one output per observation.

The module holds the model and its small queries; what has a purpose of its own lives beside it:
:mod:`~beamfilter.filters.pairs` (comparing two machines, word by word at once),
:mod:`~beamfilter.filters.quotient` (the machine of classes of states) and
:mod:`~beamfilter.filters.filter_formats` (JSON, ``dot``, :data:`IMPOSSIBLE`). It is longer than
the house's ~500 lines because :class:`QuestionFilter` is one value with some thirty public
methods, each with a runnable example; their bodies are short.
"""

from __future__ import annotations

import json
import operator
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, SupportsIndex, TypeVar

from beamfilter.errors import InconsistentWordError, InvalidFilterError, ParseError
from beamfilter.filters.filter_formats import (
    IMPOSSIBLE,
    filter_fields_from_json,
    filter_to_dict,
    filter_to_dot,
    format_output,
)
from beamfilter.filters.pairs import StatePair, search_pairs
from beamfilter.filters.quotient import quotient_fields
from beamfilter.observation import Observation
from beamfilter.words import tokenize

__all__ = [
    "IMPOSSIBLE",
    "QuestionFilter",
    "Symbol",
    "format_output",
]

Symbol = str
"""An observation as the filter sees it: its text form (docs/filters.md), e.g. ``"a"``, ``"a'"``."""

T = TypeVar("T", bound=Hashable)



def _as_state(value: object, n: int, where: str) -> int:
    # bool is an int subclass; True as a state is almost certainly a bug upstream. Plain ints
    # skip the protocol check, which costs tens of microseconds per call.
    if type(value) is not int and (
        isinstance(value, bool) or not isinstance(value, SupportsIndex)
    ):
        raise InvalidFilterError(where, f"state {value!r} is not an integer")
    state = operator.index(value)
    if not 0 <= state < n:
        raise InvalidFilterError(where, f"state {state} is out of range 0..{n - 1}")
    return state


def _as_symbol(value: object, where: str) -> Symbol:
    if isinstance(value, Observation):
        return str(value)
    if not isinstance(value, str) or not value:
        raise InvalidFilterError(where, f"symbol {value!r} is not a non-empty string")
    return value


@dataclass(frozen=True, kw_only=True, eq=False)
class QuestionFilter:
    """An immutable deterministic partial Moore machine.

    Parameters
    ----------
    initial
        The initial state.
    alphabet
        The observation symbols, in a fixed order (used for deterministic traversals).
    transitions
        ``(state, symbol) -> state``; a missing key means the observation is impossible there.
    outputs
        One hashable output per state; its length is the number of states.
    state_labels
        Optional display name per state.

    Raises
    ------
    InvalidFilterError
        With the offending value, when a state is out of range, a symbol is not in the alphabet,
        an output is unhashable, the alphabet repeats a symbol, and so on.

    Examples
    --------
    A filter for "were there an even number of crossings?" that forbids two ``b`` in a row:

    >>> f = QuestionFilter(
    ...     initial=0,
    ...     alphabet=("a", "b"),
    ...     transitions={(0, "a"): 1, (0, "b"): 2, (1, "a"): 0, (1, "b"): 0, (2, "a"): 0},
    ...     outputs=(True, False, False),
    ... )
    >>> f.run("a b")
    [True, False, True]
    >>> f.accepts(["b", "b"])
    False
    """

    initial: int
    alphabet: tuple[Symbol, ...]
    transitions: Mapping[tuple[int, Symbol], int]
    outputs: tuple[Hashable, ...]
    state_labels: tuple[str, ...] | None = None
    _succ: tuple[Mapping[Symbol, int], ...] = field(init=False, repr=False)
    _known: frozenset[Symbol] = field(init=False, repr=False)
    _compact_ok: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        outputs = tuple(self.outputs)
        n = len(outputs)
        if n == 0:
            raise InvalidFilterError("outputs", "a filter needs at least one state")
        for i, out in enumerate(outputs):
            try:
                hash(out)
            except TypeError:
                raise InvalidFilterError(
                    "outputs", f"output of state {i} ({out!r}) is not hashable"
                ) from None

        alphabet = tuple(_as_symbol(y, "alphabet") for y in self.alphabet)
        if len(set(alphabet)) != len(alphabet):
            dupes = sorted({y for y in alphabet if alphabet.count(y) > 1})
            raise InvalidFilterError("alphabet", f"repeated symbols {dupes}")
        known = set(alphabet)

        initial = _as_state(self.initial, n, "initial")

        succ: list[dict[Symbol, int]] = [{} for _ in range(n)]
        items: list[tuple[tuple[int, Symbol], int]] = []
        for key, target in self.transitions.items():
            # the usual case, plain ints and known str symbols, checked inline: the calls
            # below cost more than the rest of building a filter of a few hundred states
            if (type(key) is tuple and len(key) == 2 and type(key[0]) is int
                    and type(target) is int and 0 <= key[0] < n and 0 <= target < n
                    and type(key[1]) is str and key[1] in known):
                src, sym, dst = key[0], key[1], target
                if sym in succ[src]:
                    raise InvalidFilterError(
                        "transitions", f"two transitions from state {src} on {sym!r}")
                succ[src][sym] = dst
                items.append(((src, sym), dst))
                continue
            if not isinstance(key, tuple) or len(key) != 2:
                raise InvalidFilterError(
                    "transitions", f"key {key!r} is not a (state, symbol) pair"
                )
            src = _as_state(key[0], n, f"transitions[{key!r}]")
            sym = _as_symbol(key[1], f"transitions[{key!r}]")
            if sym not in known:
                raise InvalidFilterError(
                    f"transitions[{key!r}]", f"symbol {sym!r} is not in the alphabet {alphabet}"
                )
            dst = _as_state(target, n, f"transitions[{key!r}]")
            if sym in succ[src]:
                # Possible when the same key is given once as a str and once as an Observation.
                raise InvalidFilterError(
                    "transitions", f"two transitions from state {src} on {sym!r}"
                )
            succ[src][sym] = dst
            items.append(((src, sym), dst))
        order = {y: i for i, y in enumerate(alphabet)}
        items.sort(key=lambda kv: (kv[0][0], order[kv[0][1]]))

        labels = self.state_labels
        if labels is not None:
            labels = tuple(labels)
            if len(labels) != n:
                raise InvalidFilterError(
                    "state_labels", f"{len(labels)} labels for {n} states"
                )
            for i, lab in enumerate(labels):
                if not isinstance(lab, str):
                    raise InvalidFilterError(
                        "state_labels", f"label of state {i} ({lab!r}) is not a string"
                    )

        # Frozen dataclass: normalised copies go in through object.__setattr__, so later mutation
        # of the caller's dict cannot change this filter.
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "alphabet", alphabet)
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "transitions", MappingProxyType(dict(items)))
        object.__setattr__(self, "state_labels", labels)
        object.__setattr__(self, "_succ", tuple(MappingProxyType(d) for d in succ))
        object.__setattr__(self, "_known", frozenset(alphabet))
        object.__setattr__(self, "_compact_ok",
                           all(isinstance(y, str) and len(y.rstrip("'")) == 1 for y in alphabet))

    # -- value semantics ------------------------------------------------------------------------

    def _key(self) -> tuple[Any, ...]:
        return (
            self.initial,
            self.alphabet,
            tuple(self.transitions.items()),
            self.outputs,
            self.state_labels,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, QuestionFilter):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __reduce__(self) -> tuple[Any, ...]:
        # The read-only views cannot be pickled; rebuild from plain values (and re-validate).
        return (
            _rebuild,
            (self.initial, self.alphabet, dict(self.transitions), self.outputs, self.state_labels),
        )

    # -- basic queries --------------------------------------------------------------------------

    @property
    def n_states(self) -> int:
        """Number of states (reachable or not).

        Examples
        --------
        >>> QuestionFilter(initial=0, alphabet=("a",), transitions={}, outputs=(1, 2)).n_states
        2
        """
        return len(self.outputs)

    def output(self, state: int) -> Hashable:
        """The output value of ``state``.

        Examples
        --------
        >>> QuestionFilter(initial=0, alphabet=(), transitions={}, outputs=("x",)).output(0)
        'x'
        """
        return self.outputs[_as_state(state, self.n_states, "state")]

    def label(self, state: int) -> str:
        """Display name of ``state``: its label, else its number.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=(), transitions={}, outputs=(0,),
        ...                    state_labels=("T",))
        >>> f.label(0)
        'T'
        """
        state = _as_state(state, self.n_states, "state")
        return self.state_labels[state] if self.state_labels is not None else str(state)

    def successors(self, state: int) -> Mapping[Symbol, int]:
        """The defined transitions of ``state`` as a read-only ``symbol -> state`` mapping.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={(0, "b"): 0},
        ...                    outputs=(0,))
        >>> dict(f.successors(0))
        {'b': 0}
        """
        return self._succ[_as_state(state, self.n_states, "state")]

    def step(self, state: int, symbol: Symbol | Observation) -> int | None:
        """The successor of ``state`` on ``symbol``, or ``None`` if the observation is impossible.

        Raises
        ------
        ParseError
            If ``symbol`` is not in the alphabet.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={(0, "a"): 0},
        ...                    outputs=(0,))
        >>> f.step(0, "a"), f.step(0, "b")
        (0, None)
        """
        sym = self._symbol(symbol, 0)
        return self._succ[_as_state(state, self.n_states, "state")].get(sym)

    def _symbol(self, symbol: object, index: int) -> Symbol:
        sym = str(symbol) if isinstance(symbol, Observation) else symbol
        if not isinstance(sym, str) or sym not in self._known:
            raise ParseError(index, str(symbol), f"not in the filter's alphabet {self.alphabet}")
        return sym

    def parse_word(self, word: str | Iterable[Symbol | Observation]) -> tuple[Symbol, ...]:
        """Normalise a word to a tuple of symbols of this filter's alphabet.

        A string is split at whitespace and commas (docs/filters.md); a token that is not a symbol
        but spells symbols back to back (``"ab'c"``) is read in that compact form.

        Raises
        ------
        ParseError
            Naming the 0-based position and token of the first unknown symbol.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a", "a'", "b"), transitions={},
        ...                    outputs=(0,))
        >>> f.parse_word("a, b a'"), f.parse_word("aa'b")
        (('a', 'b', "a'"), ('a', "a'", 'b'))
        """
        if not isinstance(word, str):
            return tuple(self._symbol(y, i) for i, y in enumerate(word))
        known = self._known
        out: list[Symbol] = []
        for token in tokenize(word):
            if token in known:
                out.append(token)
                continue
            # the compact form is only unambiguous when every label is one character
            # (docs/filters.md)
            compact = tokenize(token, compact=True)
            if self._compact_ok and all(c in known for c in compact):
                out.extend(compact)
                continue
            self._symbol(token, len(out))  # raises with the position
        return tuple(out)

    # -- running --------------------------------------------------------------------------------

    def trace(self, word: str | Iterable[Symbol | Observation]) -> list[int]:
        """The states visited on ``word``: the initial state, then one per observation.

        Raises
        ------
        InconsistentWordError
            At the first impossible observation.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1, (1, "a"): 0},
        ...                    outputs=("even", "odd"))
        >>> f.trace("a a a")
        [0, 1, 0, 1]
        """
        state = self.initial
        states = [state]
        for i, sym in enumerate(self.parse_word(word)):
            nxt = self._succ[state].get(sym)
            if nxt is None:
                raise InconsistentWordError(i, sym, self.label(state))
            state = nxt
            states.append(state)
        return states

    def run(self, word: str | Iterable[Symbol | Observation]) -> list[Hashable]:
        """The output sequence on ``word``: ``len(word) + 1`` values, the initial output first.

        Raises
        ------
        InconsistentWordError
            At the first impossible observation.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1, (1, "a"): 0},
        ...                    outputs=("even", "odd"))
        >>> f.run(["a", "a"])
        ['even', 'odd', 'even']
        """
        return [self.outputs[s] for s in self.trace(word)]

    def accepts(self, word: str | Iterable[Symbol | Observation]) -> bool:
        """Whether every observation of ``word`` is possible from the initial state.

        Symbols outside the alphabet raise :class:`~beamfilter.errors.ParseError` rather than
        returning ``False``, so a mismatched alphabet is not mistaken for an impossible word.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={(0, "a"): 0},
        ...                    outputs=(0,))
        >>> f.accepts("a a"), f.accepts("a b"), f.accepts("")
        (True, False, True)
        """
        state = self.initial
        for sym in self.parse_word(word):
            nxt = self._succ[state].get(sym)
            if nxt is None:
                return False
            state = nxt
        return True

    # -- structure ------------------------------------------------------------------------------

    def reachable_states(self) -> tuple[int, ...]:
        """The states reachable from the initial state, in breadth-first order.

        Successors are visited in alphabet order, so the order is deterministic; it is the
        numbering :meth:`reachable` uses.

        Examples
        --------
        >>> f = QuestionFilter(initial=2, alphabet=("a",), transitions={(2, "a"): 0},
        ...                    outputs=(0, 1, 2))
        >>> f.reachable_states()
        (2, 0)
        """
        seen = {self.initial}
        order = [self.initial]
        queue = deque(order)
        while queue:
            s = queue.popleft()
            for y in self.alphabet:
                t = self._succ[s].get(y)
                if t is not None and t not in seen:
                    seen.add(t)
                    order.append(t)
                    queue.append(t)
        return tuple(order)

    def reachable(self) -> QuestionFilter:
        """The filter trimmed to its reachable states, renumbered in breadth-first order.

        State ``i`` of the result is state ``self.reachable_states()[i]``; the initial state
        becomes 0.

        Examples
        --------
        >>> f = QuestionFilter(initial=2, alphabet=("a",), transitions={(2, "a"): 0},
        ...                    outputs=(0, 1, 2))
        >>> g = f.reachable()
        >>> g.outputs, dict(g.transitions)
        ((2, 0), {(0, 'a'): 1})
        """
        return self.renumbered(self.reachable_states())

    def renumbered(self, order: Sequence[int]) -> QuestionFilter:
        """The sub-machine on the states ``order`` (new state ``i`` is old ``order[i]``).

        Transitions into states left out are dropped, i.e. become impossible.

        Raises
        ------
        InvalidFilterError
            If ``order`` repeats a state or leaves out the initial state.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1},
        ...                    outputs=("x", "y"))
        >>> f.renumbered([1, 0]).initial
        1
        """
        index: dict[int, int] = {}
        for new, old in enumerate(order):
            old = _as_state(old, self.n_states, "order")
            if old in index:
                raise InvalidFilterError("order", f"state {old} appears twice")
            index[old] = new
        if self.initial not in index:
            raise InvalidFilterError("order", f"the initial state {self.initial} is left out")
        transitions = {
            (index[s], y): index[t]
            for (s, y), t in self.transitions.items()
            if s in index and t in index
        }
        labels = (
            tuple(self.state_labels[s] for s in order) if self.state_labels is not None else None
        )
        return QuestionFilter(
            initial=index[self.initial],
            alphabet=self.alphabet,
            transitions=transitions,
            outputs=tuple(self.outputs[s] for s in order),
            state_labels=labels,
        )

    def quotient(
        self,
        classes: Sequence[Iterable[int]],
        successors: Mapping[tuple[int, Symbol], int] | None = None,
        *,
        initial: int | None = None,
    ) -> QuestionFilter:
        """The machine whose states are ``classes`` of this filter's states.

        Every reduced or minimised machine is one of these: Hopcroft's blocks, the classes of a
        cover (which may overlap). Class ``i`` outputs what its members output and moves on
        ``y`` to ``successors[(i, y)]``, which must hold the ``y``-successor of every member
        that has one; with ``successors=None`` the classes must not overlap and each class
        moves to the class of its members' successors. A class keeps the label of its first
        member, with ``(+k)`` for ``k`` more.

        Parameters
        ----------
        classes
            The states of each class (non-empty).
        successors
            ``(class, symbol) -> class``; ``None``: derived, for a partition.
        initial
            The class of the new initial state; ``None``: the class holding this filter's.

        Raises
        ------
        InvalidFilterError
            When the members of a class disagree on their output, a successor is missing or
            does not hold a member's successor, a state is in two classes without
            ``successors``, or ``initial`` is ambiguous.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",),
        ...                    transitions={(0, "a"): 1, (1, "a"): 2, (2, "a"): 3},
        ...                    outputs=("x", "y", "x", "y"))
        >>> g = f.quotient([[0, 2], [1, 3]])
        >>> g.outputs, dict(g.transitions)
        (('x', 'y'), {(0, 'a'): 1, (1, 'a'): 0})
        """
        return QuestionFilter(**quotient_fields(self, classes, successors, initial))

    def distinct_outputs(self) -> tuple[Hashable, ...]:
        """The distinct output values, in order of first appearance by state number.

        Examples
        --------
        >>> QuestionFilter(initial=0, alphabet=(), transitions={},
        ...                outputs=("b", "a", "b")).distinct_outputs()
        ('b', 'a')
        """
        return tuple(dict.fromkeys(self.outputs))

    # -- comparison -----------------------------------------------------------------------------

    def counterexample(
        self, other: QuestionFilter, *, strict: bool = True
    ) -> tuple[Symbol, ...] | None:
        """A shortest word on which ``other`` fails to match this filter, or ``None``.

        With ``strict=True`` both must accept the same words and give the same outputs on them. With
        ``strict=False`` only the words this filter accepts matter: ``other`` must accept each of
        them with the same outputs (what a filter reduction must do, docs/bodies.md); elsewhere it
        may do anything. Outputs are compared with ``==``.

        The search runs breadth-first over pairs of states, so it is exhaustive for words of every
        length and the word returned is a shortest one. The empty word ``()`` means the initial
        outputs already differ.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"), transitions={(0, "a"): 0},
        ...                    outputs=(0,))
        >>> g = QuestionFilter(initial=0, alphabet=("a", "b"),
        ...                    transitions={(0, "a"): 0, (0, "b"): 0}, outputs=(0,))
        >>> f.counterexample(g), f.counterexample(g, strict=False)
        (('b',), None)
        """
        symbols = tuple(dict.fromkeys(self.alphabet + other.alphabet))
        mine, theirs = self._succ, other._succ

        def moves(pair: StatePair) -> Iterator[tuple[Symbol, StatePair | str]]:
            sp, sq = mine[pair[0]], theirs[pair[1]]
            for y in symbols:
                tp, tq = sp.get(y), sq.get(y)
                if tp is None and (not strict or tq is None):
                    continue
                if tp is None or tq is None:
                    yield y, "one filter cannot follow the other"
                else:
                    yield y, (tp, tq)

        def check(pair: StatePair) -> str | None:
            return "outputs differ" if self.outputs[pair[0]] != other.outputs[pair[1]] else None

        return search_pairs((self.initial, other.initial), moves, check=check).word

    def is_equivalent(self, other: QuestionFilter, *, strict: bool = True) -> bool:
        """Whether ``other`` behaves like this filter; see :meth:`counterexample` for ``strict``.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 1, (1, "a"): 0},
        ...                    outputs=("x", "x"))
        >>> g = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 0},
        ...                    outputs=("x",))
        >>> f.is_equivalent(g)
        True
        """
        return self.counterexample(other, strict=strict) is None

    # -- construction ---------------------------------------------------------------------------

    @classmethod
    def explore(
        cls,
        initial: T,
        alphabet: Sequence[Symbol],
        step: Callable[[T, Symbol], T | None],
        output: Callable[[T], Hashable],
        *,
        label: Callable[[T], str] | None = None,
        max_states: int | None = 1_000_000,
    ) -> tuple[QuestionFilter, list[T]]:
        """Build the filter of all information states reachable from ``initial``.

        Parameters
        ----------
        initial
            The initial information state (any hashable value).
        alphabet
            The observation symbols.
        step
            ``step(info, symbol)``: the next information state, or ``None`` when the observation
            is impossible (map an empty information state to ``None``).
        output
            The answer set (or any hashable output) of an information state.
        label
            Optional display label of an information state.
        max_states
            Stop with an error beyond this many states (``None``: no limit).

        Returns
        -------
        tuple
            The filter and the list of information states, state ``i`` being ``infos[i]``;
            states are numbered breadth-first in alphabet order.

        Raises
        ------
        InvalidFilterError
            If more than ``max_states`` information states are reachable.

        Examples
        --------
        Count crossings modulo 3:

        >>> f, infos = QuestionFilter.explore(0, ("a",), lambda k, y: (k + 1) % 3, lambda k: k)
        >>> f.n_states, infos, f.run("a a a a")
        (3, [0, 1, 2], [0, 1, 2, 0, 1])
        """
        alphabet = tuple(alphabet)
        index: dict[T, int] = {initial: 0}
        infos: list[T] = [initial]
        transitions: dict[tuple[int, Symbol], int] = {}
        queue = deque([initial])
        while queue:
            info = queue.popleft()
            src = index[info]
            for y in alphabet:
                nxt = step(info, y)
                if nxt is None:
                    continue
                dst = index.get(nxt)
                if dst is None:
                    if max_states is not None and len(infos) >= max_states:
                        raise InvalidFilterError(
                            "explore", f"more than {max_states} reachable information states"
                        )
                    dst = index[nxt] = len(infos)
                    infos.append(nxt)
                    queue.append(nxt)
                transitions[(src, y)] = dst
        f = cls(
            initial=0,
            alphabet=alphabet,
            transitions=transitions,
            outputs=tuple(output(i) for i in infos),
            state_labels=tuple(label(i) for i in infos) if label is not None else None,
        )
        return f, infos

    # -- serialisation --------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary; see :meth:`to_json`.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 0},
        ...                    outputs=(frozenset({True}),))
        >>> f.to_dict()["outputs"]
        [{'frozenset': [True]}]
        """
        return filter_to_dict(self)

    def to_json(self, *, indent: int | None = None) -> str:
        """Serialise to JSON text.

        Outputs may be ``None``, booleans, integers, finite floats, strings, and tuples and
        frozensets of those (nested); tuples and frozensets are written as ``{"tuple": [...]}`` and
        ``{"frozenset": [...]}`` (elements in a canonical order), :data:`IMPOSSIBLE` as
        ``{"impossible": true}``. Transitions are ``[state, symbol, target]`` triples.

        Raises
        ------
        InvalidFilterError
            If an output has a type JSON cannot carry.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a",), transitions={(0, "a"): 0},
        ...                    outputs=(frozenset({1, 2}),))
        >>> QuestionFilter.from_json(f.to_json()) == f
        True
        """
        return json.dumps(filter_to_dict(self), indent=indent, allow_nan=False)

    @classmethod
    def from_json(cls, doc: str | bytes | Mapping[str, Any]) -> QuestionFilter:
        """Read a filter written by :meth:`to_json` (text or the parsed dictionary).

        Raises
        ------
        InvalidFilterError
            On malformed JSON or any violation of the model.

        Examples
        --------
        >>> QuestionFilter.from_json('{"initial": 0, "alphabet": [], "transitions": [],'
        ...                          ' "outputs": [1]}').outputs
        (1,)
        """
        return cls(**filter_fields_from_json(doc))

    def to_dot(self, *, name: str = "question_filter") -> str:
        """Graphviz ``dot`` text: one node per state (label and output), parallel edges merged.

        Examples
        --------
        >>> f = QuestionFilter(initial=0, alphabet=("a", "b"),
        ...                    transitions={(0, "a"): 0, (0, "b"): 0}, outputs=(frozenset({1}),))
        >>> print(f.to_dot())
        digraph "question_filter" {
          rankdir=LR;
          node [shape=circle];
          "__start" [shape=point, label=""];
          "__start" -> "0";
          "0" [label="0\\n{1}"];
          "0" -> "0" [label="a, b"];
        }
        """
        return filter_to_dot(self, name)


def _rebuild(
    initial: int,
    alphabet: tuple[Symbol, ...],
    transitions: dict[tuple[int, Symbol], int],
    outputs: tuple[Hashable, ...],
    state_labels: tuple[str, ...] | None,
) -> QuestionFilter:
    return QuestionFilter(
        initial=initial,
        alphabet=alphabet,
        transitions=transitions,
        outputs=outputs,
        state_labels=state_labels,
    )
