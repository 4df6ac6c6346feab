"""The latency dose-response study: convergence time against an injected delay.

``missionsim study dose --out DIR [--scale pool|ocean] [--runs N] [--delays 0,7,...]
[--ttl T] [--jobs J]`` sweeps the ``ideal`` channel with an injected delay d
(``IdealSpec.delay_s``: every broadcast delivered d seconds late, nothing lost, no airtime)
at fixed team and geometry, with the staleness rule off (``memory.ttl_s: null``) and on
(``ttl_s: T``). Every point runs the same run indices, so the runs are paired across
delays and rules. Two scales (:data:`SCALES`):

- ``pool``: the latency study's base (``scenarios/protocols/latency_base.yaml``: the
  thesis pool, 10 vehicles from a random west-edge strip, exact navigation, the
  re-acquisition rule ``recovery.progress_cycles: 15``); d in 0-280 s, T = 140 s (20 of
  its 7 s cycles).
- ``ocean``: the pinger search (``scenarios/ocean/pinger_search.yaml``: 6 AUVs kilometres
  from a beacon on a 4,000 m seabed) with SINR reception over the image model
  (:data:`OCEAN_PHYSICS`), the same channel set-up as the ocean protocol grid of
  ``missionsim study latency --grid ocean``, so the two sets of runs share a scenario
  except for the protocol; d of 0, 600 and 2,700 s, T = 1,800 s (about three times the instant
  ideal channel's mean information age there, as 140 s is in the pool).

Outputs: ``DIR/runs.csv`` (one row per run: delay, ttl, converged, convergence time,
mean information age, energy), ``DIR/dose_response.csv`` (one row per point: runs,
converged with its Wilson interval, the median convergence time with a bootstrap 95 %
interval, the median information age) and ``DIR/fit.csv`` (least-squares line of
convergence time on mean information age per rule, slope with a bootstrap 95 % interval),
and ``DIR/dose_response.png``.

Non-converged runs are never dropped: each is counted, and enters the medians at the time
limit (its convergence time is at least that), so a median that a censored run can move is
a lower bound; the table says how many runs each point lost.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from missionsim import bundled
from missionsim.analysis.censored import BOOTSTRAP, bootstrap_median_ci, censored_times
from missionsim.analysis.convergence import wilson
from missionsim.studies.latency import OCEAN_PHYSICS

BASE = bundled.path("protocols/latency_base.yaml")
DELAYS_S = (0.0, 7.0, 14.0, 35.0, 70.0, 140.0, 280.0)
TTLS = (None, 140.0)


@dataclass(frozen=True)
class Scale:
    """One scale of the study: base scenario, default delays and rules, fixed settings."""

    scenario: Path
    delays_s: tuple[float, ...]
    ttls_s: tuple[float | None, ...]
    fixed: tuple[str, ...]
    label: str


SCALES = {
    "pool": Scale(BASE, DELAYS_S, TTLS, (), "pool, 10 AUVs"),
    "ocean": Scale(bundled.path("ocean/pinger_search.yaml"), (0.0, 600.0, 2700.0),
                   (None, 1800.0), OCEAN_PHYSICS, "ocean, 6 AUVs, SINR + image model"),
}


def sets(delays=DELAYS_S, ttls=TTLS, fixed=()) -> list[str]:
    """The sweep's ``--set`` texts: the delay and the rule, then the fixed settings."""
    proto = ",".join(f"{{kind: ideal, delay_s: {d:g}}}" for d in delays)
    ttl = ",".join("null" if t is None else f"{t:g}" for t in ttls)
    return [f"mission.comms.protocol={proto}", f"mission.memory.ttl_s={ttl}", *fixed]


def _delay(text) -> float:
    import yaml

    value = yaml.safe_load(text) if isinstance(text, str) else text
    return float(value.get("delay_s", 0.0))


def run_study(out, runs: int = 20, delays=None, ttls=None, *, scale: str = "pool",
              executor: str = "processes", jobs: int = 2, scheduler: str | None = None,
              scenario=None, quiet: bool = True, seed: int = 0,
              formats: tuple[str, ...] = ("csv",)):
    """Run (or resume) the sweep of ``scale`` (:data:`SCALES`; ``delays``, ``ttls`` and
    ``scenario`` default to the scale's) into ``out/sweep``; write the tables and the
    figure (``runs.csv`` and/or ``runs.parquet``: ``formats``; the summary tables stay
    CSV). ``out`` appears whole when the study is done (:func:`missionsim.io.resumable_dir`:
    an interrupted study resumes from ``.NAME.partial`` beside it)."""
    import pandas as pd

    from missionsim import io
    from missionsim.batch import sweep as sw
    from missionsim.batch.executors import make_executor

    out = Path(out)
    sc = SCALES[scale]
    delays = sc.delays_s if delays is None else delays
    ttls = sc.ttls_s if ttls is None else ttls
    # checked before anything is written
    sweep = sw.build(scenario or sc.scenario, sets(delays, ttls, sc.fixed), runs)
    # ``out`` is complete or absent; an interrupted study resumes from its work folder
    with io.resumable_dir(out, replaceable=io.holds("sweep", "runs.csv",
                                                    "runs.parquet")) as work:
        frame = sw.run_sweep(sweep, work / "sweep", make_executor(executor, jobs, scheduler),
                             quiet=quiet, extra_meta={"study": "dose_response",
                                                      "scale": scale})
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
        paths["figure"] = plot(table, points, fits, work / "dose_response.png",
                               label=sc.label)
    return table, points, fits, io.moved(paths, work, out)


def point_table(table, seed: int = 0):
    """One row per (ttl, delay): runs, converged, median time and its bootstrap CI."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    rows = []
    t = table.assign(t_censored_s=censored_times(table))
    for (ttl, delay), g in t.groupby([t.ttl_s.fillna(-1.0), "delay_s"], sort=True):
        lo, hi = bootstrap_median_ci(g.t_censored_s, rng)
        k = int(g.converged.sum())
        c_lo, c_hi = wilson(k, len(g))
        rows.append({"ttl_s": None if ttl < 0 else ttl, "delay_s": delay, "runs": len(g),
                     "converged": k, "converged_lo": c_lo, "converged_hi": c_hi,
                     "t_median_s": float(g.t_censored_s.median()), "t_ci_low_s": lo,
                     "t_ci_high_s": hi, "info_age_median_s": float(g.info_age_mean_s.median()),
                     "modem_energy_median_j": float(g.modem_energy_j.median()),
                     "propulsion_energy_median_j": float(g.propulsion_energy_j.median())})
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
        rows.append({"ttl_s": None if ttl < 0 else ttl, "runs": len(g),
                     "age_mean_s": float(x.mean()), "age_min_s": float(x.min()),
                     "age_max_s": float(x.max()), "intercept_s": a,
                     "slope_s_per_s": b, "slope_ci_low": float(np.quantile(slopes, 0.025)),
                     "slope_ci_high": float(np.quantile(slopes, 0.975)),
                     "spearman": float(pd.Series(x).rank().corr(pd.Series(y).rank()))})
    return pd.DataFrame(rows)


def _rule_key(frame):
    return frame.ttl_s.astype(float).fillna(-1.0)


def plot(table, points, fits, path, label: str = "pool, 10 AUVs"):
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
        ax.set_title(f"ideal channel + delay d, {label}, {int(pts.runs.max())} "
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
