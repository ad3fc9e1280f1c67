"""The statistics of a sweep: success rates, medians with intervals, rank tests, fitness curves.

Pure functions over arrays; the report (report.py) reads the results file and calls these.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats as sps

BOOTSTRAP_RESAMPLES = 2000


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927): centre and half-width

    (p̂ + z²/2n) / (1 + z²/n)  ±  z·sqrt(p̂(1−p̂)/n + z²/4n²) / (1 + z²/n).
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got {successes}/{trials}")
    z = float(sps.norm.ppf(0.5 + confidence / 2))
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def holm_adjust(pvalues: Sequence[float]) -> list[float]:
    """Holm–Bonferroni step-down adjusted p-values (Holm 1979), in the input's order.

    Sorted ascending p₍₁₎ ≤ … ≤ p₍ₘ₎: adj₍ᵢ₎ = max over j ≤ i of min(1, (m − j + 1)·p₍ⱼ₎).
    """
    m = len(pvalues)
    adjusted = [0.0] * m
    running = 0.0
    for rank, index in enumerate(sorted(range(m), key=lambda i: pvalues[i])):
        running = max(running, min(1.0, (m - rank) * pvalues[index]))
        adjusted[index] = running
    return adjusted


def reproductions_to_solve(
    solved: Sequence[bool], reproductions: Sequence[int], budget: int
) -> NDArray[np.int64]:
    """Reproductions each run took to reach its stop fitness; an unsolved run counts at `budget`."""
    return np.where(np.asarray(solved, dtype=bool), np.asarray(reproductions), budget).astype(
        np.int64
    )


def bootstrap_median_ci(
    values: ArrayLike,
    seed: int,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the median, from a Generator seeded with `seed`.

    The percentile method, not BCa: reproductions-to-solve often pile up at the budget, where
    BCa's acceleration is undefined. Fewer than two values give (nan, nan).
    """
    data = np.asarray(values, dtype=np.float64)
    if data.size < 2:
        return math.nan, math.nan
    if np.all(data == data[0]):
        return float(data[0]), float(data[0])
    result = sps.bootstrap(
        (data,),
        np.median,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def mann_whitney(sample: ArrayLike, baseline: ArrayLike) -> tuple[float, float]:
    """Two-sided Mann–Whitney U test: (U of `sample`, p-value)."""
    result = sps.mannwhitneyu(sample, baseline, alternative="two-sided")
    return float(result.statistic), float(result.pvalue)


def carried_forward(metrics: Sequence[dict[str, Any]], grid: NDArray[Any], field: str) -> NDArray:
    """`field` of a run's metrics rows at each grid reproduction: the last row at or before it.

    A run that stopped early (solved) keeps its last value up to the end of the grid.
    """
    if not metrics:
        return np.full(len(grid), np.nan)
    at = np.asarray([row["reproduction"] for row in metrics])
    values = np.asarray([row[field] for row in metrics], dtype=np.float64)
    index = np.searchsorted(at, grid, side="right") - 1  # last of equal reproductions wins
    return np.where(index >= 0, values[np.clip(index, 0, None)], np.nan)


def quartile_band(curves: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """Per-column 25th percentile, median and 75th percentile of runs × grid curves."""
    q25, median, q75 = np.nanpercentile(curves, [25, 50, 75], axis=0)
    return q25, median, q75
