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
   in the corner so is the slope of the spread against the noise level. The spread is
   the standard deviation over runs, averaged over the cells of the all-error tables
   (VII-X: where the thesis analyses it, "the standard deviation does indeed increase as
   the sensor noise goes up") with position error up to the 1 m step, because beyond it
   the position error's own scatter (standard deviations of 40 updates at 2 m) swamps the
   noise's. A slope over all four levels, rather than a strict order of neighbours,
   because neighbouring levels differ by less than the sampling error of 20 runs (the
   thesis's own Table XI has 23, 23). The surround's spread is one of the other
   statements below: in our model it stays flat.

A check whose cells are missing, not a number, or hold unconverged runs (their means are
over the converged runs only, so biased) *fails*, saying so; it never passes vacuously.

``other_statements`` checks the thesis's further claims about the combined-error tables
the same way. They are not among issue 2's required findings, and several fail in our
numbers (docs/interpretation.md, "Where our numbers and the thesis's still differ").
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


class _Cells:
    """Cell means of one results table, with the gaps a check must not pass over."""

    def __init__(self, frame: pd.DataFrame):
        self.frame = frame
        self.means = _means(frame)
        key = ["config", *_AXES]
        self.unconverged = (frame.groupby(key)["unconverged"].sum()
                            if "unconverged" in frame else None)
        self.problems: list[str] = []

    def get(self, cfg: str, noise=0.0, position=0.0, heading=0.0) -> float:
        k = (cfg, float(noise), float(position), float(heading))
        value = self.means.get(k, np.nan)
        label = f"{cfg} {noise:g} % / {position:g} m / {heading:g} deg"
        if not np.isfinite(value):
            self.problems.append(f"no mean for {label}")
        elif self.unconverged is not None and self.unconverged.get(k, 0) > 0:
            self.problems.append(f"{int(self.unconverged[k])} unconverged runs in {label}")
        return float(value)

    def finding(self, name: str, holds: bool, detail: str) -> Finding:
        problems, self.problems = self.problems, []
        if problems:
            return Finding(name, False, detail + "; not decidable: " + "; ".join(problems))
        return Finding(name, bool(holds), detail)


POSITIONS = (0.2, 0.6, 1.0, 1.5, 2.0)
NOISES = (1.0, 3.0, 5.0, 10.0)
HEADINGS = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
CONFIGS = ("corner", "surround")


def check(frame: pd.DataFrame) -> list[Finding]:
    """The five findings on ``frame`` (one row per cell: config, levels, mean, std,
    unconverged), always five, in the order of the module's docstring."""
    c = _Cells(frame)
    out = []
    corner = c.means.loc["corner"] if "corner" in c.means.index.get_level_values(0) else None
    surround = (c.means.loc["surround"] if "surround" in c.means.index.get_level_values(0)
                else None)
    if corner is None or surround is None:
        c.problems.append("needs both configurations")
        shared, faster = [], 0
    else:
        shared = corner.index.intersection(surround.index)
        faster = int((surround.loc[shared] < corner.loc[shared]).sum())
        for k in shared:
            c.get("corner", *k), c.get("surround", *k)
        if not len(shared):
            c.problems.append("no cells shared by the two configurations")
    out.append(c.finding("surround converges in fewer updates than corner in every "
                         "matching cell", faster == len(shared),
                         f"{faster} of {len(shared)} cells"))
    worst, knee = [], []
    for cfg in CONFIGS:
        p2, n10, h30 = c.get(cfg, position=2.0), c.get(cfg, noise=10.0), c.get(cfg, heading=30.0)
        worst.append((p2 > n10 and p2 > h30,
                      f"{cfg}: 2 m {p2:.1f} vs 10 % {n10:.1f}, 30 deg {h30:.1f}"))
    out.append(c.finding("position error is the most disruptive single error",
                         all(ok for ok, _ in worst), "; ".join(d for _, d in worst)))
    for cfg in CONFIGS:
        pos = [c.get(cfg, position=e) for e in POSITIONS]
        below, above = (pos[2] - pos[0]) / 0.8, pos[4] - pos[2]
        ratio = above / below if below > 0 else np.nan
        if not below > 0:
            c.problems.append(f"{cfg}: no cost below 1 m to compare with")
        knee.append((ratio >= KNEE_RATIO,
                     f"{cfg}: {below:.1f} updates/m below 1 m, {above:.1f} above "
                     f"({ratio:.1f}x; means " + " / ".join(f"{v:.1f}" for v in pos) + ")"))
    out.append(c.finding(f"position error's effect grows sharply beyond the 1 m step "
                         f"(>= {KNEE_RATIO:g}x the cost per metre)",
                         all(ok for ok, _ in knee), "; ".join(d for _, d in knee)))
    head = np.array([c.get("surround", heading=h) for h in HEADINGS])
    span = (np.max(head) - np.min(head)) / np.min(head)
    out.append(c.finding("heading error barely matters in the surround start",
                         span <= HEADING_SPAN,
                         f"surround 5-30 deg: {np.min(head):.1f}-{np.max(head):.1f} updates "
                         f"({100 * span:.0f} % span, limit {100 * HEADING_SPAN:.0f} %)"))
    details, noisy = [], True
    for cfg in CONFIGS:
        means = [c.get(cfg, noise=n) for n in NOISES]
        slope = _slope(NOISES, means)
        noisy &= slope > 0
        details.append(f"{cfg} means " + " / ".join(f"{v:.1f}" for v in means)
                       + f" (slope {slope:+.2f}/%)")
    spread = _spread(c, "corner")
    details.append("corner spread " + " / ".join(f"{v:.1f}" for v in spread)
                   + f" (slope {_slope(NOISES, spread):+.2f}/%)")
    out.append(c.finding("more sensor noise means more updates and a wider spread",
                         noisy and _slope(NOISES, spread) > 0, "; ".join(details)))
    return out


def _spread(c: _Cells, cfg: str) -> list[float]:
    """Mean standard deviation of the all-error cells up to 1 m, per noise level."""
    f = c.frame
    out = []
    for n in NOISES:
        part = f[(f.config == cfg) & (f.noise_pct == n) & (f.position_m > 0)
                 & (f.position_m <= 1.0) & (f.heading_deg > 0)]
        for r in part.itertuples():
            c.get(cfg, r.noise_pct, r.position_m, r.heading_deg)
        if not len(part) or not np.isfinite(part["std"]).all():
            c.problems.append(f"no all-error standard deviations for {cfg} at {n:g} %")
        out.append(float(part["std"].mean()) if len(part) else float("nan"))
    return out


def other_statements(frame: pd.DataFrame) -> list[Finding]:
    """The thesis's further claims about its combined-error tables, checked likewise."""
    c = _Cells(frame)
    out = []
    for cfg, tables in (("corner", "IV-VI"), ("surround", "XIV-XVI")):
        noise_pos = max(c.get(cfg, noise=n, position=2.0) for n in NOISES)
        head_pos = max(c.get(cfg, position=2.0, heading=h) for h in (10.0, 20.0, 30.0))
        noise_head = max(c.get(cfg, noise=n, heading=h) for n in NOISES
                         for h in (10.0, 20.0, 30.0))
        out.append(c.finding(
            f"{cfg}: sensor noise with position error is the most dramatic combination "
            f"(Tables {tables})", noise_pos > max(head_pos, noise_head),
            f"worst cells: noise + position {noise_pos:.1f}, heading + position "
            f"{head_pos:.1f}, noise + heading {noise_head:.1f}"))
    for cfg, tables in (("corner", "VII-X"), ("surround", "XVII-XX")):
        rows = []
        for n in NOISES:
            for h in (10.0, 20.0, 30.0):
                m = [c.get(cfg, n, e, h) for e in POSITIONS]
                rows.append((max(m) - min(m)) / min(m))
        out.append(c.finding(
            f"{cfg}: with all three errors, position error makes little difference "
            f"(Tables {tables}: 'no correlation')", max(rows) <= HEADING_SPAN,
            f"largest span over the position levels of one row: {100 * max(rows):.0f} % "
            f"(limit {100 * HEADING_SPAN:.0f} %)"))
    spread = _spread(c, "surround")
    out.append(c.finding("surround: the variation about the mean increases with the noise",
                         _slope(NOISES, spread) > 0,
                         "spread " + " / ".join(f"{v:.1f}" for v in spread)
                         + f" (slope {_slope(NOISES, spread):+.3f}/%)"))
    allerr = [c.get("surround", n, e, h) for n in NOISES for e in POSITIONS
              for h in (10.0, 20.0, 30.0)]
    out.append(c.finding("surround: with all three errors the mean stays below 25 updates",
                         max(allerr) < 25, f"largest mean {max(allerr):.1f}"))
    return out


def markdown(findings: list[Finding], others: list[Finding] | None = None) -> list[str]:
    held = sum(f.holds for f in findings)
    lines = [f"## The thesis's findings, on our numbers: {held} of {len(findings)} hold", "",
             "(Each finding as a check: `missionsim/experiments/findings.py`.)", ""]
    lines += [f"- **{'holds' if f.holds else 'FAILS'}**: {f.name}. {f.detail}." for f in findings]
    if others:
        lines += ["", "Other statements of the thesis about its combined-error tables (not "
                  "among the required findings; docs/interpretation.md):", ""]
        lines += [f"- {'holds' if f.holds else 'does not hold'}: {f.name}. {f.detail}."
                  for f in others]
    return lines + [""]
