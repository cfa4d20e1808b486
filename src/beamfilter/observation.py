"""Observations: what one beam crossing reports (docs/filters.md).

An :class:`Observation` is a beam label and, for directed beams, whether the crossing went the
negative way (the paper's overbar, written ``a'``). A sensor word is a tuple of observations.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Observation", "Word"]


@dataclass(frozen=True, order=True, slots=True)
class Observation:
    """One crossing as reported by a beam.

    Examples
    --------
    >>> Observation("a"), Observation("a", negative=True)
    (Observation('a'), Observation("a'"))
    >>> str(Observation("b", negative=True))
    "b'"
    >>> Observation("a").inverse()
    Observation("a'")
    """

    label: str
    negative: bool = False

    def __str__(self) -> str:
        return f"{self.label}'" if self.negative else self.label

    def __repr__(self) -> str:
        return f"Observation({str(self)!r})"

    def inverse(self) -> Observation:
        """The observation of crossing the same directed beam the other way."""
        return Observation(self.label, not self.negative)


Word = tuple[Observation, ...]
