"""Why a mission did not converge: one cause per run, read from its event log and summary.

The classifier uses only what a run writes: the ``summary`` (``missionsim.mission``'s
summary keys: ``converged``, ``reason``, ``t_first_detection_s``, ``failed_vehicles``, ...)
and the run's event table (``fix``, ``update``, ``step_clipped``, ``phase_switch``,
``broadcast_start``, ``reception``, ``failure``, ``convergence`` rows; sample and buffer
rows are not needed, so sweeps run with ``mission.log_samples: false`` can be classified).
The true positions on the ``fix`` rows are the analyst's view, never a vehicle's.

Evidence (:class:`Evidence`), computed per run (for a converged run only the pinned and
bounded counts, which are made on every run):

- ``pinned_vehicles``: alive vehicles whose last ``PINNED_STEPS`` (10) updates were all
  clipped at the water box (``step_clipped`` rows with those update numbers) with no
  re-acquisition among them (a ``phase_switch`` to ``reacquire`` at or after the first of
  them means the vehicle left the wall: its last steps did not all push into it);
- ``bounded_vehicles``: the same with a bound active in each of the last 10 steps
  (``step_bounded`` rows, ``mission.step_bounds: solve``: the step solved within the water
  box, nothing cut). Logged beside ``pinned``, never merged into it: a vehicle holding on
  the seabed clearance above a beacon is bounded, and so is one a stale fit keeps against
  a wall, which the classifier then tells apart by the fit's age and the team's distance;
- ``end_distance_m`` / ``best_distance_m``: the farthest alive vehicle's true distance from
  the source at the last fix, and the smallest such team distance over the run;
- ``end_age_s``: the mean ``age_mean_s`` of the last ``TAIL`` (10 %) of updates (how old
  the readings were that the last steps were fitted on);
- ``turn_age_s``: the ``age_mean_s`` of the vehicle that ended farthest from the source
  (the one ``end_distance_m`` measures) at the team's best approach (its last update at
  or before the fix of ``best_distance_m``): how old the readings of the fit that took
  it away were when the team turned;
- ``fit_failed_share``: the share of the last updates whose fit was not well posed
  (status other than ok or subspace: too few, ill-conditioned, or a fallback step; a fit
  well posed on the span of its readings, ``mission.recovery.subspace_fit``, is not a
  failed one);
- ``delivery_ratio``: receptions / (broadcasts x (team size - 1)), from the summary's
  channel counters (or, without them, from the ``broadcast_start`` / ``reception`` rows);
- ``never_cooperative``: alive vehicles that never switched to the cooperative phase.

Causes, the first that applies (``CAUSES`` in this order):

1. ``never_detected``: no positive reading in the whole run;
2. ``late_detection``: the first detection came too late for the team to gather in
   time, whatever the search did: at the first cycle end after it (the summary's
   ``t_after_detection_s``) the farthest vehicle still alive at the end
   (``far_after_detection_m``) could not have come within the radius by the run's last
   convergence check, at the fastest the mission moves a vehicle (the lanes' speed, one
   capped step a cycle, the current): the run's own rule, the one its reason uses
   (``missionsim.mission.reach.Gathering``), read from its summary; only when
   ``classify_run`` is given it (``classify_sweep`` and ``classify_folder`` give it),
   and never for a run whose vehicles all failed (``lost_vehicles``). A limit of the
   scenario (its time limit against its detection range and lanes), as
   ``never_detected`` may be;
3. ``lost_vehicles``: every vehicle failed, or a failure left the team without a
   vehicle that ever detected or received (no cooperative survivor);
4. ``never_cooperative``: an alive vehicle never switched phase;
5. ``channel_starvation``: fewer than ``STARVED_DELIVERY`` (10 %) of the possible
   receptions arrived;
6. ``degenerate_fit``: more than half of the last steps came from a fit that was not
   well posed (a fallback step on a rank-deficient or ill-conditioned quadratic);
7. ``stale_fit``: the last steps were fitted on readings older than ``STALE_CYCLES``
   (20) cycles on average (no new reading entered: the fit stopped changing) — and, if
   the team walked away, they were already that old when it turned away
   (``turn_age_s``): a cause comes before its effect; and not when the team was still
   closing in at the end (flag ``closing``: the farthest alive vehicle's distance fell by
   more than ``WALKED_FACTOR`` radii over the run's last ``TAIL`` of time and its last
   fix is the team's best approach of the whole run), since then
   the old rows are those of vehicles holding at the source, or a straggler's old but
   right ones, and the run is ``slow``;
8. ``walking_away``: the team ended more than ``WALKED_FACTOR`` (2x) the convergence
   radius farther from the source than its best approach (it was near, it left);
9. ``pinned``: some vehicle ends with its last 10 steps clipped at a boundary;
10. ``slow``: none of the above — the team was still closing in when the run stopped.

A run can show several (``Evidence.flags``); the table counts the first. The order goes
from cause to symptom: a degenerate or stale fit gives the same step cycle after cycle,
which walks the team away and then pins it at a wall. Walking away also makes a fit
stale: under the best-k rule a full Optdata admits no reading worse than those held, so
once a team has left the place of its best readings nothing enters and the fit's age
grows one second per second, whatever sent the team away. So a run that walked away
counts as a stale fit only when its readings were already ``STALE_CYCLES`` old at its best
approach; when they were fresher the fit was still taking readings when the team turned
away, and the cause is ``walking_away`` (its ``flags`` keep ``stale_fit``, the symptom).
The near ocean drop under the thesis's rules (SINR, 20 % loss, runs 9, 69, 75, 82) is such
a case: each team came within 48-160 m of the beacon on readings 69-184 s old (under the
200 s of 20 cycles), then vehicles whose fits had no minimum stepped straight away from
the beacon at the full 14 m cap while the others held at the clearance above it; the
readings were 11,000-12,500 s old at the end.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

CAUSES = ("never_detected", "late_detection", "lost_vehicles", "never_cooperative",
          "channel_starvation",
          "degenerate_fit", "stale_fit", "walking_away", "pinned", "slow")
PINNED_STEPS = 10
TAIL = 0.1
STARVED_DELIVERY = 0.1
WALKED_FACTOR = 2.0
STALE_CYCLES = 20.0
#: the rows and columns :func:`classify_sweep` reads (the channel counts come from the
#: summary's ``broadcasts`` and ``receptions``)
EVENTS = ("fix", "update", "step_clipped", "step_bounded", "phase_switch", "failure")
COLUMNS = ("point", "run", "t", "vehicle", "event", "true_x", "true_y", "true_z", "update",
           "status", "age_mean_s", "phase")
#: update statuses whose fit was well posed (``search.quadfit``: OK and SUBSPACE)
WELL_POSED = (0, 5)


@dataclass(frozen=True)
class Evidence:
    """What the log says about one run (see the module docstring)."""

    converged: bool
    cause: str  # "" when converged
    flags: tuple[str, ...] = ()
    pinned_vehicles: int = 0
    end_distance_m: float = math.nan
    best_distance_m: float = math.nan
    end_age_s: float = math.nan
    fit_failed_share: float = math.nan
    delivery_ratio: float = math.nan
    never_cooperative: int = 0
    bounded_vehicles: int = 0
    turn_age_s: float = math.nan
    extra: dict = field(default_factory=dict)


def pinned_vehicles(events: pd.DataFrame, steps: int = PINNED_STEPS) -> list[int]:
    """Alive vehicles whose last ``steps`` updates were all clipped at the water box, with
    no re-acquisition since the first of them."""
    return _last_steps_all(events, "step_clipped", steps)


def bounded_vehicles(events: pd.DataFrame, steps: int = PINNED_STEPS) -> list[int]:
    """Alive vehicles whose last ``steps`` updates all had a bound active in the step
    solved within the water box (``step_bounded``), with no re-acquisition since."""
    return _last_steps_all(events, "step_bounded", steps)


def _last_steps_all(events: pd.DataFrame, kind: str, steps: int) -> list[int]:
    if "event" not in events.columns:  # no rows at all
        return []
    upd = events[events.event == "update"]
    clipped = events[events.event == kind]
    failed = set(events.loc[events.event == "failure", "vehicle"].astype(int))
    switch = events[events.event == "phase_switch"]
    if "phase" in switch.columns:
        left = switch[switch.phase.astype(str) == "reacquire"]
    else:
        left = switch.iloc[:0]
    out = []
    for vid, rows in upd.groupby("vehicle"):
        if int(vid) in failed or len(rows) < steps:
            continue
        tail = rows.nlargest(steps, "update")
        last = set(tail["update"].astype(int))
        hit = set(clipped.loc[clipped.vehicle == vid, "update"].astype(int))
        if last <= hit and not (left.loc[left.vehicle == vid, "t"] >= tail.t.min()).any():
            out.append(int(vid))
    return out


def team_distance(events: pd.DataFrame, source_m) -> pd.Series:
    """The farthest alive vehicle's true distance from the source at each fix time."""
    fix = events[events.event == "fix"]
    if fix.empty:
        return pd.Series(dtype=float)
    src = np.asarray(source_m, float)
    true = fix[["true_x", "true_y", "true_z"]].to_numpy(float)[:, : len(src)]
    d = np.linalg.norm(true - src, axis=1)
    return pd.Series(d, index=fix.t.to_numpy()).groupby(level=0).max()


