"""Finite sets of reduced free-group words as a hash-consed DAG (the engine of
:class:`~beamfilter.topology.homotopy_set.HomotopySet`).

Letters are small ints: ``2j`` is generator ``j`` and ``2j + 1`` its inverse, so ``x ^ 1`` is the
inverse and the natural order of ints is the shortlex letter order (``g_1 < g_1^-1 < g_2 < …``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = ["EMPTY", "EPS", "WordDag"]

EMPTY = 0  # the empty set of words
EPS = 1  # the set holding only the empty word


class WordDag:
    """Nodes are finite sets of reduced words; equal sets are the same node (hash-consing).

    A node is ``(final, kids)``: whether the empty word is in the set, and ``(letter, child)``
    pairs sorted by letter. Children are always created before their parents, so node ids
    increase from the leaves up: ascending id order is a topological order.
    """

    __slots__ = ("_depth", "_table", "_union", "final", "kids")

    def __init__(self) -> None:
        self.final: list[bool] = [False, True]
        self.kids: list[tuple[tuple[int, int], ...]] = [(), ()]
        self._table: dict[tuple[bool, tuple[tuple[int, int], ...]], int] = {
            (False, ()): EMPTY, (True, ()): EPS}
        self._union: dict[int, int] = {}
        self._depth: list[int] = [0, 0]

    def __len__(self) -> int:
        return len(self.final)

    def node(self, final: bool, kids: tuple[tuple[int, int], ...]) -> int:
        key = (final, kids)
        n = self._table.get(key)
        if n is None:
            n = len(self.final)
            self.final.append(final)
            self.kids.append(kids)
            self._table[key] = n
        return n

    def child(self, n: int, letter: int) -> int:
        for x, c in self.kids[n]:
            if x == letter:
                return c
        return EMPTY

    def word(self, letters: Sequence[int]) -> int:
        """The node of the singleton ``{letters}`` (``letters`` must be reduced)."""
        n = EPS
        for x in reversed(letters):
            n = self.node(False, ((x, n),))
        return n

    def prepend(self, x: int, n: int) -> int:
        """``red(x · L(n))`` for a set ``L(n)`` of reduced words; ``O(alphabet)``."""
        if n == EMPTY:
            return EMPTY
        xi = x ^ 1
        kids = self.kids[n]
        cancel = EMPTY
        rest: list[tuple[int, int]] = []
        for pair in kids:
            if pair[0] == xi:
                cancel = pair[1]
            else:
                rest.append(pair)
        keep = n if cancel == EMPTY else self.node(self.final[n], tuple(rest))
        if keep == EMPTY:
            return cancel
        # ``cancel`` holds words r with x^-1 r reduced, so none starts with x: no merge needed.
        merged = sorted((*self.kids[cancel], (x, keep)))
        return self.node(self.final[cancel], tuple(merged))

    def prepend_word(self, letters: Sequence[int], n: int) -> int:
        for x in reversed(letters):
            n = self.prepend(x, n)
        return n

    def union(self, a: int, b: int) -> int:
        """The node of ``L(a) ∪ L(b)``: a memoised product-style merge.

        Iterative (an explicit stack of pairs still to merge) so that words of any length merge
        without deep recursion: a pair is built once the unions of all its common children are.
        """
        memo = self._union
        kids, final = self.kids, self.final

        def done(a: int, b: int) -> int | None:
            """The union if it needs no work (equal, empty or memoised), else ``None``."""
            if a == b or b == EMPTY:
                return a
            if a == EMPTY:
                return b
            return memo.get((a << 32) | b if a < b else (b << 32) | a)

        first = done(a, b)
        if first is not None:
            return first
        stack = [(a, b)]
        while stack:
            x, y = stack[-1]
            if done(x, y) is not None:  # merged meanwhile, under another parent
                stack.pop()
                continue
            merged = dict(kids[x])
            todo = [(old, c) for letter, c in kids[y]
                    if (old := merged.get(letter)) is not None and done(old, c) is None]
            if todo:
                stack.extend(reversed(todo))  # the first child on top: merged first
                continue
            for letter, c in kids[y]:
                old = merged.get(letter)
                merged[letter] = c if old is None else done(old, c)  # type: ignore[assignment]
            r = self.node(final[x] or final[y], tuple(sorted(merged.items())))
            memo[(x << 32) | y if x < y else (y << 32) | x] = r
            stack.pop()
        result = done(a, b)
        assert result is not None
        return result

    def depth(self, n: int) -> int:
        """Length of the longest word of ``L(n)`` (memoised; ids are topologically ordered)."""
        d = self._depth
        if n < len(d):
            return d[n]
        kids = self.kids
        for m in range(len(d), n + 1):
            d.append(1 + max((d[c] for _, c in kids[m]), default=-1))
        return d[n]

    def reachable(self, root: int) -> list[int]:
        """Nodes reachable from ``root``, in ascending (topological, leaves first) order."""
        seen = {root}
        todo = [root]
        while todo:
            n = todo.pop()
            for _, c in self.kids[n]:
                if c not in seen:
                    seen.add(c)
                    todo.append(c)
        return sorted(seen)

    def contains(self, n: int, letters: Iterable[int]) -> bool:
        for x in letters:
            n = self.child(n, x)
            if n == EMPTY:
                return False
        return self.final[n]
