"""Convergence times as censored data, and percentile-bootstrap intervals of medians.

A run that did not converge within its time limit has a convergence time of *at least* its
end time (right-censored). The studies never drop such a run: it enters a median at its
end time, so the median is exact while fewer than half the runs are censored and a lower
bound otherwise (its interval then reaches the limit, which the tables show).

The interval of a median is the percentile bootstrap (Efron & Tibshirani 1993, *An
Introduction to the Bootstrap*, ch. 13): resample the n runs with replacement B times, take
each resample's median, and report the (1 - level)/2 and (1 + level)/2 quantiles of those
B medians.
"""

from __future__ import annotations

import math

import numpy as np

BOOTSTRAP = 2000


def censored_times(table, time_col: str = "t_converged_s", end_col: str = "t_end_s"
                   ) -> np.ndarray:
    """Convergence times with each non-converged run at its end time (a lower bound)."""
    return np.where(table["converged"].astype(bool), table[time_col],
                    table[end_col]).astype(float)


def bootstrap_median_ci(x, rng: np.random.Generator, n: int = BOOTSTRAP,
                        level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the median of ``x`` (NaN, NaN when empty)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan
    meds = np.median(x[rng.integers(0, len(x), (n, len(x)))], axis=1)
    a = (1 - level) / 2
    return float(np.quantile(meds, a)), float(np.quantile(meds, 1 - a))
