"""The latency dose-response study: convergence time against an injected delay.

``missionsim study dose --out DIR [--scale pool|ocean] [--runs N] [--delays 0,7,...]
[--ttl T,...] [--stale S,...] [--jobs J]`` sweeps the ``ideal`` channel with an injected
delay d (``IdealSpec.delay_s``: every broadcast delivered d seconds late, nothing lost, no
airtime) at fixed team and geometry, under two rules that each can be off (``null``) or on:

- the readings' time to live (``mission.memory.ttl_s``): an Optdata row whose reading was
  *measured* more than T ago is dropped;
- the stale-fit give-up (``mission.recovery.stale_s``): a vehicle whose Optdata has had
  no row enter it for S seconds gives up its fit and re-acquires (``docs/mission.md``; its
  clock, ``mission.recovery.stale_clock``, is the base scenario's and is recorded).

Every point runs the same run indices, so the runs are paired across delays and rules.
Two scales (:data:`SCALES`):

- ``pool``: the latency study's base (``scenarios/protocols/latency_base.yaml``: the
  thesis pool, 10 vehicles from a random west-edge strip, exact navigation, the
  re-acquisition rule ``recovery.progress_cycles: 15``); d in 0-280 s, the time to live
  off and at 140 s (20 of its 7 s cycles), the stale-fit give-up the base's (280 s).
- ``ocean``: the pinger search (``scenarios/ocean/pinger_search.yaml``: 6 AUVs kilometres
  from a beacon on a 4,000 m seabed) with SINR reception over the image model
  (:data:`OCEAN_PHYSICS`), the same channel set-up as the ocean protocol grids of
  ``missionsim study latency``, so the two sets of runs share a scenario except for the
  protocol; d of 0, 140, 700, 1,400 and 2,700 s, the time to live off, and the stale-fit
  give-up off and at the scenario's 400 s (40 of its 10 s cycles).

Outputs: ``DIR/runs.csv`` (one row per run: delay, both rules, converged, convergence
time, mean information age, energy), ``DIR/dose_response.csv`` (one row per point: runs,
converged with its Wilson interval, the median convergence time with a bootstrap 95 %
interval, the median information age), ``DIR/fit.csv`` (least-squares line of convergence
time on mean information age per rule, slope with a bootstrap 95 % interval, and the
line's pointwise 95 % band at the ages of :data:`BAND_QUANTILES`) and
``DIR/dose_response.png`` (one column per rule, each panel's title naming both rules).

Non-converged runs are never dropped: each is counted, and enters the medians at the time
limit (its convergence time is at least that), so a median that a censored run can move is
a lower bound; the table says how many runs each point lost.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from missionsim import bundled
from missionsim.analysis.censored import BOOTSTRAP, bootstrap_median_ci, censored_times
from missionsim.analysis.convergence import wilson
from missionsim.studies.latency import OCEAN_PHYSICS, base_stale

BASE = bundled.path("protocols/latency_base.yaml")
DELAYS_S = (0.0, 7.0, 14.0, 35.0, 70.0, 140.0, 280.0)
TTLS = (None, 140.0)
TTL_PATH = "mission.memory.ttl_s"
STALE_PATH = "mission.recovery.stale_s"
#: quantiles of the fitted runs' information age at which fit.csv gives the line's band
BAND_QUANTILES = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class Scale:
    """One scale of the study: base scenario, default delays and rules, fixed settings.

    ``stales_s`` None: the stale-fit give-up is not swept (each run has the base's)."""

    scenario: Path
    delays_s: tuple[float, ...]
    ttls_s: tuple[float | None, ...]
    fixed: tuple[str, ...]
    label: str
    stales_s: tuple[float | None, ...] | None = None


SCALES = {
    "pool": Scale(BASE, DELAYS_S, TTLS, (), "pool, 10 AUVs"),
    "ocean": Scale(bundled.path("ocean/pinger_search.yaml"),
                   (0.0, 140.0, 700.0, 1400.0, 2700.0), (None,), OCEAN_PHYSICS,
                   "ocean, 6 AUVs, SINR + image model", (None, 400.0)),
}


def _values(values) -> str:
    return ",".join("null" if v is None else f"{v:g}" for v in values)


def sets(delays=DELAYS_S, ttls=TTLS, fixed=(), stales=None) -> list[str]:
    """The sweep's ``--set`` texts: the delay and the rules (the stale-fit give-up only
    when ``stales`` is given), then the fixed settings."""
    proto = ",".join(f"{{kind: ideal, delay_s: {d:g}}}" for d in delays)
    rules = [f"{TTL_PATH}={_values(ttls)}"]
    if stales is not None:
        rules.append(f"{STALE_PATH}={_values(stales)}")
    return [f"mission.comms.protocol={proto}", *rules, *fixed]


def _delay(text) -> float:
    import yaml

    value = yaml.safe_load(text) if isinstance(text, str) else text
    return float(value.get("delay_s", 0.0))


def run_study(out, runs: int = 20, delays=None, ttls=None, stales=None, *,
              scale: str = "pool",
              executor: str = "processes", jobs: int = 2, scheduler: str | None = None,
              scenario=None, quiet: bool = True, seed: int = 0,
              formats: tuple[str, ...] = ("csv",), chunk_size: int | None = None):
    """Run (or resume) the sweep of ``scale`` (:data:`SCALES`; ``delays``, ``ttls``,
    ``stales`` and ``scenario`` default to the scale's) into ``out/sweep``; write the tables and the
    figure (``runs.csv`` and/or ``runs.parquet``: ``formats``; the summary tables stay
    CSV). ``out`` appears whole when the study is done (:func:`missionsim.io.resumable_dir`:
    an interrupted study resumes from ``.NAME.partial`` beside it). ``chunk_size``: runs
    of one point per task (:func:`missionsim.batch.sweep.run_sweep`): an interrupted study
    keeps every finished task; the runs do not depend on it."""

    from missionsim import io
    from missionsim.batch import sweep as sw
    from missionsim.batch.executors import make_executor

    out = Path(out)
    sc = SCALES[scale]
    delays = sc.delays_s if delays is None else delays
    ttls = sc.ttls_s if ttls is None else ttls
    stales = sc.stales_s if stales is None else stales
    scenario = scenario or sc.scenario
    # checked before anything is written
    sweep = sw.build(scenario, sets(delays, ttls, sc.fixed, stales), runs)
    stale_s, stale_clock = base_stale(scenario)
    # ``out`` is complete or absent; an interrupted study resumes from its work folder
    with io.resumable_dir(out, replaceable=io.holds("sweep", "runs.csv",
                                                    "runs.parquet")) as work:
        frame = sw.run_sweep(sweep, work / "sweep", make_executor(executor, jobs, scheduler),
                             quiet=quiet, chunk_size=chunk_size,
                             extra_meta={"study": "dose_response",
                                                      "scale": scale})
        table = runs_table(frame, stale_s, stale_clock)
        paths = {"runs": io.write_tables(work / "runs", table, formats)[0]}
        points, fits, more = write_tables(work, table, sc.label, seed)
        paths.update(more)
    return table, points, fits, io.moved(paths, work, out)


def runs_table(frame, stale_s=None, stale_clock=None):
    """The study's runs table from its sweep's result ``frame``: the delay, both rules
    (``stale_s`` and ``stale_clock``: the base's, where the sweep did not set the
    give-up), convergence, the phase times, re-acquisitions, age and energy."""
    import pandas as pd

    return pd.DataFrame({
        "delay_s": frame["mission.comms.protocol"].map(_delay),
        "ttl_s": pd.to_numeric(frame[TTL_PATH], errors="coerce"),
        "stale_s": (pd.to_numeric(frame[STALE_PATH], errors="coerce")
                    if STALE_PATH in frame else np.nan if stale_s is None else stale_s),
        "stale_clock": stale_clock,
        "run": frame["run"], "converged": frame["converged"].astype(bool),
        "t_converged_s": frame["t_converged_s"], "t_end_s": frame["t_end_s"],
        "t_first_detection_s": frame.get("t_first_detection_s"),
        "t_all_cooperative_s": frame.get("t_all_cooperative_s"),
        "reacquisitions": frame.get("reacquisitions"),
        "info_age_mean_s": frame["info_age_mean_s"],
        "modem_energy_j": frame.get("modem_energy_j"),
        "propulsion_energy_j": frame.get("propulsion_energy_j"),
    })


def rule_pairs(table, seed: int = 0):
    """Where the study swept the stale-fit give-up: per (time to live, delay, value of
    the give-up other than off), its runs paired with the same runs with the give-up off
    (``missionsim.analysis.paired.paired_stats``: censored times, median paired
    difference with its bootstrap 95 % interval, faster / slower / tied, sign test), and
    both rules' re-acquisitions and median cooperative-phase length (convergence, or the
    end, minus the time the whole team was cooperative). Empty otherwise."""
    import pandas as pd

    from missionsim.analysis.paired import paired_stats

    t = _with_rules(table)
    rng = np.random.default_rng(seed + 3)
    rows = []
    if "reacquisitions" not in t:
        t = t.assign(reacquisitions=np.nan)
    if "t_all_cooperative_s" not in t:
        t = t.assign(t_all_cooperative_s=np.nan)
    for (ttl, delay), g in t.groupby([_rule_cols(t)[0], "delay_s"], sort=True):
        off = g[g.stale_s.isna()].set_index("run")
        for stale, on in g[g.stale_s.notna()].groupby("stale_s", sort=True):
            on = on.set_index("run")
            runs = off.index.intersection(on.index)
            if runs.empty:
                continue
            a, b = on.loc[runs], off.loc[runs]
            stats = paired_stats(a.t_censored_s, b.t_censored_s, rng)
            rows.append({"ttl_s": _off_or(ttl), "delay_s": delay, "stale_s": stale,
                         **stats, "reacquisitions_on": a.reacquisitions.sum(),
                         "reacquisitions_off": b.reacquisitions.sum(),
                         "coop_phase_on_s": float((a.t_censored_s
                                                   - a.t_all_cooperative_s).median()),
                         "coop_phase_off_s": float((b.t_censored_s
                                                    - b.t_all_cooperative_s).median())})
    return pd.DataFrame(rows)


def write_tables(folder, table, label: str, seed: int = 0):
    """Write a study's tables and figure into ``folder`` from its runs ``table``:
    ``dose_response.csv``, ``fit.csv``, ``fit_band.csv``, ``dose_response.png`` (each
    atomically). Returns (points, fits, {name: path})."""
    from missionsim import io

    folder = Path(folder)
    points = point_table(table, seed=seed)
    fits = fit_table(table, seed=seed)
    paths = {"points": io.write_csv(folder / "dose_response.csv", points),
             "fit": io.write_csv(folder / "fit.csv", fits),
             "band": io.write_csv(folder / "fit_band.csv", band_table(table, seed=seed)),
             "figure": plot(table, points, fits, folder / "dose_response.png", label=label)}
    pairs = rule_pairs(table, seed=seed)
    if len(pairs):
        paths["pairs"] = io.write_csv(folder / "rule_pairs.csv", pairs)
    return points, fits, paths


def _with_rules(table):
    """``table`` with the censored times and a ``stale_s`` column (NaN where absent)."""
    t = table.assign(t_censored_s=censored_times(table))
    return t if "stale_s" in t else t.assign(stale_s=np.nan)


def _rule_cols(t):
    """The grouping keys of the two rules (-1 for off: groupby drops NaN keys); a frame
    without ``stale_s`` (an older study's) has the stale-fit give-up off."""
    stale = t["stale_s"] if "stale_s" in t else np.nan + t.ttl_s.astype(float)
    return [t.ttl_s.astype(float).fillna(-1.0).rename("ttl_key"),
            stale.astype(float).fillna(-1.0).rename("stale_key")]


def _of_rule(frame, key):
    """The rows of ``frame`` under the rule pair ``key`` (:func:`_rule_cols`' values)."""
    cols = np.column_stack([c.to_numpy() for c in _rule_cols(frame)])
    return frame[np.all(cols == np.asarray(key), axis=1)]


def _off_or(key: float) -> float | None:
    return None if key < 0 else key


def _as_recorded(out, table):
    """``out`` without the ``stale_s`` column when ``table`` (an older study's) had none:
    the tables then say the rule was not recorded, rather than off."""
    return out if "stale_s" in table or "stale_s" not in out else out.drop(columns="stale_s")


def point_table(table, seed: int = 0):
    """One row per (time to live, stale-fit give-up, delay): runs, converged with its
    Wilson interval, median time and its bootstrap CI, medians of age and energy."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    rows = []
    t = _with_rules(table)
    for (ttl, stale, delay), g in t.groupby([*_rule_cols(t), "delay_s"], sort=True):
        lo, hi = bootstrap_median_ci(g.t_censored_s, rng)
        k = int(g.converged.sum())
        c_lo, c_hi = wilson(k, len(g))
        rows.append({"ttl_s": _off_or(ttl), "stale_s": _off_or(stale), "delay_s": delay,
                     "runs": len(g), "converged": k, "not_converged": len(g) - k,
                     "converged_lo": c_lo, "converged_hi": c_hi,
                     "t_median_s": float(g.t_censored_s.median()), "t_ci_low_s": lo,
                     "t_ci_high_s": hi, "info_age_median_s": float(g.info_age_mean_s.median()),
                     "modem_energy_median_j": float(g.modem_energy_j.median()),
                     "propulsion_energy_median_j": float(g.propulsion_energy_j.median())})
    return _as_recorded(pd.DataFrame(rows), table)


def _line_fits(x, y, idx):
    """(intercept, slope) of the least-squares line of each resample ``idx`` (B, n)."""
    xs, ys = x[idx], y[idx]
    xm, ym = xs.mean(axis=1, keepdims=True), ys.mean(axis=1, keepdims=True)
    sxx = ((xs - xm) ** 2).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):  # NOTE: a resample of one run
        b = ((xs - xm) * (ys - ym)).sum(axis=1) / sxx
    return ym[:, 0] - b * xm[:, 0], b


def fit_band(x, y, ages, rng, n: int = BOOTSTRAP, level: float = 0.95):
    """The least-squares line t = a + b * age at ``ages`` and its pointwise percentile
    bootstrap band (resampling runs): (fit, low, high), each shaped like ``ages``.
    Resamples whose ages are all equal (no line) are left out."""
    x, y, ages = (np.asarray(v, dtype=float) for v in (x, y, ages))
    if len(np.unique(x)) < 2:  # no line through runs of one age
        return (np.full(ages.shape, np.nan),) * 3
    b, a = np.polyfit(x, y, 1)
    ia, ib = _line_fits(x, y, rng.integers(0, len(x), (n, len(x))))
    ok = np.isfinite(ib)
    pred = ia[ok, None] + ib[ok, None] * ages[None, :]
    q = (1 - level) / 2
    return a + b * ages, np.quantile(pred, q, axis=0), np.quantile(pred, 1 - q, axis=0)


def _fit_groups(table):
    t = _with_rules(table)
    for (ttl, stale), g in t.groupby(_rule_cols(t), sort=True):
        g = g[np.isfinite(g.info_age_mean_s)]
        yield _off_or(ttl), _off_or(stale), g.info_age_mean_s.to_numpy(), \
            g.t_censored_s.to_numpy()


def _r2(y, pred) -> float:
    """Coefficient of determination of ``pred`` for ``y``."""
    ss = float(((y - y.mean()) ** 2).sum())
    return 1.0 - float(((y - pred) ** 2).sum()) / ss if ss > 0 else float("nan")


def fit_table(table, seed: int = 0):
    """Per rule: the least-squares line t = a + b * age over runs (censored runs at their
    time limit), a's and b's bootstrap 95 % intervals, Spearman's rank correlation; and,
    to show whether the relation bends, the least-squares curve t = a' + b' ln(age) (b':
    seconds of convergence time per e-fold of age, with its bootstrap interval) and the R²
    of both. A rule whose runs all have one age has no line: NaN."""
    import pandas as pd

    rng = np.random.default_rng(seed + 1)
    rows = []
    nan = float("nan")
    for ttl, stale, x, y in _fit_groups(table):
        row = {"ttl_s": ttl, "stale_s": stale, "runs": len(x),
               "age_mean_s": float(x.mean()), "age_min_s": float(x.min()),
               "age_max_s": float(x.max()), "intercept_s": nan, "intercept_ci_low_s": nan,
               "intercept_ci_high_s": nan, "slope_s_per_s": nan, "slope_ci_low": nan,
               "slope_ci_high": nan, "spearman": nan, "r2_linear": nan,
               "log_intercept_s": nan, "log_slope_s": nan, "log_slope_ci_low": nan,
               "log_slope_ci_high": nan, "r2_log": nan}
        if len(np.unique(x)) >= 2:
            b, a = np.polyfit(x, y, 1)
            idx = rng.integers(0, len(x), (BOOTSTRAP, len(x)))
            ia, ib = _line_fits(x, y, idx)
            ok = np.isfinite(ib)
            row.update(intercept_s=a, slope_s_per_s=b, r2_linear=_r2(y, a + b * x),
                       intercept_ci_low_s=float(np.quantile(ia[ok], 0.025)),
                       intercept_ci_high_s=float(np.quantile(ia[ok], 0.975)),
                       slope_ci_low=float(np.quantile(ib[ok], 0.025)),
                       slope_ci_high=float(np.quantile(ib[ok], 0.975)),
                       spearman=float(pd.Series(x).rank().corr(pd.Series(y).rank())))
            if (x > 0).all():
                lx = np.log(x)
                lb, la = np.polyfit(lx, y, 1)
                lib = _line_fits(lx, y, idx)[1]
                lok = np.isfinite(lib)
                row.update(log_intercept_s=la, log_slope_s=lb, r2_log=_r2(y, la + lb * lx),
                           log_slope_ci_low=float(np.quantile(lib[lok], 0.025)),
                           log_slope_ci_high=float(np.quantile(lib[lok], 0.975)))
        rows.append(row)
    return _as_recorded(pd.DataFrame(rows), table)


def band_table(table, seed: int = 0):
    """Per rule, the fitted line and its bootstrap 95 % band at the quantiles
    :data:`BAND_QUANTILES` of the fitted runs' information age (``fit_band.csv``)."""
    import pandas as pd

    rng = np.random.default_rng(seed + 2)
    rows = []
    for ttl, stale, x, y in _fit_groups(table):
        ages = np.quantile(x, BAND_QUANTILES)
        fit, lo, hi = fit_band(x, y, ages, rng)
        rows += [{"ttl_s": ttl, "stale_s": stale, "age_quantile": q, "age_s": float(ag),
                  "t_fit_s": float(f), "t_band_low_s": float(a), "t_band_high_s": float(b)}
                 for q, ag, f, a, b in zip(BAND_QUANTILES, ages, fit, lo, hi, strict=True)]
    return _as_recorded(pd.DataFrame(rows), table)


def rule_text(ttl_s, stale_s, stale_clock=None) -> str:
    """Both rules in words, as the figure's titles and the tables name them."""
    ttl = "off" if ttl_s is None or np.isnan(ttl_s) else f"{ttl_s:g} s"
    if stale_s is None or np.isnan(stale_s):
        stale = "off"
    else:
        stale = f"{stale_s:g} s" + (f", {stale_clock} clock" if stale_clock else "")
    return f"memory.ttl_s: {ttl}; recovery.stale_s: {stale}"


def plot(table, points, fits, path, label: str = "pool, 10 AUVs"):
    """Convergence time against injected delay and against information age, one column
    per rule pair (each title names both); medians with bootstrap 95 % CIs; non-converged
    runs marked; the least-squares line with its bootstrap 95 % band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missionsim import io

    t = _with_rules(table)
    clock = (t.stale_clock.dropna().iloc[0] if "stale_clock" in t and
             t.stale_clock.notna().any() else None)
    keys = sorted(set(zip(*(c.to_numpy() for c in _rule_cols(t)), strict=True)))
    fig, axes = plt.subplots(2, len(keys), figsize=(6 * len(keys), 9), squeeze=False)
    rng = np.random.default_rng(3)
    for j, key in enumerate(keys):
        rule = rule_text(*(np.nan if k < 0 else k for k in key), clock)
        runs, pts, fit = _of_rule(t, key), _of_rule(points, key), _of_rule(fits, key)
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
        ax.set_title(f"ideal channel + delay d, {label}\n{int(pts.runs.max())} "
                     f"paired runs a point; {rule}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax = axes[1, j]
        sc = ax.scatter(runs.info_age_mean_s, runs.t_censored_s, s=10, alpha=0.5,
                        c=runs.delay_s, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="injected delay d (s)")
        runs = runs[np.isfinite(runs.info_age_mean_s)]
        if len(fit) and len(runs) > 1:
            f = fit.iloc[0]
            xs = np.linspace(runs.info_age_mean_s.min(), runs.info_age_mean_s.max(), 60)
            line, lo, hi = fit_band(runs.info_age_mean_s, runs.t_censored_s, xs, rng)
            ax.plot(xs, line, "k-",
                    label=f"least squares: {f.slope_s_per_s:.2f} s per s of age "
                          f"(slope 95 % CI {f.slope_ci_low:.2f}-{f.slope_ci_high:.2f})")
            ax.fill_between(xs, lo, hi, color="k", alpha=0.15,
                            label="95 % band of the line (bootstrap over runs)")
            if np.isfinite(f.log_slope_s if "log_slope_s" in f else np.nan):
                ax.plot(xs, f.log_intercept_s + f.log_slope_s * np.log(xs), "r--", lw=1,
                        label=f"t = a + b ln(age): b = {f.log_slope_s:.0f} s "
                              f"(R² {f.r2_log:.2f}; the line's {f.r2_linear:.2f})")
        ax.set_xlabel("mean information age of the readings each update used (s)")
        ax.set_ylabel("convergence time (s)")
        ax.set_title(rule, fontsize=10)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:      # no line without a fit (too few runs)
            ax.legend(fontsize=8)
    fig.tight_layout()
    written = io.write_png(Path(path), fig)
    plt.close(fig)
    return written
