"""The figures and ``report.md`` of ``missionsim reproduce chapter8`` (Figs. 38-46)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from missionsim import io
from missionsim.analysis.convergence import format_rate, paired_medians, rate_row, wilson

#: What the thesis says about each case (VIII.B-C), quoted.
THESIS = {
    "no_error": "\"the robot followed the trajectory traced out by the particle mass\" (VIII.B)",
    "heading_30deg": "\"Even with a heading error of 30 deg, the robot follows his "
                     "trajectory perfectly\" (Fig. 43)",
    "position_0.1m_xy": "\"The robot again followed his trajectory perfectly ... DPIP "
                        "still managed to reach the desired position at each update\" "
                        "(Fig. 44)",
    "noise_10pct": "\"The errors mainly occurred along the z axis ... the paths coincide "
                   "exactly\" (Figs. 45-46)",
    "corner": "\"In every case, the robot followed the trajectory traced out by the "
              "particle mass\"; \"The initial heading angle did not affect the "
              "performance\" (Figs. 39-42)",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def tracks(events: pd.DataFrame, vehicles=None) -> dict[int, pd.DataFrame]:
    """Per vehicle, the true positions of its samples and fixes in time order (5 Hz)."""
    rows = events[events.event.isin(["sample", "fix"])].dropna(subset=["true_x"])
    if vehicles is not None:
        rows = rows[rows.vehicle.isin(list(vehicles))]
    return {int(v): g.sort_values("t") for v, g in rows.groupby("vehicle")}


def _draw(ax, events_dpip, events_straight, axes: str, vehicles):
    i, j = ("true_x", "true_y") if axes == "xy" else ("true_x", "true_z")
    for v, g in tracks(events_straight).items():
        ax.plot(g[i], g[j], color="0.6", lw=2.5, label="particle (straight)" if v == 0 else None)
    for v, g in tracks(events_dpip, vehicles).items():
        ax.plot(g[i], g[j], color="C3", lw=0.9, label="DPIP robot" if v == min(
            vehicles or [0]) else None)
        ax.plot(g[i].iloc[0], g[j].iloc[0], "k.", ms=4)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)" if axes == "xy" else "z (m)")
    ax.grid(alpha=0.3)


def figure_case(events_dpip, events_straight, path: Path, title: str, source_m,
                vehicles=None) -> Path:
    """Top (x-y) and side (x-z) views: DPIP paths over the particle paths."""
    plt = _pyplot()
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax, axes in ((top, "xy"), (side, "xz")):
        _draw(ax, events_dpip, events_straight, axes, vehicles)
        ax.plot(source_m[0], source_m[1] if axes == "xy" else source_m[2], "y*", ms=14,
                mec="k", label="light")
    top.set_aspect("equal")
    top.set_title("top view")
    side.set_title("side view")
    top.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return io.write_png(path, fig)


def figures(res: dict, out: Path) -> list[Path]:
    """One PNG per case (run 0), like Figs. 39-46."""
    written = []
    source = res["source_m"]
    for (case, planner), ev in sorted(res["events"].items()):
        if planner != "dpip":
            continue
        straight = res["events"][(case, "straight")]
        title = f"{case}: DPIP (red) over the straight-line particles (grey), run 0"
        written.append(figure_case(ev, straight, out / f"{case}.png", title, source))
    return written


def _fmt(x, digits=3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _tf_counts(d: pd.DataFrame) -> str:
    if d.tf_1s.isna().all():
        return "-"
    return f"{int(d.tf_1s.sum())}/{int(d.tf_2s.sum())}/{int(d.tf_3s.sum())}"


def _quartiles(values) -> str:
    v = pd.to_numeric(pd.Series(values), errors="coerce").dropna()
    if not len(v):
        return "-"
    q1, q2, q3 = np.percentile(v, [25, 50, 75])
    return f"{q2:.3g} ({q1:.3g}-{q3:.3g})"


def _spread(values) -> str:
    """median / 90th percentile / max over the runs."""
    v = pd.to_numeric(pd.Series(values), errors="coerce").dropna()
    if not len(v):
        return "-"
    return f"{v.median():.2g} / {np.percentile(v, 90):.2g} / {v.max():.2g}"


def summary_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Per case and planner, the distributions over the runs: the convergence rate with
    its 95 % Wilson interval and the time to 1 m (median and quartiles over the runs that
    converged), the thesis's 5 m time, the plan failures (with their rate per plan and
    its interval), the SQP iterations, and the path agreement (each run's largest
    distance: median / 90th percentile / max over the runs; the mean distance averaged
    over the runs)."""
    rows = []
    for (case, planner), g in frame.groupby(["case", "planner"], sort=False):
        conv = g.converged.astype(bool)
        rate = rate_row(conv, g.t_converged_s)
        plans, fails = int(g.plans.sum()), int(g.plan_failures.sum())
        lo, hi = wilson(fails, plans)
        rows.append({
            "case": case, "planner": planner, "converged (95 % CI)": format_rate(rate),
            "t 1 m s median (IQR)": _quartiles(g.t_converged_s[conv]),
            "t 5 m s median (IQR)": _quartiles(g.t_within_5m_s),
            "updates median": float(g.updates.median()), "plans": plans,
            "plan failures": fails,
            "failure rate (95 % CI)": "-" if not plans else
            f"{fails / plans:.3g} ({lo:.3f}-{hi:.3f})",
            "runs with a failure": int((g.plan_failures > 0).sum()),
            "fallbacks": int(g.fallbacks.sum()), "clipped": int(g.clipped_steps.sum()),
            "iter median": float(g.iterations_median.median()),
            "iter max": g.iterations_max.max(),
            "max constraint err": g.constraint_error_max.max(),
            "min u3": g.min_u3_mps.min(), "tf 1/2/3 s": _tf_counts(g),
            "agree max (m) med/p90/max": _spread(g.agreement_max_m),
            "agree mean (m)": g.agreement_mean_m.mean(),
            "agree xy max": g.agreement_xy_max_m.max(), "agree z max": g.agreement_z_max_m.max(),
            "_agree_max": g.agreement_max_m.max(),
        })
    return pd.DataFrame(rows)


