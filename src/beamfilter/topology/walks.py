"""The layered walk graph ``H`` of one sensor word, with a free-group word on every edge.

A :class:`WalkLayers` is what the general method (:mod:`beamfilter.topology.general`) builds and
what :class:`~beamfilter.topology.homotopy_set.HomotopySet` and the winding programmes of
:mod:`beamfilter.topology.winding` read: the alive states of ``H``, its edges layer by layer, a
free-group word per edge of ``G`` and the words for entering and leaving the walk.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from beamfilter.errors import HomotopySetError
from beamfilter.topology.freegroup import FreeWord

__all__ = ["Step", "WalkLayers", "check_word_generators"]

Step = tuple[int, int, int]
"""One edge of ``H`` between consecutive layers: ``(source region, target region, edge of G)``."""



@dataclass(frozen=True, eq=False, kw_only=True)
class WalkLayers:
    """The layered graph ``H`` of one sensor word, with a free-group word on every edge.

    Only *alive* states are kept: those on some walk from a start region at layer 0 to an end
    region at the last layer. Build it with :meth:`build`, which prunes.

    Attributes
    ----------
    generators
        The generators (obstacle ids) in basis order; they fix the shortlex order.
    edge_words
        ``edge_words[e]`` is the word of edge ``e`` of ``G`` (the crossing word of its sample
        path); only the edges used by ``steps`` matter.
    steps
        ``steps[i]`` lists the edges of ``H`` from layer ``i`` to layer ``i + 1`` as
        ``(u, v, e)``: region ``u`` to region ``v`` along edge ``e`` of ``G``.
    starts
        Start region at layer 0 → word read before the walk (basepoint to sample point).
    ends
        End region at the last layer → word read after the walk (sample point back to the
        basepoint, closing segment included).
    """

    generators: tuple[str, ...]
    edge_words: tuple[FreeWord, ...]
    steps: tuple[tuple[Step, ...], ...]
    starts: Mapping[int, FreeWord]
    ends: Mapping[int, FreeWord]
    layers: tuple[tuple[int, ...], ...] = field(default=())

    @classmethod
    def build(cls, generators: Sequence[str], edge_words: Sequence[FreeWord],
              steps: Sequence[Iterable[Step]], starts: Mapping[int, FreeWord],
              ends: Mapping[int, FreeWord]) -> WalkLayers:
        """Prune ``steps`` to the states alive in both passes and freeze the result.

        Parameters
        ----------
        generators
            Generators in basis order.
        edge_words
            One word per edge of ``G``.
        steps
            Per observation, the candidate edges ``(u, v, e)``; anything not on a walk from
            ``starts`` to ``ends`` is dropped.
        starts, ends
            Entry and exit words per region (see the class docstring).

        Returns
        -------
        WalkLayers
            Possibly with no walk at all (check :attr:`empty`).

        Examples
        --------
        >>> one = FreeWord.identity()
        >>> w = WalkLayers.build(("o",), (one,) * 3, [[(0, 1, 0), (2, 1, 2)], [(1, 0, 1)]],
        ...                      {0: one}, {0: one})
        >>> w.layers, w.steps
        (((0,), (1,), (0,)), (((0, 1, 0),), ((1, 0, 1),)))
        """
        gens = tuple(generators)
        for name, word in itertools.chain(starts.items(), ends.items()):
            check_word_generators(word, gens, f"the entry/exit word of region {name}")
        raw: list[tuple[Step, ...]] = [
            tuple(dict.fromkeys((int(u), int(v), int(e)) for u, v, e in layer))
            for layer in steps]
        k = len(raw)
        forward: list[set[int]] = [set(starts)]
        for i in range(k):
            forward.append({v for u, v, _ in raw[i] if u in forward[i]})
        backward: list[set[int]] = [set() for _ in range(k + 1)]
        backward[k] = set(ends) & forward[k]
        for i in range(k - 1, -1, -1):
            backward[i] = {u for u, v, _ in raw[i] if v in backward[i + 1] and u in forward[i]}
        kept = tuple(tuple(s for s in raw[i] if s[0] in backward[i] and s[1] in backward[i + 1])
                     for i in range(k))
        used = {e for layer in kept for _, _, e in layer}
        for e in used:
            check_word_generators(edge_words[e], gens, f"the word of edge {e}")
        layers = tuple(tuple(sorted(b)) for b in backward)
        return cls(generators=gens, edge_words=tuple(edge_words), steps=kept,
                   starts={r: w for r, w in starts.items() if r in backward[0]},
                   ends={r: w for r, w in ends.items() if r in backward[k]}, layers=layers)

    @property
    def length(self) -> int:
        """Number of observations (steps)."""
        return len(self.steps)

    @property
    def empty(self) -> bool:
        """True when no walk goes from a start region to an end region."""
        return not self.layers or not self.layers[0]

    def walk_count(self) -> int:
        """The exact number of walks of ``H`` (parallel edges counted separately).

        Examples
        --------
        >>> one = FreeWord.identity()
        >>> WalkLayers.build(("o",), (one,) * 2, [[(0, 0, 0), (0, 0, 1)]] * 10,
        ...                  {0: one}, {0: one}).walk_count()
        1024
        """
        if self.empty:
            return 0
        ways = {r: 1 for r in self.ends}
        for layer in reversed(self.steps):
            nxt: dict[int, int] = {}
            for u, v, _ in layer:
                nxt[u] = nxt.get(u, 0) + ways.get(v, 0)
            ways = nxt
        return sum(ways.get(r, 0) for r in self.starts)

    def visited_regions(self) -> frozenset[int]:
        """Every region some walk of ``H`` passes through."""
        return frozenset(r for layer in self.layers for r in layer)

    def project(self, keep: Sequence[str]) -> WalkLayers:
        """The same walks with every generator outside ``keep`` deleted from every word.

        Deleting generators is a homomorphism of free groups (it kills their normal closure),
        so the classes of the projected walks are the projections of the classes.

        Examples
        --------
        >>> one, ab = FreeWord.identity(), FreeWord.parse("a b")
        >>> w = WalkLayers.build(("a", "b"), (ab,), [[(0, 0, 0)]], {0: one}, {0: one})
        >>> print(w.project(["b"]).edge_words[0])
        b
        """
        from beamfilter.topology.freegroup import substitute

        keep_t = tuple(g for g in self.generators if g in set(keep))
        mapping = {g: FreeWord.generator(g) for g in keep_t}

        def proj(w: FreeWord) -> FreeWord:
            return substitute(w, mapping)

        return WalkLayers(generators=keep_t, edge_words=tuple(proj(w) for w in self.edge_words),
                          steps=self.steps, starts={r: proj(w) for r, w in self.starts.items()},
                          ends={r: proj(w) for r, w in self.ends.items()}, layers=self.layers)


def check_word_generators(word: FreeWord, gens: tuple[str, ...], what: str) -> None:
    """Refuse ``word`` (described as ``what``) unless it is a FreeWord over ``gens``."""
    if not isinstance(word, FreeWord):
        raise TypeError(f"{what} is not a FreeWord: {word!r}")
    extra = word.generators.difference(gens)
    if extra:
        raise HomotopySetError(f"{what} ({word}) uses generators {sorted(extra)!r} that are "
                               f"not in the basis {list(gens)!r}")
