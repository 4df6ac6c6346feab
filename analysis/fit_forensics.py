"""What each vehicle's fit saw: Optdata rebuilt from the event log, and the fit redone.

    python analysis/fit_forensics.py DIR --protocols round_robin,ideal --prefix FF
    python analysis/fit_forensics.py DIR --protocols ideal,ideal_q0.5,ideal_q0.125 --prefix FV

With more than two groups (e.g. the delivery levels of the thinned ideal channel) it
prints each metric's median per group and its trend over the groups' order
(``missionsim.analysis.paired.levels_markdown``).

``DIR`` holds ``missionsim run`` folders named ``GROUP_RUN`` (as for
``analysis/paired_mechanism.py``), each with its ``events.parquet`` (buffer rows logged)
and ``scenario.resolved.yaml``. For every vehicle the script replays the ``buffer_insert``
and ``buffer_evict`` rows of Optdata (a re-acquisition empties it) and so holds, at each
``update``, the rows that vehicle fitted. It checks the count against the update's
``n_readings`` and redoes the fit with the mission's own step
(``missionsim.search.subspace.subspace_steps`` under the scenario's ``search`` section,
the cap lifted for the minimiser). A fit whose Hessian needed repair has no minimum; the
mission then steps towards the best reading held instead (``mission.recovery.
indefinite_fit: best_reading``), so only the other fits are compared with the logged step.

Per run, over the updates more than 1 km from the source (true positions, used only here):

- ``agree``: the fraction of the fits with a minimum whose redone step equals the logged
  one within 1e-6 m (the replay's check; 1 means the rebuilt Optdata is the vehicle's);
- ``spread_m``: the median, over updates, of the mean distance of Optdata's rows from
  their centroid (how large a patch of water the fit sees);
- ``best_m``: the median distance from the vehicle to the best row it holds;
- ``own_held``: the median fraction of the held rows the vehicle took itself;
- ``no_min``: the fraction of fits without a minimum (the leash then steers the step);
- ``reach``: the median, over fits with a minimum, of the distance to the fitted minimiser
  over the true distance to the source (1: the fit puts the source where it is; small: it
  puts a minimum near the vehicle, and the capped step stops short once it is < 14 m);
- ``bias``: the median over updates of the mean of ``value / r^2 - 1`` over Optdata's rows,
  with r the distance from the row's believed position to the source (the objective is
  ``1/G = r^2`` exactly, so this is the rows' mean noise after Optdata's selection).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

FAR_M = 1000.0


def replay(tabs) -> list[dict]:
    """Each update's (vehicle, time, centre, logged step, count) and its Optdata rows."""
    if "buffer_insert" not in tabs or "update" not in tabs:
        raise ValueError("the log has no buffer_insert or update rows: run with "
                         "mission.log_buffers: true")
    parts = [tabs["buffer_insert"].assign(kind_=0), tabs["buffer_evict"].assign(kind_=1),
             tabs["update"].assign(kind_=2)]
    if "phase_switch" in tabs:
        parts.append(tabs["phase_switch"].assign(kind_=3))
    ev = pd.concat(parts, ignore_index=True)
    buf = ev["buffer"].astype(str).str.lower() if "buffer" in ev else ""
    ev = ev[(ev["kind_"] >= 2) | (buf == "optdata")].sort_values("t", kind="stable")
    held: dict[int, dict] = {}
    out = []
    for r in ev.itertuples():
        rows = held.setdefault(int(r.vehicle), {})
        if r.kind_ == 0:
            rows[(r.value, r.x, r.y, r.z)] = int(r.origin)
        elif r.kind_ == 1:
            rows.pop((r.value, r.x, r.y, r.z), None)
        elif r.kind_ == 3:
            if r.phase == "reacquire":
                rows.clear()
        else:
            a = np.array(list(rows), float).reshape(-1, 4)
            own = np.array([o == int(r.vehicle) for o in rows.values()], bool)
            out.append({"vehicle": int(r.vehicle), "n": len(a), "n_log": int(r.n_readings),
                        "rows": a, "own": own, "center": np.array([r.x, r.y, r.z]),
                        "step": np.array([r.step_x, r.step_y, r.step_z])})
    return out