def gathering(scenario):
    """The scenario's late rule (``missionsim.mission.reach.Gathering.of``), built once a
    scenario and shared by every run classified under it."""
    from missionsim.mission.reach import Gathering  # the mission package is heavy

    return Gathering.of(scenario)


def late_detection(summary: Mapping, radius_m: float, gather) -> bool:
    """Whether the run's first detection came too late for the team to gather: the
    run's own rule (``missionsim.mission.reach.Gathering.too_late``, the one its reason
    uses) on the summary's ``t_after_detection_s`` and ``far_after_detection_m`` (NaN
    when no vehicle survived: a lost team is no late detection) and ``t_end_s``. False
    without ``gather`` or those keys (a summary written before they were)."""
    t, far, t_end = (summary.get(k) for k in ("t_after_detection_s",
                                               "far_after_detection_m", "t_end_s"))
    if gather is None or any(v is None or _isnan(v) for v in (t, far, t_end)):
        return False
    return gather.too_late(float(t), float(far), float(t_end), radius_m)


def classify_run(summary: Mapping, events: pd.DataFrame, source_m, radius_m: float,
                 cycle_s: float, gather=None) -> Evidence:
    """The cause (``CAUSES``) of one run's failure to converge, with its evidence. The
    pinned and bounded counts are made on every run, converged or not (a converged run
    has cause '' and only those two). ``gather`` (``reach.Gathering.of(scenario)``)
    enables ``late_detection``."""
    if bool(summary.get("converged")):
        return Evidence(True, "", pinned_vehicles=len(pinned_vehicles(events)),
                        bounded_vehicles=len(bounded_vehicles(events)))
    n = int(summary.get("team_size") or events.loc[events.vehicle >= 0, "vehicle"].nunique())
    failed = set(_as_list(summary.get("failed_vehicles")))
    alive = n - len(failed)
    upd = events[events.event == "update"]
    tail = upd[upd.t >= upd.t.max() - TAIL * (upd.t.max() - upd.t.min())] if len(upd) else upd
    end_age = float(tail.age_mean_s.mean()) if len(tail) else math.nan
    fit_failed = float((~tail.status.isin(WELL_POSED)).mean()) if len(tail) else math.nan
    switched = set(events.loc[events.event == "phase_switch", "vehicle"].astype(int))
    never_coop = len(set(range(n)) - failed - switched)
    broadcasts = summary.get("broadcasts")
    receptions = summary.get("receptions")
    if broadcasts is None or receptions is None:  # a summary without channel counters
        broadcasts = int((events.event == "broadcast_start").sum())
        receptions = int((events.event == "reception").sum())
    broadcasts, receptions = int(broadcasts), int(receptions)
    delivery = receptions / (broadcasts * (n - 1)) if broadcasts and n > 1 else math.nan
    pinned = pinned_vehicles(events)
    dist = team_distance(events, source_m)
    end_d = float(dist.iloc[-1]) if len(dist) else math.nan
    best_d = float(dist.min()) if len(dist) else math.nan
    turn_age = _turn_age(events, upd, source_m, float(dist.idxmin())) if len(dist) \
        else math.nan

    flags = []
    detected = not (summary.get("t_first_detection_s") is None
                    or _isnan(summary.get("t_first_detection_s")))
    if not detected:
        flags.append("never_detected")
    elif alive and late_detection(summary, radius_m, gather):
        flags.append("late_detection")
    if alive == 0 or (failed and not (switched - failed)):
        flags.append("lost_vehicles")
    if never_coop and detected:
        flags.append("never_cooperative")
    if delivery == delivery and delivery < STARVED_DELIVERY:
        flags.append("channel_starvation")
    if pinned:
        flags.append("pinned")
    if end_d > best_d + WALKED_FACTOR * radius_m:
        flags.append("walking_away")
    stale_s = STALE_CYCLES * cycle_s
    if end_age > stale_s:
        flags.append("stale_fit")
    closing_m = _closing_m(dist, TAIL)
    if closing_m > WALKED_FACTOR * radius_m and end_d <= best_d:
        flags.append("closing")
    if fit_failed > 0.5:
        flags.append("degenerate_fit")
    # walking away makes any fit stale: a cause only if it was stale when the team turned;
    # a team still closing in at the end was not led by a frozen fit (its old rows are
    # those of the vehicles holding at the source, or a straggler's right ones): slow
    effect = ("walking_away" in flags and not turn_age > stale_s) or "closing" in flags
    cause = next((c for c in CAUSES if c in flags and not (c == "stale_fit" and effect)),
                 "slow")
    if cause == "slow" and "slow" not in flags:
        flags.append("slow")
    return Evidence(False, cause, tuple(flags), len(pinned), end_d, best_d, end_age,
                    fit_failed, delivery, never_coop, len(bounded_vehicles(events)),
                    turn_age)