def _markdown(table: pd.DataFrame) -> str:
    cols = [c for c in table.columns if not c.startswith("_")]
    table = table[cols]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in table.itertuples(index=False):
        lines.append("| " + " | ".join(_fmt(v) for v in r) + " |")
    return "\n".join(lines)


def _claims(table: pd.DataFrame, frame: pd.DataFrame) -> list[str]:
    out = []
    for r in table[table.planner == "dpip"].to_dict("records"):
        key = "corner" if r["case"].startswith("corner_") else r["case"]
        runs = frame[frame.case == r["case"]]
        paired = paired_medians(runs[runs.planner == "straight"], runs[runs.planner == "dpip"])
        timing = (f"over the {paired['pairs']} runs that converged under both planners the "
                  f"median time to 1 m was {_fmt(paired['t_median_after_s'])} s with DPIP "
                  f"and {_fmt(paired['t_median_before_s'])} s with the straight planner"
                  if paired["pairs"] else "no run converged under both planners")
        out.append(f"- **{r['case']}**: thesis {THESIS.get(key, '')}. Ours: converged "
                   f"{r['converged (95 % CI)']}; {timing}. After each update the DPIP "
                   f"vehicles were at most {_fmt(r['_agree_max'])} m (each run's largest: "
                   f"median / p90 / max {r['agree max (m) med/p90/max']} m; mean "
                   f"{_fmt(r['agree mean (m)'])} m; horizontal {_fmt(r['agree xy max'])}, "
                   f"vertical {_fmt(r['agree z max'])}) from their straight-line twins; "
                   f"{r['plan failures']} of {r['plans']} DPIP plans did not converge "
                   f"(in {r['runs with a failure']} runs; {r['fallbacks']} fallbacks to the "
                   f"straight planner); SQP iterations median {_fmt(r['iter median'])}, max "
                   f"{r['iter max']}.")
    return out


