"""Mutation schedules' rank ranges (thesis §5.1.2-5.1.5); the passes run in `evolution.core`.

After the child of a replacement is made and scored, the whole population is ranked by adjusted
fitness f' (eq. 10), best first, ties going to the lower slot index. Ranks count from 1:

- the range [a, b] from the top is ranks floor(a·|P|)+1 .. floor(b·|P|) (with |P| = 50, [0.1, 0.3]
  is ranks 6-15), so neighbouring ranges tile the population with no gap or overlap;
- the worst x is the last floor(x·|P|) ranks (never more than x of the population).

Each fraction is read as the decimal the config holds (0.29 of 100 is 29, not float's 28.99…).
With `protect_young`, agents younger than the minimum lifetime m still hold their ranks but are
skipped, so a range shrinks rather than reaching past its bounds (the faithful reading of SPEC §5
and thesis §6.2.2). The ranking is taken once per replacement, before any schedule mutation;
the exploitative pass runs before the explorative one, each in rank order, and a mutated agent
keeps its age and species (the loop's periodic re-speciation moves it if it strayed).

Kinds: `explore` (worst x with the table 2/7 parameters), `exploit` (range with table 3's),
`combined` (both), `eda` (the range mutated by the EDA mutator, its model built from the top
floor(model_fraction·|P|) agents, at least one, young agents included).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray


def rank_cut(fraction: float, size: int) -> int:
    """floor(fraction·|P|), exact for the decimal written in the config."""
    return math.floor(Fraction(str(fraction)) * size)


def rank_order(adjusted: NDArray[np.float64]) -> NDArray[np.int64]:
    """Slots from the best to the worst adjusted fitness f' (eq. 10); ties to the lower slot."""
    slots = np.arange(len(adjusted))
    return np.lexsort((slots, -np.asarray(adjusted, dtype=np.float64)))


def range_positions(size: int, start: float, stop: float) -> range:
    """0-based positions of [a, b] from the top: ranks floor(a·|P|)+1 .. floor(b·|P|) from 1."""
    return range(rank_cut(start, size), rank_cut(stop, size))


def worst_positions(size: int, fraction: float) -> range:
    """0-based rank positions of the worst floor(x·|P|) agents."""
    return range(size - rank_cut(fraction, size), size)
