"""Paired-seed comparison of each protocol with the reference channel.

Run j of every grid point is run index j (the same starts, sensor and navigation draws), so a
protocol's run j and the reference's run j differ only in the channel. The comparison is
therefore made on the paired differences ``delta_j = T_j(protocol) - T_j(reference)`` of the
convergence times, each run that did not converge counted at its end time
(``missionsim.analysis.censored``: its time is at least that, so a pair with a censored
member gives a bound, not a value; such pairs are counted).

Per protocol and setting:

- the median paired difference, with a percentile-bootstrap 95 % interval (Efron &
  Tibshirani 1993, ch. 13) from resampling the *pairs*;
- the ratio of the two medians, ``median T(protocol) / median T(reference)`` (the study's
  ratio table), with its bootstrap interval from resampling the pairs jointly;
- the counts of pairs in which the protocol was faster, slower or equal, and the exact
  two-sided sign test of "faster and slower equally likely" on the untied pairs
  (Conover 1999, *Practical Nonparametric Statistics*, sec. 3.4): ``p = min(1, 2 P(X <= k))``
  with X ~ Binomial(n, 1/2) and k the smaller count;
- a verdict: ``faster`` when the difference's whole interval lies below zero, ``slower``
  when above, ``indistinguishable`` when it contains zero.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from missionsim.analysis.censored import BOOTSTRAP, bootstrap_median_ci, censored_times

#: the grid axes a reference run is matched on, when the reference table has them
AXES = ("team_size", "bitrate_bps", "loss")


def sign_test_p(faster: int, slower: int) -> float:
    """Exact two-sided sign-test p-value of ``faster`` against ``slower`` untied pairs."""
    n = faster + slower
    if n == 0:
        return 1.0
    k = min(faster, slower)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def paired_stats(t_protocol, t_reference, rng: np.random.Generator, n: int = BOOTSTRAP,
                 level: float = 0.95) -> dict:
    """The paired statistics of two aligned arrays of (censored) convergence times."""
    a = np.asarray(t_protocol, dtype=float)
    b = np.asarray(t_reference, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"unpaired arrays: {a.shape} and {b.shape}")
    d = a - b
    out = {"pairs": len(d), "median_diff_s": math.nan, "diff_lo_s": math.nan,
           "diff_hi_s": math.nan, "mean_diff_s": math.nan, "ratio": math.nan,
           "ratio_lo": math.nan, "ratio_hi": math.nan,
           "faster": int((d < 0).sum()), "slower": int((d > 0).sum()),
           "ties": int((d == 0).sum())}
    out["sign_p"] = sign_test_p(out["faster"], out["slower"])
    if len(d) == 0:
        out["verdict"] = "no pairs"
        return out
    idx = rng.integers(0, len(d), (n, len(d)))
    q = ((1 - level) / 2, (1 + level) / 2)
    med_d = np.median(d[idx], axis=1)
    ratios = np.median(a[idx], axis=1) / np.median(b[idx], axis=1)
    out.update(median_diff_s=float(np.median(d)), mean_diff_s=float(d.mean()),
               ratio=float(np.median(a) / np.median(b)))
    out["diff_lo_s"], out["diff_hi_s"] = (float(v) for v in np.quantile(med_d, q))
    out["ratio_lo"], out["ratio_hi"] = (float(v) for v in np.quantile(ratios, q))
    out["verdict"] = ("faster" if out["diff_hi_s"] < 0 else
                      "slower" if out["diff_lo_s"] > 0 else "indistinguishable")
    return out


def paired_table(frame: pd.DataFrame, reference: str = "ideal",
                 reference_runs: pd.DataFrame | None = None, seed: int = 0) -> pd.DataFrame:
    """One row per (protocol, setting): the paired comparison with the reference.

    ``frame``: a tidy study table (``missionsim.analysis.latency.tidy``: ``protocol``,
    ``run``, ``converged``, ``t_converged_s``, ``t_end_s`` and the axes present).
    The reference runs are ``frame``'s rows of protocol ``reference``, or
    ``reference_runs`` (a table of the same columns, e.g. the dose study's d = 0 runs),
    matched to a protocol's runs by run index and by those of :data:`AXES` that the
    reference table has (the instant ideal channel ignores bit rate and loss, so a
    reference without those columns stands for every setting). Runs without a partner
    are left out of the pairs; ``unpaired`` counts them. ``censored_pairs`` counts the
    pairs in which either run did not converge.
    """
    ref = frame[frame["protocol"] == reference] if reference_runs is None else reference_runs
    if ref.empty:
        raise ValueError(f"no {reference!r} runs to pair with")
    ref = ref.assign(_t=censored_times(ref), _ok=ref["converged"].astype(bool))
    match = [k for k in AXES if k in ref and k in frame]
    ref = ref[[*match, "run", "_t", "_ok"]].drop_duplicates([*match, "run"])
    others = frame[frame["protocol"] != reference]
    others = others.assign(_t=censored_times(others), _ok=others["converged"].astype(bool))
    keys = ["protocol", *[k for k in AXES if k in frame]]
    rng = np.random.default_rng(seed)
    rows = []
    for key, g in others.groupby(keys, sort=True):
        joined = g.merge(ref, on=[*match, "run"], suffixes=("", "_ref"))
        stats = paired_stats(joined["_t"], joined["_t_ref"], rng)
        censored = int((~(joined["_ok"] & joined["_ok_ref"])).sum())
        rows.append({**dict(zip(keys, key, strict=True)), **stats,
                     "censored_pairs": censored, "unpaired": len(g) - len(joined),
                     "median_s": float(np.median(joined["_t"])) if len(joined) else math.nan,
                     "reference_median_s": float(np.median(joined["_t_ref"]))
                     if len(joined) else math.nan})
    return pd.DataFrame(rows)


def loss_table(frame: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Each protocol's runs with loss paired with its own runs without loss at the same
    setting (team size, bit rate) and run index: what the loss alone costs it. The rows are
    :func:`paired_table`'s, ``loss`` the lossy side's; the ideal channel, which ignores
    loss, is left out, and a protocol without loss-free runs gives no rows."""
    parts = []
    for _, runs in frame[frame["protocol"] != "ideal"].groupby("protocol", sort=False):
        lossless = runs[runs["loss"] == 0]
        lossy = runs[runs["loss"] > 0]
        if len(lossless) and len(lossy):
            parts.append(paired_table(lossy, reference="(lossless)", seed=seed,
                                      reference_runs=lossless.drop(columns="loss")))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def run_folders(folder, groups) -> list[tuple[str, int, object]]:
    """``(group, run, path)`` of the run folders in ``folder`` named ``GROUP_RUN`` (e.g.
    ``round_robin_3``) whose group is one of ``groups`` and that hold an event log."""
    import re
    from pathlib import Path

    out = []
    for sub in sorted(Path(folder).iterdir()):
        m = re.fullmatch(r"(.+)_(\d+)", sub.name)
        if m and m.group(1) in groups and (sub / "events.parquet").is_file():
            out.append((m.group(1), int(m.group(2)), sub))
    return out


def pair_arguments(doc: str, prefix: str, argv=None):
    """The command line of a paired-log script: ``FOLDER --protocols A,B --prefix X``;
    returns (folder, (A, B), prefix). ``doc``'s first line is the description."""
    import argparse
    from pathlib import Path

    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("folder", type=Path)
    p.add_argument("--protocols", default="round_robin,ideal")
    p.add_argument("--prefix", default=prefix)
    args = p.parse_args(argv)
    return args.folder, tuple(args.protocols.split(",")), args.prefix


def paired_medians_markdown(rows: pd.DataFrame, columns: tuple[str, str],
                            labels: dict[str, str], prefix: str,
                            minus: tuple[str, str] | None = None,
                            ci_seed: int | None = None) -> list[str]:
    """A numbered Markdown table of per-run metrics of two paired groups.

    ``rows``: one row per (``group``, ``run``) with the metric columns of ``labels``.
    Each table row gives the metric's median in both ``columns`` (groups) over the runs
    present in both, the median paired difference ``minus[0] - minus[1]`` (default:
    ``columns[0] - columns[1]``) and how many pairs' differences are above and below
    zero. A run with a missing metric (e.g. one that never converged) leaves its pair
    out. The first line names the pairs. ``ci_seed``: also the percentile bootstrap 95 %
    interval of the median paired difference (``missionsim.analysis.censored``, resampling
    the pairs, this seed). With more than two ``columns`` the table is
    :func:`levels_markdown`'s.
    """
    if len(columns) > 2:
        return levels_markdown(rows, columns, labels, prefix)
    a, b = columns
    x_name, y_name = minus or columns
    wide = rows.pivot(index="run", columns="group")
    pairs = wide.dropna(how="any").index
    rng = None if ci_seed is None else np.random.default_rng(ci_seed)
    lines = [f"{len(pairs)} paired runs ({x_name} - {y_name}): "
             f"{', '.join(str(r) for r in pairs)}", "",
             f"| row | metric | {a} (median) | {b} (median) | median paired difference"
             f"{'' if rng is None else ' [95 % CI]'} | pairs above / below zero |",
             "|---|---|---|---|---|---|"]
    for i, (m, label) in enumerate((k, v) for k, v in labels.items() if k in rows):
        col = wide[m].loc[pairs]
        diff = col[x_name] - col[y_name]
        ci = "" if rng is None else " [{:+.4g}, {:+.4g}]".format(
            *bootstrap_median_ci(diff, rng))
        lines.append(f"| {prefix}{i + 1} | {label} | {col[a].median():.4g} | "
                     f"{col[b].median():.4g} | {diff.median():+.4g}{ci} | "
                     f"{int((diff > 0).sum())} / {int((diff < 0).sum())} |")
    return lines


def levels_markdown(rows: pd.DataFrame, columns, labels: dict[str, str],
                    prefix: str) -> list[str]:
    """A numbered Markdown table of per-run metrics of several paired groups (e.g. the
    delivery levels of a thinned channel): one row per metric of ``labels``, one column
    per group of ``columns`` (in that order) holding the metric's median over the runs
    present in every group, and Kendall's tau of the group medians against the column
    order (+1: the metric rises from the first group to the last at every step, -1: it
    falls). A run with a missing metric leaves the run out of that metric's row."""
    from scipy.stats import kendalltau

    wide = rows.pivot(index="run", columns="group")
    groups = list(columns)
    lines = [f"groups in order: {', '.join(groups)}; runs present in every group: "
             f"{len(wide.dropna(how='any').index)}", "",
             "| row | metric | " + " | ".join(groups) + " | Kendall's tau with the order | runs |",
             "|---" * (len(groups) + 4) + "|"]
    for i, (m, label) in enumerate((k, v) for k, v in labels.items() if k in rows):
        col = wide[m][groups].dropna(how="any")
        meds = [float(col[g].median()) for g in groups]
        tau = kendalltau(range(len(groups)), meds).statistic if len(col) else math.nan
        lines.append(f"| {prefix}{i + 1} | {label} | " + " | ".join(f"{v:.4g}" for v in meds)
                     + f" | {tau:+.2f} | {len(col)} |")
    return lines