def _closing_m(dist: pd.Series, tail: float) -> float:
    """How far the farthest alive vehicle's distance fell over the run's last ``tail``
    share of time (``team_distance`` at the tail's start minus at the end; NaN without
    fixes): the team was still closing in when the run stopped when it is large."""
    if len(dist) < 2:
        return math.nan
    t = dist.index.to_numpy(float)
    start = t[-1] - tail * (t[-1] - t[0])
    return float(dist.iloc[int(np.searchsorted(t, start))] - dist.iloc[-1])


def _turn_age(events: pd.DataFrame, upd: pd.DataFrame, source_m, t: float) -> float:
    """``turn_age_s``: the ``age_mean_s`` of the last update at or before ``t`` of the
    vehicle farthest from the source at the last fix (NaN when it has none)."""
    fix = events[events.event == "fix"]
    last = fix[fix.t == fix.t.max()]
    src = np.asarray(source_m, float)
    true = last[["true_x", "true_y", "true_z"]].to_numpy(float)[:, : len(src)]
    far = int(last.vehicle.to_numpy()[int(np.argmax(np.linalg.norm(true - src, axis=1)))])
    before = upd[(upd.vehicle == far) & (upd.t <= t)]
    if before.empty:
        return math.nan
    return float(before.age_mean_s.iloc[before.t.to_numpy().argmax()])


