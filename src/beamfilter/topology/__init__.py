"""Topology of loop paths: free groups, winding numbers and the Magnus expansion (SPEC §8–9).

Examples
--------
>>> from beamfilter.topology import FreeWord, order2_invariants
>>> order2_invariants(FreeWord.parse("o1 o2 o1^-1 o2^-1"), ["o1", "o2"])
{('o1', 'o2'): 1}
"""

from beamfilter.topology.freegroup import FreeWord, Letter, abelianize, substitute
from beamfilter.topology.magnus import magnus_coefficients, order2_invariants, winding_numbers

__all__ = [
    "FreeWord",
    "Letter",
    "abelianize",
    "magnus_coefficients",
    "order2_invariants",
    "substitute",
    "winding_numbers",
]
