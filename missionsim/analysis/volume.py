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
  achieved), near misses and the all-cooperative time; and the paired difference against
  the full channel (q = 1) and against the *fastest level* (the ideal-channel level with
  the lowest censored median). The fastest level is chosen from the same runs it is then
  compared with, so the pairs against it are biased in its favour: a level that ties it is
  indistinguishable from the optimum, one slower than it is slower only if its interval
  clears zero by a margin.
- :func:`against_levels`: one protocol (e.g. the event-triggered protocol) paired with
  every level.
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
