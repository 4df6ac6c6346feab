"""The latency dose-response study: convergence time against an injected delay.

``missionsim study dose --out DIR [--runs N] [--delays 0,7,...] [--jobs J]`` sweeps the
``ideal`` channel with an injected delay d (``IdealSpec.delay_s``: every broadcast
delivered d seconds late, nothing lost, no airtime) over the latency study's base scenario
(``scenarios/protocols/latency_base.yaml``: the thesis pool, 10 vehicles from a random
west-edge strip, exact navigation, the re-acquisition rule ``recovery.progress_cycles: 15``
which makes the instant ideal channel converge), at fixed team and geometry, with the
staleness rule off (``memory.ttl_s: null``) and on (``ttl_s: 140``). Every point runs the
same run indices, so the runs are paired across delays and rules.

Outputs: ``DIR/runs.csv`` (one row per run: delay, ttl, converged, convergence time,
mean information age, energy), ``DIR/dose_response.csv`` (one row per point: runs,
converged, the median convergence time with a bootstrap 95 % interval, the median
information age) and ``DIR/fit.csv`` (least-squares line of convergence time on mean
information age per rule, slope with a bootstrap 95 % interval), and
``DIR/dose_response.png``.

Non-converged runs are never dropped: each is counted, and enters the medians at the time
limit (its convergence time is at least that), so a median that a censored run can move is
a lower bound; the table says how many runs each point lost.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

BASE = Path(__file__).resolve().parents[2] / "scenarios" / "protocols" / "latency_base.yaml"
DELAYS_S = (0.0, 7.0, 14.0, 35.0, 70.0, 140.0, 280.0)
TTLS = (None, 140.0)
BOOTSTRAP = 2000


def sets(delays=DELAYS_S, ttls=TTLS) -> list[str]:
    """The sweep's ``--set`` texts."""
    proto = ",".join(f"{{kind: ideal, delay_s: {d:g}}}" for d in delays)
    ttl = ",".join("null" if t is None else f"{t:g}" for t in ttls)
    return [f"mission.comms.protocol={proto}", f"mission.memory.ttl_s={ttl}"]


def _delay(text) -> float:
    import yaml

    value = yaml.safe_load(text) if isinstance(text, str) else text
    return float(value.get("delay_s", 0.0))


def run_study(out, runs: int = 20, delays=DELAYS_S, ttls=TTLS, *, executor: str = "processes",
              jobs: int = 2, scheduler: str | None = None, scenario=BASE, quiet: bool = True,
              seed: int = 0, formats: tuple[str, ...] = ("csv",)):
    """Run (or resume) the sweep into ``out/sweep``; write the tables and the figure
    (``runs.csv`` and/or ``runs.parquet``: ``formats``; the summary tables stay CSV).
    ``out`` appears whole when the study is done (:func:`missionsim.io.resumable_dir`)."""
    import pandas as pd

    from missionsim import io
    from missionsim.batch import sweep as sw
    from missionsim.batch.executors import make_executor

    out = Path(out)
    sweep = sw.build(scenario, sets(delays, ttls), runs)  # checked before anything is written
    # ``out`` is complete or absent; an interrupted study resumes from its work folder
    with io.resumable_dir(out, replaceable=io.holds("sweep", "runs.csv",
                                                    "runs.parquet")) as work:
        frame = sw.run_sweep(sweep, work / "sweep", make_executor(executor, jobs, scheduler),
                             quiet=quiet, extra_meta={"study": "dose_response"})
        table = pd.DataFrame({
            "delay_s": frame["mission.comms.protocol"].map(_delay),
            "ttl_s": pd.to_numeric(frame["mission.memory.ttl_s"], errors="coerce"),
            "run": frame["run"], "converged": frame["converged"].astype(bool),
            "t_converged_s": frame["t_converged_s"], "t_end_s": frame["t_end_s"],
            "info_age_mean_s": frame["info_age_mean_s"],
            "modem_energy_j": frame.get("modem_energy_j"),
            "propulsion_energy_j": frame.get("propulsion_energy_j"),
        })
        paths = {"runs": io.write_tables(work / "runs", table, formats)[0]}
        points = point_table(table, seed=seed)
        paths["points"] = io.write_csv(work / "dose_response.csv", points)
        fits = fit_table(table, seed=seed)
        paths["fit"] = io.write_csv(work / "fit.csv", fits)
        paths["figure"] = plot(table, points, fits, work / "dose_response.png")
    return table, points, fits, io.moved(paths, work, out)


def censored_times(table) -> np.ndarray:
    """Convergence times with each non-converged run at its end time (a lower bound)."""
    return np.where(table["converged"], table["t_converged_s"], table["t_end_s"]).astype(float)


