"""The numbered tables of docs/latency_study.md, printed as Markdown from the study folders.

    python analysis/latency_tables.py dose DIR --prefix D       # missionsim study dose
    python analysis/latency_tables.py latency DIR --prefix S    # missionsim study latency

Every row gets an id (``D1``, ``D2``, ...) that the claims in the docs cite. Convergence is
``converged / runs`` with its 95 % Wilson interval; times are medians over every run, a run
that did not converge counted at its time limit (``missionsim.analysis.censored``), with
their bootstrap 95 % intervals; energies are per-run team totals (J), medians.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def _rule(ttl) -> str:
    return "off" if pd.isna(ttl) else f"on ({ttl:g} s)"


def dose_rows(folder: Path, prefix: str) -> list[str]:
    pts = pd.read_csv(folder / "dose_response.csv")
    lines = ["| row | staleness rule | d (s) | converged (95 % CI) | median time (s) | "
             "95 % CI (s) | median info age (s) | modem energy (J) | propulsion energy (J) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for i, r in enumerate(pts.itertuples(), 1):
        lines.append(
            f"| {prefix}{i} | {_rule(r.ttl_s)} | {r.delay_s:g} | {r.converged} / {r.runs} "
            f"({r.converged_lo:.2f}-{r.converged_hi:.2f}) | {r.t_median_s:.1f} | "
            f"{r.t_ci_low_s:.1f}-{r.t_ci_high_s:.1f} | {r.info_age_median_s:.1f} | "
            f"{r.modem_energy_median_j:,.0f} | {r.propulsion_energy_median_j:,.0f} |")
    fits = pd.read_csv(folder / "fit.csv")
    lines += ["", "| row | staleness rule | runs in the fit | intercept (s) | slope (s per s "
              "of age) | slope 95 % CI | Spearman |", "|---|---|---|---|---|---|---|"]
    for i, f in enumerate(fits.itertuples(), 1):
        lines.append(f"| {prefix}F{i} | {_rule(f.ttl_s)} | {f.runs} | {f.intercept_s:.0f} | "
                     f"{f.slope_s_per_s:.2f} | {f.slope_ci_low:.2f}-{f.slope_ci_high:.2f} | "
                     f"{f.spearman:.2f} |")
    return lines


def latency_rows(folder: Path, prefix: str) -> list[str]:
    t = pd.read_csv(folder / "summary.csv")
    keys = [k for k in ("protocol", "team_size", "bitrate_bps", "loss") if k in t]
    head = " | ".join(keys)
    lines = [f"| row | {head} | converged (95 % CI) | median time (s) | 95 % CI (s) | "
             "median info age (s) | median energy (J) [95 % CI] | modem (J) | "
             "propulsion (J) | detection to convergence (s) |",
             "|---" * (len(keys) + 9) + "|"]
    for i, r in enumerate(t.itertuples(), 1):
        k = round(r.converged_frac * r.runs)
        vals = " | ".join(f"{getattr(r, c):g}" if not isinstance(getattr(r, c), str)
                          else getattr(r, c) for c in keys)
        lines.append(
            f"| {prefix}{i} | {vals} | {k} / {r.runs} ({r.converged_lo:.2f}-"
            f"{r.converged_hi:.2f}) | {r.t_censored_median_s:.1f} | {r.t_censored_lo_s:.1f}-"
            f"{r.t_censored_hi_s:.1f} | {r.info_age_mean_s_median:.1f} | "
            f"{r.energy_j_median:,.0f} [{r.energy_j_lo:,.0f}-{r.energy_j_hi:,.0f}] | "
            f"{r.modem_energy_j_median:,.0f} | {r.propulsion_energy_j_median:,.0f} | "
            f"{r.t_search_to_converged_s_median:.1f} |")
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("kind", choices=("dose", "latency"))
    p.add_argument("folder", type=Path)
    p.add_argument("--prefix", default="R")
    args = p.parse_args(argv)
    rows = (dose_rows if args.kind == "dose" else latency_rows)(args.folder, args.prefix)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
