"""The delivery-volume tables: how fast the search is at each delivery level of the
instant ideal channel, and which protocols beat which level (docs/latency_study.md).

Input: a latency study's tidy result table (``missionsim.studies.latency``, e.g. the
``ocean_volume`` grid), whose ``protocol`` labels name each thinned ideal channel by its
delivery probability q (``ideal_q0.25``; ``ideal`` is q = 1;
:func:`missionsim.analysis.latency.protocol_label`). Every run j of every level is run
index j (the same starts and draws), so levels and protocols are paired by run index
(:func:`missionsim.analysis.paired.paired_table`); a run that did not converge counts at
its end time, never dropped.

- :func:`level_table`: per label its q, runs, converged, the censored median time with its
  bootstrap 95 % interval, the median information age, packets received per
  vehicle-second (``receptions`` / team size / run length: the delivery volume actually
  achieved), near misses, the all-cooperative time and the cooperative phase (convergence,
  censored, minus all-cooperative: the time the cooperative search itself took); and the
  paired difference against
  the full channel (q = 1) and against the *fastest level* (the ideal-channel level with
  the lowest censored median). The fastest level is chosen from the same runs it is then
  compared with, so the pairs against it are biased in its favour: a level that ties it is
  indistinguishable from the optimum, one slower than it is slower only if its interval
  clears zero by a margin.
- :func:`against_levels`: one protocol (e.g. the event-triggered protocol) paired with
  every level.
- :func:`decomposition`: each label's paired time split into the switch delay (the whole
  team turns cooperative later) and the cooperative phase's difference.
- :func:`plot_levels`: time, all-cooperative time, cooperative phase and near misses
  against q.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from missionsim.analysis.censored import bootstrap_median_ci, censored_times
from missionsim.analysis.latency import in_study_order, keep_probability
from missionsim.analysis.paired import paired_table

PAIR_COLUMNS = ("pairs", "median_diff_s", "diff_lo_s", "diff_hi_s", "faster", "slower",
                "ties", "sign_p", "verdict")


def is_level(label: str) -> bool:
    """Whether a protocol label is a delivery level of the ideal channel (q <= 1)."""
    return label == "ideal" or label.startswith("ideal_q")


def _pairs(frame: pd.DataFrame, reference: str, seed: int) -> pd.DataFrame:
    """Every other label paired with ``reference``'s runs: label -> paired columns."""
    keep = ["protocol", "run", "converged", "t_converged_s", "t_end_s"]
    t = paired_table(frame[keep], reference=reference, seed=seed)
    return t.set_index("protocol")[list(PAIR_COLUMNS)]


def fastest_level(frame: pd.DataFrame) -> str:
    """The ideal-channel level with the lowest censored median convergence time."""
    levels = frame[frame["protocol"].map(is_level)]
    if levels.empty:
        raise ValueError("no ideal-channel levels (ideal, ideal_q<q>) in the table")
    med = levels.assign(_t=censored_times(levels)).groupby("protocol")["_t"].median()
    return str(med.idxmin())