def bootstrap_median_ci(x, rng: np.random.Generator, n: int = BOOTSTRAP,
                        level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the median of ``x``."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    meds = np.median(x[rng.integers(0, len(x), (n, len(x)))], axis=1)
    a = (1 - level) / 2
    return float(np.quantile(meds, a)), float(np.quantile(meds, 1 - a))


def point_table(table, seed: int = 0):
    """One row per (ttl, delay): runs, converged, median time and its bootstrap CI."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    rows = []
    t = table.assign(t_censored_s=censored_times(table))
    for (ttl, delay), g in t.groupby([t.ttl_s.fillna(-1.0), "delay_s"], sort=True):
        lo, hi = bootstrap_median_ci(g.t_censored_s, rng)
        rows.append({"ttl_s": None if ttl < 0 else ttl, "delay_s": delay, "runs": len(g),
                     "converged": int(g.converged.sum()),
                     "t_median_s": float(g.t_censored_s.median()), "t_ci_low_s": lo,
                     "t_ci_high_s": hi, "info_age_median_s": float(g.info_age_mean_s.median()),
                     "modem_energy_median_j": float(g.modem_energy_j.median())})
    return pd.DataFrame(rows)


def fit_table(table, seed: int = 0):
    """Per rule: the least-squares line t = a + b * age over runs, b's bootstrap CI."""
    import pandas as pd

    rng = np.random.default_rng(seed + 1)
    rows = []
    t = table.assign(t_censored_s=censored_times(table))
    for ttl, g in t.groupby(t.ttl_s.fillna(-1.0), sort=True):
        g = g[np.isfinite(g.info_age_mean_s)]
        x, y = g.info_age_mean_s.to_numpy(), g.t_censored_s.to_numpy()
        b, a = np.polyfit(x, y, 1)
        idx = rng.integers(0, len(x), (BOOTSTRAP, len(x)))
        with warnings.catch_warnings():  # NOTE: a resample may repeat one run: ill-posed
            warnings.simplefilter("ignore")
            slopes = np.array([np.polyfit(x[i], y[i], 1)[0] for i in idx])
        rows.append({"ttl_s": None if ttl < 0 else ttl, "runs": len(g), "intercept_s": a,
                     "slope_s_per_s": b, "slope_ci_low": float(np.quantile(slopes, 0.025)),
                     "slope_ci_high": float(np.quantile(slopes, 0.975)),
                     "spearman": float(pd.Series(x).rank().corr(pd.Series(y).rank()))})
    return pd.DataFrame(rows)


def _rule_key(frame):
    return frame.ttl_s.astype(float).fillna(-1.0)


def plot(table, points, fits, path):
    """Convergence time against injected delay and against information age, one column
    per staleness rule; medians with bootstrap 95 % CIs; non-converged runs marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missionsim import io

    t = table.assign(t_censored_s=censored_times(table))
    keys = sorted(_rule_key(points).unique())
    fig, axes = plt.subplots(2, len(keys), figsize=(6 * len(keys), 9), squeeze=False)
    for j, key in enumerate(keys):
        rule = ("staleness rule off (memory.ttl_s: null)" if key < 0
                else f"staleness rule on (memory.ttl_s: {key:g} s)")
        runs = t[_rule_key(t) == key]
        pts = points[_rule_key(points) == key]
        fit = fits[_rule_key(fits) == key]
        ax = axes[0, j]
        ok, bad = runs[runs.converged], runs[~runs.converged]
        ax.scatter(ok.delay_s, ok.t_censored_s, s=10, alpha=0.35, label="runs (converged)")
        ax.scatter(bad.delay_s, bad.t_censored_s, s=30, marker="x", color="red",
                   label=f"not converged ({len(bad)}), at the time limit")
        ax.errorbar(pts.delay_s, pts.t_median_s,
                    yerr=[pts.t_median_s - pts.t_ci_low_s, pts.t_ci_high_s - pts.t_median_s],
                    fmt="o-", color="k", capsize=3, label="median, bootstrap 95 % CI")
        ax.set_xlabel("injected delay d (s)")
        ax.set_ylabel("convergence time (s)")
        ax.set_title(f"ideal channel + delay d, 10 AUVs, pool, {int(pts.runs.max())} "
                     f"paired runs a point\n{rule}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax = axes[1, j]
        sc = ax.scatter(runs.info_age_mean_s, runs.t_censored_s, s=10, alpha=0.5,
                        c=runs.delay_s, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="injected delay d (s)")
        if len(fit):
            f = fit.iloc[0]
            xs = np.linspace(runs.info_age_mean_s.min(), runs.info_age_mean_s.max(), 50)
            x0 = float(runs.info_age_mean_s.mean())
            y0 = f.intercept_s + f.slope_s_per_s * x0
            ax.plot(xs, y0 + f.slope_s_per_s * (xs - x0), "k-",
                    label=f"least squares: {f.slope_s_per_s:.2f} s per s of age "
                          f"(95 % CI {f.slope_ci_low:.2f}-{f.slope_ci_high:.2f})")
            for s in (f.slope_ci_low, f.slope_ci_high):
                ax.plot(xs, y0 + s * (xs - x0), "k:", lw=0.8)
        ax.set_xlabel("mean information age of the readings each update used (s)")
        ax.set_ylabel("convergence time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    written = io.write_png(Path(path), fig)
    plt.close(fig)
    return written