#: Why the paths of a case can differ from the particles' although every plan reaches
#: its target (docs/chapter8.md): keyed by the error the case adds.
WHY = {
    "heading": "dead reckoning believes the planned path while the true one is rotated, so "
               "each sample is filed at a wrong believed position, and which wrong "
               "positions depends on the path's shape (DPIP's curve against turn-then-"
               "straight); the fits then differ and the runs drift apart",
    "position": "the misplaced fixes enter the fit through samples taken along different "
                "paths, so the fitted quadratics differ (mostly in their z curvature)",
    "noise": "noisy readings taken at different points along the two paths give "
             "different fits",
    "none": "without errors the fit of 1/G = r^2 is exact, so the step does not depend on "
            "where along the path the samples were taken",
}


def _against(table: pd.DataFrame) -> list[str]:
    """Where our numbers and the thesis's differ, and why, case by case."""
    out = []
    for r in table[table.planner == "dpip"].to_dict("records"):
        case = r["case"]
        kind = next((k for k in ("heading", "position", "noise") if k in case), "none")
        exact = r["_agree_max"] <= 1e-6
        verdict = ("the paths coincide, as the thesis found" if exact else
                   f"the paths do not coincide exactly (up to {_fmt(r['_agree_max'])} m)")
        why = WHY[kind]
        if kind == "none" and not exact:
            why = ("without errors the fit of 1/G = r^2 is exact in exact arithmetic; what "
                   "is left was not traced here (the likely source: the fit's round-off on "
                   "samples taken along different paths, amplified by its conditioning)")
        fails = (f"; {r['plan failures']} DPIP plans did not converge and were flown by the "
                 "straight fallback (the thesis reports none)" if r["plan failures"] else "")
        out.append(f"- {case}: {verdict}: {why}{fails}.")
    out.append("- Iterations: the thesis reports that every point is reached within 6 SQP "
               "iterations (VII.E); the table gives our median and maximum per case.")
    out.append("- u3: DPIP keeps u3 >= 0.01 m/s (the forward-motion bound) and crawls through "
               "its turns; the straight particle turns on the spot (u3 = 0), which the "
               "thesis's vehicle cannot do.")
    out.append("- The thesis simulated one robot among the particles (Matlab, \"to reduce "
               "computational time\"); here every vehicle flies DPIP, so the team's own "
               "samples come from DPIP paths.")
    return out


def report(res: dict, args, wall_s: float) -> str:
    parts = ["# Chapter VIII: DPIP manoeuvres in the cooperative search", "",
             f"Command: `missionsim reproduce chapter8 --out {args.out} --runs {args.runs}`"
             f" (scenario `{args.scenario}`); {wall_s:.0f} s wall.", "",
             "Each case is run with the DPIP planner (the whole team) and with the "
             "straight-line (particle) planner on the same seed and run index. Convergence "
             "is reported as a rate with its 95 % Wilson interval, times over the runs "
             "that converged. *agree* = distance between where a "
             "DPIP vehicle and its straight-line twin are (true positions) after each "
             "update (docs/chapter8.md). *manoeuvres* counts every vehicle's steps; *plans*, "
             "iterations, constraint error (converged plans) and min u3 are over the plans "
             "of the row's planner by the vehicles that fly it (the straight planner: "
             "closed form, 0 iterations, u3 = 0 while it turns on the spot).", ""]
    for name, frame in (("Surround, 8 m (VIII.C, Figs. 43-46)", res["surround"]),
                        ("From each corner (VIII.B, Figs. 39-42)", res["corners"])):
        if not len(frame):
            continue
        table = summary_table(frame)
        parts += [f"## {name}", "", _markdown(table), "", *_claims(table, frame), "",
                  "Against the thesis:", "", *_against(table), ""]
    return "\n".join(parts)
