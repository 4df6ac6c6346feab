"""Where the propulsion energy goes: the search phase against the cooperative phase.

    python analysis/energy_phases.py DIR --groups d0,d70 --prefix EP

``DIR`` holds one ``missionsim run`` folder per setting and run index, named
``GROUP_RUN`` (e.g. ``d0_3``, ``d70_3``). Per run, from the event log alone
(``missionsim.analysis.load.load_tables``):

- ``exhaustive_vs``: vehicle-seconds in the search (exhaustive) phase, each vehicle from 0
  to its first switch to cooperative (``phase_switch``), or to its account's end;
- ``coop_vs``: vehicle-seconds in the cooperative phase (from that switch to the end);
- ``coop_j``: propulsion energy of the cooperative manoeuvres, each a leg from the
  update's believed position to its target in ``duration_s`` at constant speed (the
  straight planner's leg), ``P(v) t`` with ``missionsim.vehicle.propulsion.drag_power_w``;
- ``total_j``: the team's propulsion energy (``energy`` rows); ``exhaustive_j`` = total
  minus cooperative, and ``exhaustive_w`` = exhaustive_j / exhaustive_vs, the mean power a
  searching vehicle draws;
- ``coop_speed_mps``: the median manoeuvre speed.

It prints the per-group medians and the median paired difference (second group minus
first) with its percentile bootstrap 95 % interval over the pairs (seed ``--seed``) as a
numbered Markdown table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd


def run_energy(folder: Path, diameter_m: float | None = None) -> dict:
    """The phase split of one run folder's propulsion energy (module docstring)."""
    from missionsim.analysis.load import load_tables
    from missionsim.vehicle.params import RANGER
    from missionsim.vehicle.propulsion import drag_power_w

    d = RANGER.diameter_m if diameter_m is None else diameter_m
    tabs = load_tables(folder)
    energy = tabs["energy"].set_index("vehicle")
    end = energy["t"]
    switch = tabs["phase_switch"]
    coop = switch[switch["phase"] == "cooperative"].groupby("vehicle")["t"].min()
    t_switch = coop.reindex(end.index).fillna(end).clip(upper=end)
    out = {"exhaustive_vs": float(t_switch.sum()), "coop_vs": float((end - t_switch).sum()),
           "total_j": float(energy["propulsion_j"].sum())}
    man = tabs.get("manoeuvre_start")
    if man is not None and len(man):
        upd = tabs["update"][["vehicle", "update", "x", "y", "z"]]
        legs = man.merge(upd, on=["vehicle", "update"], how="left")
        dist = np.linalg.norm(legs[["target_x", "target_y", "target_z"]].to_numpy(float) -
                              legs[["x", "y", "z"]].to_numpy(float), axis=1)
        dur = legs["duration_s"].to_numpy(float)
        speed = np.where(dur > 0, dist / dur, 0.0)
        out["coop_j"] = float(np.nansum(drag_power_w(speed, d) * dur))
        out["coop_speed_mps"] = float(np.nanmedian(speed))
    else:
        out["coop_j"], out["coop_speed_mps"] = 0.0, np.nan
    out["exhaustive_j"] = out["total_j"] - out["coop_j"]
    out["exhaustive_w"] = out["exhaustive_j"] / out["exhaustive_vs"] \
        if out["exhaustive_vs"] > 0 else np.nan
    return out


LABELS = {"total_j": "team propulsion energy (J)",
          "exhaustive_vs": "vehicle-seconds searching (exhaustive phase)",
          "coop_vs": "vehicle-seconds cooperative",
          "exhaustive_j": "propulsion energy while searching (J)",
          "coop_j": "propulsion energy of the cooperative manoeuvres (J)",
          "exhaustive_w": "mean power of a searching vehicle (W)",
          "coop_speed_mps": "median manoeuvre speed (m/s)"}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder", type=Path)
    p.add_argument("--groups", default="d0,d70")
    p.add_argument("--prefix", default="EP")
    p.add_argument("--seed", type=int, default=0, help="the bootstrap's seed (default 0)")
    args = p.parse_args(argv)
    from missionsim.analysis.paired import paired_medians_markdown, run_folders

    a, b = args.groups.split(",")
    rows = pd.DataFrame([{"group": g, "run": r, **run_energy(sub)}
                         for g, r, sub in run_folders(args.folder, (a, b))])
    print("\n".join(paired_medians_markdown(rows, (a, b), LABELS, args.prefix,
                                           minus=(b, a), ci_seed=args.seed)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