def classify_sweep(sweep_dir: str | Path, scenario) -> pd.DataFrame:
    """One row per run of a ``missionsim sweep --events`` folder: its cause and evidence.

    ``scenario`` is the sweep's base scenario (for the source, the radius and the cycle;
    a sweep over those keys is not supported here). Runs that converged have cause ''.
    """
    sweep_dir = Path(sweep_dir)
    results = pd.read_parquet(sweep_dir / "results.parquet")
    parts = sorted((sweep_dir / "events").glob("*.parquet"))
    if not parts:
        raise FileNotFoundError(f"{sweep_dir}/events: no event tables (sweep with --events)")
    events = pd.concat([pd.read_parquet(p, columns=list(COLUMNS),
                                        filters=[("event", "in", list(EVENTS))])
                        for p in parts], ignore_index=True)
    groups = dict(tuple(events.groupby(["point", "run"])))
    src = scenario.source.position_m[: scenario.dims]
    gather = gathering(scenario)
    rows = []
    for _, summ in results.iterrows():
        ev = groups.get((summ["point"], summ["run"]), events.iloc[:0])
        e = classify_run(summ.to_dict(), ev, src, scenario.stop.radius_m,
                         scenario.mission.cycle.cycle_s, gather)
        rows.append({"point": summ["point"], "run": summ["run"], "converged": e.converged,
                     "cause": e.cause, "flags": ",".join(e.flags),
                     "pinned_vehicles": e.pinned_vehicles,
                     "bounded_vehicles": e.bounded_vehicles,
                     "end_distance_m": e.end_distance_m, "best_distance_m": e.best_distance_m,
                     "end_age_s": e.end_age_s, "turn_age_s": e.turn_age_s,
                     "fit_failed_share": e.fit_failed_share,
                     "delivery_ratio": e.delivery_ratio,
                     "never_cooperative": e.never_cooperative})
    return pd.DataFrame(rows)


