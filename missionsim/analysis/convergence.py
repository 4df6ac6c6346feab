"""Convergence as a rate: the fraction of runs that converged, with its Wilson interval.

Every time reported beside it is over the runs that converged; runs that did not are
counted in the rate, never dropped. Paired comparisons (the same seeds and run indices
under two rules) take the runs that converged under both.

The Wilson score interval for k successes in n trials at normal quantile z (Wilson 1927,
"Probable inference, the law of succession, and statistical inference", JASA 22:209):

    centre = (k + z^2/2) / (n + z^2),
    half   = z / (n + z^2) * sqrt(k (n - k) / n + z^2 / 4),

which stays inside [0, 1] and is not degenerate at k = 0 or k = n (where the plain
normal interval collapses to a point): 100 / 100 gives 0.963-1.000 at 95 %.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of k successes in n trials (NaN when n = 0)."""
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"k = {k} successes in n = {n} trials")
    z2 = z * z
    centre = (k + z2 / 2.0) / (n + z2)
    half = z / (n + z2) * math.sqrt(k * (n - k) / n + z2 / 4.0)
    return max(0.0, centre - half), min(1.0, centre + half)


def rate_row(converged: Sequence[bool], times_s: Sequence[float]) -> dict:
    """n, converged, rate, its 95 % Wilson interval, and the median / quartiles of the
    convergence times of the runs that converged."""
    ok = np.asarray(converged, bool)
    t = np.asarray(times_s, float)[ok]
    n, k = int(ok.size), int(ok.sum())
    lo, hi = wilson(k, n)
    q = np.percentile(t, [25, 50, 75]) if k else [math.nan] * 3
    return {"runs": n, "converged": k, "rate": k / n if n else math.nan, "rate_lo": lo,
            "rate_hi": hi, "t_median_s": float(q[1]), "t_q1_s": float(q[0]),
            "t_q3_s": float(q[2])}


def rate_table(results: pd.DataFrame, by: Sequence[str] = ()) -> pd.DataFrame:
    """One :func:`rate_row` per group of a sweep's result table (columns ``converged``,
    ``t_converged_s``; ``by``: the grid columns to group by)."""
    if not by:
        return pd.DataFrame([rate_row(results.converged, results.t_converged_s)])
    rows = []
    for key, g in results.groupby(list(by), sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        rows.append({**dict(zip(by, key, strict=True)),
                     **rate_row(g.converged, g.t_converged_s)})
    return pd.DataFrame(rows)


def paired_medians(before: pd.DataFrame, after: pd.DataFrame, on: str = "run") -> dict:
    """Median convergence times before and after over the runs (matched ``on``) that
    converged in both; with the count of such pairs."""
    a = before.loc[before.converged, [on, "t_converged_s"]]
    b = after.loc[after.converged, [on, "t_converged_s"]]
    both = a.merge(b, on=on, suffixes=("_before", "_after"))
    if both.empty:
        return {"pairs": 0, "t_median_before_s": math.nan, "t_median_after_s": math.nan}
    return {"pairs": len(both),
            "t_median_before_s": float(both.t_converged_s_before.median()),
            "t_median_after_s": float(both.t_converged_s_after.median())}


#: the time a sweep's runs converge in: seconds (mission), else update rounds (point mass)
TIME_COLUMNS = ("t_converged_s", "updates")


def sweep_summary(frame: pd.DataFrame, axes: Sequence[str]) -> pd.DataFrame:
    """One row per grid point of a sweep's result table: its axes' values, the runs, the
    converged count and fraction with its 95 % Wilson interval, and the median and
    quartiles of the convergence time over the runs that converged (``t_converged_s_median``,
    ``_q1``, ``_q3`` for missions, in s; ``updates_median``, ... for the point-mass model,
    in update rounds). Runs that did not converge are counted in ``runs``, never dropped.
    Empty without a ``converged`` column."""
    time_col = next((c for c in TIME_COLUMNS if c in frame), None)
    if "converged" not in frame or time_col is None or frame.empty:
        return pd.DataFrame()
    axes = [a for a in axes if a in frame]
    rows = []
    for key, g in frame.groupby(["point", *axes], sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        r = rate_row(g.converged.astype(bool), pd.to_numeric(g[time_col], errors="coerce"))
        times = {f"{time_col}_median": r.pop("t_median_s"), f"{time_col}_q1": r.pop("t_q1_s"),
                 f"{time_col}_q3": r.pop("t_q3_s")}
        rows.append({**dict(zip(["point", *axes], key, strict=True)), **r, **times})
    return pd.DataFrame(rows)


def sweep_lines(frame: pd.DataFrame, axes: Sequence[str]) -> list[str]:
    """One line per grid point of a sweep's result table: its axes' values, the converged
    fraction with its 95 % Wilson interval, and the median (quartiles) convergence time of
    the converged runs (the headline of every sweep)."""
    table = sweep_summary(frame, axes)
    if table.empty:
        return []
    axes = [a for a in axes if a in frame]
    col = next(c for c in TIME_COLUMNS if f"{c}_median" in table)
    unit = " s" if col == "t_converged_s" else " updates"
    out = []
    for _, r in table.iterrows():
        where = ", ".join(f"{a}={_show(r[a])}" for a in axes) or "the scenario"
        t = (f"median {r[col + '_median']:g}{unit} (IQR {r[col + '_q1']:g}-"
             f"{r[col + '_q3']:g})" if r.converged else "no run converged")
        out.append(f"  point {int(r.point)} ({where}): converged {format_rate(r)}, {t} "
                   "(converged runs)")
    return out


def _show(value) -> str:
    """A grid value as it was given (a float NaN from a null cell shows as null)."""
    if isinstance(value, float):
        if math.isnan(value):
            return "null"
        if value.is_integer():
            return str(int(value))
    return str(value)


def format_rate(row: Mapping) -> str:
    """``'98 / 100 (0.930-0.994)'``: converged / runs and the 95 % Wilson interval."""
    return (f"{int(row['converged'])} / {int(row['runs'])} "
            f"({row['rate_lo']:.3f}-{row['rate_hi']:.3f})")