def level_table(frame: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """One row per protocol label (study order): see the module docstring. Paired columns
    against the full channel are prefixed ``full_``, against the fastest level ``best_``."""
    rng = np.random.default_rng(seed)
    frame = frame.assign(_t=censored_times(frame),
                         _rx=frame["receptions"] / frame["team_size"] / frame["t_end_s"])
    best = fastest_level(frame)
    rows = []
    for label, g in frame.groupby("protocol", sort=False):
        lo, hi = bootstrap_median_ci(g["_t"], rng)
        rows.append({"protocol": label, "q": keep_probability(label) if is_level(label)
                     else np.nan, "runs": len(g), "converged": int(g["converged"].sum()),
                     "median_s": float(g["_t"].median()), "lo_s": lo, "hi_s": hi,
                     "age_s": float(g["info_age_mean_s"].median()),
                     "rx_per_s": float(g["_rx"].median()),
                     "near_misses": float(g["near_misses"].median()),
                     "coop_s": float(g["t_all_cooperative_s"].median()),
                     "coop_phase_s": float((g["_t"] - g["t_all_cooperative_s"]).median()),
                     "fastest": label == best})
    out = pd.DataFrame(rows).set_index("protocol")
    for prefix, ref in (("full_", "ideal"), ("best_", best)):
        if ref in out.index:
            out = out.join(_pairs(frame, ref, seed).add_prefix(prefix))
    return in_study_order(out.reset_index())


def against_levels(frame: pd.DataFrame, protocol: str, seed: int = 0) -> pd.DataFrame:
    """``protocol``'s runs paired with each ideal-channel level's (one row per level,
    most delivered first): ``protocol`` minus the level."""
    if protocol not in set(frame["protocol"]):
        raise ValueError(f"no {protocol!r} runs in the table")
    rows = []
    for level in in_study_order(pd.DataFrame({"protocol": [
            p for p in dict.fromkeys(frame["protocol"]) if is_level(p)]}))["protocol"]:
        pair = frame[frame["protocol"].isin([protocol, level])]
        t = _pairs(pair, level, seed)
        rows.append({"protocol": protocol, "level": level, "q": keep_probability(level),
                     **t.loc[protocol].to_dict()})
    return pd.DataFrame(rows)


def decomposition(frame: pd.DataFrame, reference: str = "ideal") -> pd.DataFrame:
    """Where each label's time goes against ``reference``'s, run by run: the median paired
    difference of the all-cooperative time (the *switch delay*: how much later the whole
    team turns to the cooperative search), of the cooperative phase (convergence, censored,
    minus all-cooperative) and of the convergence time itself (one row per label other
    than ``reference``, study order; medians of paired differences do not add up exactly).
    Also the median paired difference of the near misses and of the information age."""
    frame = frame.assign(_t=censored_times(frame))
    frame = frame.assign(_phase=frame["_t"] - frame["t_all_cooperative_s"])
    ref = frame[frame["protocol"] == reference].set_index("run")
    if ref.empty:
        raise ValueError(f"no {reference!r} runs to pair with")
    rows = []
    for label, g in frame[frame["protocol"] != reference].groupby("protocol", sort=False):
        g = g.set_index("run")
        common = g.index.intersection(ref.index)
        a, b = g.loc[common], ref.loc[common]
        rows.append({"protocol": label, "q": keep_probability(label) if is_level(label)
                     else np.nan, "pairs": len(common),
                     "switch_delay_s": float((a["t_all_cooperative_s"]
                                              - b["t_all_cooperative_s"]).median()),
                     "phase_diff_s": float((a["_phase"] - b["_phase"]).median()),
                     "total_diff_s": float((a["_t"] - b["_t"]).median()),
                     "near_miss_diff": float((a["near_misses"] - b["near_misses"]).median()),
                     "age_diff_s": float((a["info_age_mean_s"]
                                          - b["info_age_mean_s"]).median())})
    return in_study_order(pd.DataFrame(rows))


def plot_levels(frame: pd.DataFrame, out, title: str = ""):
    """Three panels against the delivery probability q (log2 axis; q = 1 is the full
    channel): the censored median convergence time with its bootstrap 95 % interval, the
    medians of the all-cooperative time and of the cooperative phase, and the median near
    misses. Each protocol that is not a level is drawn as a horizontal line (its median)
    with its interval shaded. Written to ``out`` (PNG) atomically."""
    from missionsim import io
    from missionsim.analysis.latency import _pyplot

    t = level_table(frame)
    levels, others = t[t["q"].notna()].sort_values("q"), t[t["q"].isna()]
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    q = levels["q"].to_numpy(float)
    y = levels["median_s"].to_numpy(float)
    axes[0].errorbar(q, y, yerr=[y - levels["lo_s"], levels["hi_s"] - y], fmt="o-",
                     capsize=3, label="ideal channel, each delivery kept with probability q")
    for (_, r), c in zip(others.iterrows(), ("C1", "C2", "C3", "C4"), strict=False):
        axes[0].axhline(r["median_s"], color=c, ls="--", label=f"{r['protocol']} (median)")
        axes[0].axhspan(r["lo_s"], r["hi_s"], color=c, alpha=0.15, lw=0)
    for _, r in levels.iterrows():
        axes[0].annotate(f"{r['converged']}/{r['runs']}", (r["q"], r["median_s"]),
                         fontsize=6, textcoords="offset points", xytext=(3, -9))
    axes[0].set(ylabel="median convergence time (s)")
    axes[1].plot(q, levels["coop_s"], "o-", label="all cooperative")
    axes[1].plot(q, levels["coop_phase_s"], "s-", label="cooperative phase (converged - "
                 "all cooperative)")
    axes[1].set(ylabel="median time (s)")
    axes[2].plot(q, levels["near_misses"], "o-")
    axes[2].set(ylabel="median near misses a run")
    for ax in axes:
        ax.set_xscale("log", base=2)
        ax.set(xlabel="delivery probability q (log 2 scale; 1 = every reading to everyone)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(title or "the instant ideal channel thinned to q: medians over paired runs "
                 "(bootstrap 95 % CIs; non-converged runs at the limit; k/n converged)",
                 fontsize=10)
    fig.tight_layout()
    return io.write_png(out, fig)