def classify_folder(folder: str | Path, scenario) -> pd.DataFrame:
    """``classify_sweep`` for a sweep folder, or the same one-row table for a single
    ``missionsim run`` folder (``summary.json`` and ``events.parquet``)."""
    folder = Path(folder)
    if (folder / "results.parquet").exists():
        return classify_sweep(folder, scenario)
    if not (folder / "summary.json").exists():
        raise FileNotFoundError(f"{folder}: neither a sweep folder (results.parquet) nor a "
                                "run folder (summary.json)")
    summary = json.loads((folder / "summary.json").read_text())
    events = pd.read_parquet(folder / "events.parquet", filters=[("event", "in", list(EVENTS))])
    events = events[[c for c in COLUMNS if c in events.columns]]
    src = scenario.source.position_m[: scenario.dims]
    e = classify_run(summary, events, src, scenario.stop.radius_m,
                     scenario.mission.cycle.cycle_s, gathering(scenario))
    return pd.DataFrame([{"point": 0, "run": summary.get("run", 0), "converged": e.converged,
                          "cause": e.cause, "flags": ",".join(e.flags),
                          "pinned_vehicles": e.pinned_vehicles,
                          "bounded_vehicles": e.bounded_vehicles,
                          "end_distance_m": e.end_distance_m,
                          "best_distance_m": e.best_distance_m, "end_age_s": e.end_age_s,
                          "turn_age_s": e.turn_age_s,
                          "fit_failed_share": e.fit_failed_share,
                          "delivery_ratio": e.delivery_ratio,
                          "never_cooperative": e.never_cooperative}])


def cause_table(classified: pd.DataFrame, by: list[str] | None = None) -> pd.DataFrame:
    """Counts of each cause (columns ``CAUSES``) and of converged runs, with the runs
    that ended pinned (``pinned_runs``); one row, or one per group of the columns ``by``
    (e.g. a sweep's grid point)."""
    if by:
        parts = [cause_table(g).assign(**dict(zip(by, key if isinstance(key, tuple)
                                                  else (key,), strict=True)))
                 for key, g in classified.groupby(list(by), sort=True, dropna=False)]
        table = pd.concat(parts, ignore_index=True)
        return table[list(by) + [c for c in table.columns if c not in by]]
    counts = classified.loc[~classified.converged, "cause"].value_counts()
    row = {"runs": len(classified), "converged": int(classified.converged.sum()),
           "pinned_runs": int((classified.get("pinned_vehicles", pd.Series(dtype=int))
                                > 0).sum())}
    row.update({c: int(counts.get(c, 0)) for c in CAUSES})
    return pd.DataFrame([row])


def grid_columns(folder: str | Path) -> pd.DataFrame:
    """A sweep folder's ``point`` with the values of its grid keys (empty for a run)."""
    path = Path(folder) / "results.parquet"
    if not path.exists():
        return pd.DataFrame()
    res = pd.read_parquet(path)
    cols = list(res.columns)
    keys = cols[cols.index("point") + 1: cols.index("run")] if "run" in cols else []
    return res[["point"] + keys].drop_duplicates("point")


def _as_list(v) -> list:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return []
    return [int(x) for x in list(v)]


def _isnan(v) -> bool:
    try:
        return math.isnan(float(v))
    except (TypeError, ValueError):
        return False


def main(argv: list[str] | None = None) -> int:
    """``python -m missionsim.analysis.failures SCENARIO DIR [SCENARIO DIR ...]``: the cause
    table of each sweep (run with ``--events``) or run folder: one line per folder, or per
    grid point of a sweep over some keys."""
    import sys

    from missionsim.scenario import load

    args = sys.argv[1:] if argv is None else argv
    if not args or len(args) % 2:
        print("usage: python -m missionsim.analysis.failures SCENARIO DIR [...]",
              file=sys.stderr)
        return 2
    tables = []
    for sc, folder in zip(args[::2], args[1::2], strict=True):
        try:
            classified = classify_folder(folder, load(sc))
            grid = grid_columns(folder)
        except FileNotFoundError as exc:
            print(f"failures: {exc}", file=sys.stderr)
            return 2
        if len(grid.columns) > 1:  # one row per grid point, with its values
            classified = classified.merge(grid, on="point")
            t = cause_table(classified, list(grid.columns))
        else:
            t = cause_table(classified)
        t.insert(0, "sweep", folder)
        tables.append(t)
    print(pd.concat(tables, ignore_index=True).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