def _steps(scenario):
    """The mission's step function: the subspace step when ``subspace_fit`` is on, else
    the Newton step (as ``missionsim.mission.update_batch`` chooses)."""
    from missionsim.search.cooperative import newton_step
    from missionsim.search.subspace import subspace_steps

    return subspace_steps if scenario.mission.recovery.subspace_fit else newton_step


def run_metrics(folder: Path, far_m: float = FAR_M) -> dict:
    """The metrics of one run folder (see the module docstring), over the updates more
    than ``far_m`` from the source."""
    from missionsim import api
    from missionsim.analysis.load import load_tables

    scenario = api.load(folder / "scenario.resolved.yaml")
    src = np.asarray(scenario.source.position_m, float)
    ups = [u for u in replay(load_tables(folder)) if u["n"] > 0]
    centers = np.array([u["center"] for u in ups])
    far = np.linalg.norm(centers - src, axis=1) > far_m
    ups, centers = [u for u, f in zip(ups, far, strict=True) if f], centers[far]
    if not ups:
        return {}
    m = max(u["n"] for u in ups)
    pts, vals = np.zeros((len(ups), m, 3)), np.zeros((len(ups), m))
    mask = np.zeros((len(ups), m), bool)
    for b, u in enumerate(ups):
        pts[b, :u["n"]], vals[b, :u["n"]], mask[b, :u["n"]] = u["rows"][:, 1:], \
            u["rows"][:, 0], True
    search, steps = scenario.search, _steps(scenario)
    capped = steps(pts, vals, centers, search, mask)
    free = steps(pts, vals, centers, search.model_copy(update={"max_step_m": 1e9}), mask)
    has_min = ~np.asarray(capped.repaired, bool)
    logged = np.array([u["step"] for u in ups])
    agree = np.linalg.norm(capped.step - logged, axis=1) < 1e-6
    dist = np.linalg.norm(src - centers, axis=1)
    spread, best, own, bias = [], [], [], []
    for u in ups:
        p = u["rows"][:, 1:]
        spread.append(np.linalg.norm(p - p.mean(axis=0), axis=1).mean())
        best.append(np.linalg.norm(p[np.argmin(u["rows"][:, 0])] - u["center"]))
        own.append(u["own"].mean())
        bias.append(np.mean(u["rows"][:, 0] / np.sum((p - src) ** 2, axis=1) - 1.0))
    reach = np.linalg.norm(free.step, axis=1)[has_min] / dist[has_min]
    return {"updates": len(ups),
            "agree": float(agree[has_min].mean()) if has_min.any() else np.nan,
            "counts_ok": float(np.mean([u["n"] == u["n_log"] for u in ups])),
            "spread_m": float(np.median(spread)), "best_m": float(np.median(best)),
            "own_held": float(np.median(own)), "no_min": float(1.0 - has_min.mean()),
            "reach": float(np.median(reach)) if len(reach) else np.nan,
            "bias": float(np.median(bias))}


LABELS = {"agree": "replayed fits whose step equals the logged one (fraction)",
          "spread_m": "Optdata's patch: mean distance of its rows from their centroid (m)",
          "best_m": "distance from the vehicle to the best row it holds (m)",
          "own_held": "held Optdata rows the vehicle took itself (fraction)",
          "no_min": "fits without a minimum, steered by the leash (fraction)",
          "reach": "fitted minimiser's distance over the true distance to the source",
          "bias": "Optdata rows' mean noise after selection (value / r^2 - 1)"}


def table(folder: Path, groups: tuple[str, str]) -> pd.DataFrame:
    from missionsim.analysis.paired import run_folders

    return pd.DataFrame([{"group": g, "run": r, **run_metrics(sub)}
                         for g, r, sub in run_folders(folder, groups)])


def main(argv=None) -> int:
    from missionsim.analysis.paired import pair_arguments, paired_medians_markdown

    folder, pair, prefix = pair_arguments(__doc__, "FF", argv)
    rows = table(folder, pair)
    bad = rows[rows["counts_ok"] < 1.0]
    if len(bad):
        print(f"warning: Optdata counts differ from the log in {len(bad)} runs")
    print("\n".join(paired_medians_markdown(rows.drop(columns=["counts_ok", "updates"]),
                                           pair, LABELS, prefix)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
