"""The thesis's qualitative findings about Tables I-XX, as checks on a results table.

II.C draws five conclusions from its tables; issue 2 asks that each hold in our numbers.
Each is made a definite test here, so that the report and the test suite say the same
thing (docs/interpretation.md, "The thesis's findings as checks"):

1. *Surround is faster:* the surround mean is below the corner mean in every cell the
   two configurations share (the same noise, position and heading levels).
2. *Position error is the most disruptive single error:* in each configuration the
   position-only cell at the largest error (2 m) costs more updates than the noise-only
   cell at the largest noise (10 %) and the heading-only cell at the largest heading
   error (30 deg).
3. *Its effect grows sharply beyond the 1 m step:* in each configuration the cost per
   metre of position error from 1 to 2 m, ``(m(2) - m(1)) / 1``, is at least
   ``KNEE_RATIO`` times the cost per metre from 0.2 to 1 m, ``(m(1) - m(0.2)) / 0.8``.
   (The thesis's own tables give 6.5x for the corner and 6.7x for the surround.)
4. *Heading error barely matters in the surround start:* the heading-only surround cells
   span at most ``HEADING_SPAN`` of their smallest mean (the thesis: 16-18, 12.5 %).
5. *More sensor noise means more updates and a wider spread:* in each configuration the
   least-squares slope of the noise-only means against the noise level is positive, and
   so is the slope of the spread against the noise level. The spread is the standard
   deviation over runs, averaged over the cells of the all-error tables (VII-X, XVII-XX:
   the tables where the thesis gives standard deviations, "to demonstrate how noise error
   introduces uncertainty"); without those cells, over the noise-only cells. A slope
   over all four levels, rather than a strict order of neighbours, because neighbouring
   levels differ by less than the sampling error of 20 runs (the thesis's own Table XI
   has 23, 23).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

KNEE_RATIO = 2.0
HEADING_SPAN = 0.2

_AXES = ("noise_pct", "position_m", "heading_deg")


@dataclass(frozen=True)
class Finding:
    name: str
    holds: bool
    detail: str


def _means(frame: pd.DataFrame) -> pd.Series:
    m = frame.set_index(["config", *_AXES])["mean"]
    return m.groupby(level=[0, 1, 2, 3]).mean()


def single(frame: pd.DataFrame, config: str, axis: str) -> pd.Series:
    """Means of the cells where ``axis`` is the only error, indexed by its level."""
    f = _means(frame).loc[config]
    lv = f.index.to_frame(index=False)
    others = [a for a in _AXES if a != axis]
    mask = ((lv[others[0]] == 0) & (lv[others[1]] == 0) & (lv[axis] > 0)).to_numpy()
    return f[mask].droplevel(others).sort_index()


def _slope(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(x[ok], y[ok], 1)[0])


def check(frame: pd.DataFrame) -> list[Finding]:
    """The five findings on ``frame`` (one row per cell: config, levels, mean, std)."""
    f = _means(frame)
    configs = [c for c in ("corner", "surround") if c in f.index.get_level_values(0)]
    out = []
    if set(configs) == {"corner", "surround"}:
        corner, surround = f.loc["corner"], f.loc["surround"]
        shared = corner.index.intersection(surround.index)
        faster = int((surround.loc[shared] < corner.loc[shared]).sum())
        out.append(Finding("surround converges in fewer updates than corner in every "
                           "matching cell", faster == len(shared) and len(shared) > 0,
                           f"{faster} of {len(shared)} cells"))
    worst, knee = [], []
    for cfg in configs:
        pos, noise, head = (single(frame, cfg, a)
                            for a in ("position_m", "noise_pct", "heading_deg"))
        p2, n10, h30 = pos.get(2.0, np.nan), noise.get(10.0, np.nan), head.get(30.0, np.nan)
        worst.append((cfg, p2 > n10 and p2 > h30,
                      f"{cfg}: 2 m {p2:.1f} vs 10 % {n10:.1f}, 30 deg {h30:.1f}"))
        below = (pos.get(1.0, np.nan) - pos.get(0.2, np.nan)) / 0.8
        above = pos.get(2.0, np.nan) - pos.get(1.0, np.nan)
        ratio = above / below if below > 0 else (np.inf if above > 0 else np.nan)
        knee.append((cfg, bool(ratio >= KNEE_RATIO),
                     f"{cfg}: {below:.1f} updates/m below 1 m, {above:.1f} above "
                     f"({ratio:.1f}x; means " + " / ".join(f"{v:.1f}" for v in pos) + ")"))
    out.append(Finding("position error is the most disruptive single error",
                       bool(worst) and all(ok for _, ok, _ in worst),
                       "; ".join(d for _, _, d in worst)))
    out.append(Finding(f"position error's effect grows sharply beyond the 1 m step "
                       f"(>= {KNEE_RATIO:g}x the cost per metre)",
                       bool(knee) and all(ok for _, ok, _ in knee),
                       "; ".join(d for _, _, d in knee)))
    if "surround" in configs:
        head = single(frame, "surround", "heading_deg")
        span = (head.max() - head.min()) / head.min() if len(head) else np.nan
        out.append(Finding("heading error barely matters in the surround start",
                           bool(span <= HEADING_SPAN),
                           f"surround 5-30 deg: {head.min():.1f}-{head.max():.1f} updates "
                           f"({100 * span:.0f} % span, limit {100 * HEADING_SPAN:.0f} %)"))
    noisy, details = True, []
    for cfg in configs:
        noise = single(frame, cfg, "noise_pct")
        part = frame[(frame.config == cfg) & (frame.noise_pct > 0)]
        every = part[(part.position_m > 0) & (part.heading_deg > 0)]
        alone = part[(part.position_m == 0) & (part.heading_deg == 0)]
        spread = (every if len(every) else alone).groupby("noise_pct")["std"].mean()
        s_mean, s_std = _slope(noise.index, noise.values), _slope(spread.index, spread.values)
        noisy &= bool(s_mean > 0 and s_std > 0)
        details.append(f"{cfg}: means " + " / ".join(f"{v:.1f}" for v in noise)
                       + f" (slope {s_mean:+.2f}/%), spread "
                       + " / ".join(f"{v:.1f}" for v in spread) + f" (slope {s_std:+.2f}/%)")
    out.append(Finding("more sensor noise means more updates and a wider spread",
                       noisy and bool(configs), "; ".join(details)))
    return out


def markdown(findings: list[Finding]) -> list[str]:
    held = sum(f.holds for f in findings)
    lines = [f"## The thesis's findings, on our numbers: {held} of {len(findings)} hold", "",
             "(Each finding as a check: `missionsim/experiments/findings.py`.)", ""]
    for f in findings:
        lines.append(f"- **{'holds' if f.holds else 'FAILS'}**: {f.name}. {f.detail}.")
    return lines + [""]
