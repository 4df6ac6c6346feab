"""``missionsim reproduce chapter8``: DPIP manoeuvres inside the cooperative search (Ch. VIII).

The thesis integrated DPIP into the cooperative search and found the robot's motion
"exactly matched the motion of the particles": from each corner of the pool (VIII.B,
Figs. 39-42) and in the surround configuration 8 m from the origin under 30 deg heading
error, +-0.1 m position error in x and y, and 10 % sensor noise (VIII.C, Figs. 43-46).

Here every run of the bundled ``scenarios/thesis/chapter8_surround_dpip.yaml`` (the SimPy
mission, the light, the DPIP planner with tf by the integration-time rule) is repeated on
the same seed and run index with the straight-line planner (the "particle": turn on the
spot, swim straight to the step's target). Both runs draw the same start positions,
position fixes, heading errors and sensor noise (``missionsim.rng`` streams per vehicle),
so they differ only through the planner.

**Path agreement** (the thesis's "the paths coincide"): for every vehicle that flies DPIP
and every update index k it made in both runs, the vehicle's *true* position after update
k: where its k-th manoeuvre ended (``manoeuvre_end``), or, for an update with no
manoeuvre (a zero step, a ``hold`` fallback), its true position at that update's fix. The
agreement is the distance between the DPIP run's and the straight run's position, per
(vehicle, k); the CSV gives its max and mean, and the max of its horizontal and vertical
parts.

The "from each corner" check (Figs. 39-42) starts the team of 10 within 1 m of a point
1 m inside each pool corner at the light's depth. The whole team flies DPIP in every
case, the corners included (the thesis simulated one robot among the particles "to
reduce computational time"; ``mission.planner_vehicles: [0]`` would do that here), and
every vehicle is compared with its straight-line twin. :data:`RUNS` runs a case.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from missionsim import bundled
from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission

SCENARIO = bundled.path("thesis/chapter8_surround_dpip.yaml")

#: The thesis's four robustness conditions (VIII.C), as dotted scenario overrides.
CONDITIONS: dict[str, dict] = {
    "no_error": {},
    "heading_30deg": {"errors.heading_deg": 30.0},
    "position_0.1m_xy": {"errors.position_m": 0.1, "errors.position_axes": "xy"},
    "noise_10pct": {"errors.sensor_noise_pct": 10.0},
}

#: Figs. 39-42: (x, y) of each corner's cluster centre (1 m inside the 50 x 50 m pool).
CORNERS: dict[str, tuple[float, float]] = {
    "top_right": (24.0, 24.0), "top_left": (-24.0, 24.0),
    "bottom_right": (24.0, -24.0), "bottom_left": (-24.0, -24.0),
}

PLANNERS = ("dpip", "straight")
THESIS_RADIUS_M = 5.0
#: runs per case and planner (the thesis ran 10 "for consistency")
RUNS = 20

COLUMNS = ["case", "planner", "run", "converged", "t_converged_s", "t_within_5m_s",
           "updates", "manoeuvres", "plans", "plan_failures", "planner_failures", "fallbacks",
           "clipped_steps",
           "iterations_median", "iterations_max", "constraint_error_max", "min_u3_mps",
           "tf_1s", "tf_2s", "tf_3s", "agreement_max_m", "agreement_mean_m",
           "agreement_xy_max_m", "agreement_z_max_m", "agreement_pairs", "wall_s"]


# ------------------------------------------------------------------ scenarios

def base_document(path: str | Path = SCENARIO) -> dict:
    """The raw scenario document the cases are built from."""
    return scenarios.load_raw(path)[0]


def case_scenario(raw: dict, overrides: dict, planner: str):
    """The scenario of one case flown by ``planner`` (dotted overrides applied)."""
    return scenarios.validate(scenarios.with_overrides(raw, {**overrides,
                                                             "mission.planner": planner}))


def corner_overrides(corner: str, depth_m: float) -> dict:
    x, y = CORNERS[corner]
    return {"team.start": {"kind": "corner", "center_m": [x, y, depth_m], "radius_m": 1.0}}


def run_mission(scenario, run: int) -> tuple[dict, pd.DataFrame, float]:
    """(summary, event table, wall s) of run ``run``."""
    t0 = time.perf_counter()
    rec = Recorder(run)
    summary = simulate_mission(scenario, run, rec)
    return summary, rec.frame(), time.perf_counter() - t0


# ------------------------------------------------------------------ metrics

def positions_after_updates(events: pd.DataFrame) -> pd.DataFrame:
    """True position after each (vehicle, update): see the module docstring."""
    cols = ["true_x", "true_y", "true_z"]
    if "update" not in events:  # no update in the run
        return pd.DataFrame(columns=cols, index=pd.MultiIndex.from_arrays(
            [[], []], names=["vehicle", "update"]), dtype=float)
    up = events[events.event == "update"][["vehicle", "update", "t"]]
    fixes = events[events.event == "fix"][["vehicle", "t", "true_x", "true_y", "true_z"]]
    at_fix = up.merge(fixes, on=["vehicle", "t"], how="left")
    ends = events[events.event == "manoeuvre_end"][["vehicle", "update", "true_x", "true_y",
                                                    "true_z"]]
    out = at_fix.set_index(["vehicle", "update"])[["true_x", "true_y", "true_z"]]
    if len(ends):
        out.update(ends.set_index(["vehicle", "update"]))
    return out.astype(float)


def path_agreement(a: pd.DataFrame, b: pd.DataFrame, vehicles=None) -> dict:
    """Distances between the positions after each update of two runs (module docstring)."""
    pa, pb = positions_after_updates(a), positions_after_updates(b)
    both = pa.add_suffix("_a").join(pb.add_suffix("_b"), how="inner").dropna()
    if vehicles is not None:
        both = both[both.index.get_level_values("vehicle").isin(list(vehicles))]
    if not len(both):
        return {"agreement_max_m": math.nan, "agreement_mean_m": math.nan,
                "agreement_xy_max_m": math.nan, "agreement_z_max_m": math.nan,
                "agreement_pairs": 0}
    d = {ax: both[f"true_{ax}_a"].to_numpy() - both[f"true_{ax}_b"].to_numpy()
         for ax in "xyz"}
    dist = np.sqrt(d["x"] ** 2 + d["y"] ** 2 + d["z"] ** 2)
    return {"agreement_max_m": float(dist.max()), "agreement_mean_m": float(dist.mean()),
            "agreement_xy_max_m": float(np.hypot(d["x"], d["y"]).max()),
            "agreement_z_max_m": float(np.abs(d["z"]).max()),
            "agreement_pairs": int(len(dist))}


def plan_metrics(events: pd.DataFrame, planner: str, vehicles=None) -> dict:
    """The outcomes of ``planner``'s plans (``manoeuvre_start`` rows of the vehicles that
    fly it): count, failures, iterations, the largest final-constraint error of the
    converged plans, the least forward speed u3 of any plan, and how many got tf = 1/2/3 s."""
    m = events[events.event == "manoeuvre_start"]
    if vehicles is not None:
        m = m[m.vehicle.isin(list(vehicles))]
    m = m[m.planner == planner] if "planner" in m else m.iloc[:0]
    if not len(m):
        return {k: math.nan for k in ("iterations_median", "iterations_max",
                                      "constraint_error_max", "min_u3_mps")} | \
            {"plans": 0, "plan_failures": 0, "tf_1s": 0, "tf_2s": 0, "tf_3s": 0}
    ok = m[m.converged.astype(bool)]
    tf = m.tf_s.round(9) if planner == "dpip" else m.tf_s * math.nan  # the rule's tf only
    return {"plans": int(len(m)), "plan_failures": int(len(m) - len(ok)),
            "iterations_median": float(m.iterations.median()),
            "iterations_max": int(m.iterations.max()),
            "constraint_error_max": float(ok.constraint_error.max()) if len(ok) else math.nan,
            "min_u3_mps": float(m.min_u3_mps.min()),
            **{f"tf_{k}s": int((tf == k).sum()) if planner == "dpip" else None
               for k in (1, 2, 3)}}


def t_within(events: pd.DataFrame, source_m, radius_m: float = THESIS_RADIUS_M) -> float:
    """The first fix instant at which every vehicle's true position is within ``radius_m``
    of the source (the thesis's convergence criterion, II.C), NaN if never."""
    f = events[events.event == "fix"]
    if not len(f):
        return math.nan
    src = np.asarray(source_m, float)
    dist = np.sqrt((f.true_x - src[0]) ** 2 + (f.true_y - src[1]) ** 2
                   + (f.true_z - src[2]) ** 2)
    worst = dist.groupby(f.t).max()
    n = f.groupby("t").vehicle.nunique()
    ok = worst[(worst <= radius_m) & (n == n.max())]
    return float(ok.index.min()) if len(ok) else math.nan


def result_row(case: str, planner: str, run: int, summary: dict, events: pd.DataFrame,
               source_m, wall_s: float, vehicles=None) -> dict:
    conv = bool(summary["converged"])
    return {"case": case, "planner": planner, "run": run, "converged": conv,
            "t_converged_s": summary["t_converged_s"] if conv else math.nan,
            "t_within_5m_s": t_within(events, source_m),
            "updates": summary["updates"], "manoeuvres": summary["manoeuvres"],
            "planner_failures": summary["planner_failures"],
            "fallbacks": summary["fallbacks"], "clipped_steps": summary["clipped_steps"],
            **plan_metrics(events, planner, vehicles), "wall_s": wall_s}


# ------------------------------------------------------------------ the study

def run_case(raw: dict, case: str, overrides: dict, run: int, vehicles=None):
    """Both planners on one case and run: (rows, {planner: events})."""
    out, events = [], {}
    for planner in PLANNERS:
        sc = case_scenario(raw, overrides, planner)
        summary, ev, wall = run_mission(sc, run)
        events[planner] = ev
        out.append(result_row(case, planner, run, summary, ev, sc.source.position_m, wall,
                              vehicles))
    agreement = path_agreement(events["dpip"], events["straight"], vehicles)
    out[0].update(agreement)
    return out, events


def _task(raw: dict, case: str, overrides: dict, run: int, vehicles):
    rows, events = run_case(raw, case, overrides, run, vehicles)
    return case, run, rows, events if run == 0 else None


def reproduce(runs: int = RUNS, *, scenario: str | Path = SCENARIO, corners: bool = True,
              jobs: int = 1, progress=None) -> dict:
    """All cases: {'surround': DataFrame, 'corners': DataFrame, 'events': {(case, planner):
    events of run 0}, 'source_m': the light}. ``jobs`` > 1 runs the (case, run) pairs in
    worker processes; the tables do not depend on it (rows are put back in case, run order)."""
    raw = base_document(scenario)
    source = tuple(scenarios.validate(raw).source.position_m)
    cases = [(c, o, None) for c, o in CONDITIONS.items()]
    if corners:
        cases += [(f"corner_{c}", corner_overrides(c, source[-1]), None) for c in CORNERS]
    tasks = [(raw, c, o, run, v) for c, o, v in cases for run in range(runs)]
    done = {}
    for case, run, rows, events in _map(tasks, jobs):
        done[(case, run)] = (rows, events)
        if progress:
            progress(case, run)
    rows, corner_rows, events = [], [], {}
    for _, case, _, run, _ in tasks:
        got, ev = done[(case, run)]
        (corner_rows if case.startswith("corner_") else rows).extend(got)
        if ev is not None:
            events.update({(case, p): e for p, e in ev.items()})
    return {"surround": pd.DataFrame(rows, columns=COLUMNS),
            "corners": pd.DataFrame(corner_rows, columns=COLUMNS), "events": events,
            "source_m": source}


def _map(tasks, jobs: int):
    if jobs <= 1:
        for t in tasks:
            yield _task(*t)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_task, *t) for t in tasks]
        for f in as_completed(futures):
            yield f.result()
