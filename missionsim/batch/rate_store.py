"""One folder of measured runs for a convergence rate: one file per run, written as it ends.

A *row* of a rate measurement is one scenario variant (a scenario file with overrides);
its folder holds ``row.json`` (the file, the overrides and the validated scenario's
digest) and, per finished run ``j``, ``runs/rJJJJJ.events.parquet`` (the rows the failure
classifier reads) then ``runs/rJJJJJ.json`` (the run's summary row, whether it ended
pinned, and the classifier's cause and evidence). Each file is written atomically and the
JSON last, so a run is either recorded whole or not at all: killing a measurement loses
only the runs in flight, and rerunning it computes only the runs without a JSON.

The pinned test is made on **every** run, converged or not: a vehicle is pinned when its
last ``PINNED_STEPS`` (10) updates were all clipped at the water box
(``missionsim.analysis.failures.pinned_vehicles``); so is the bounded test, the same with a
bound active in each of those steps solved within the box (``mission.step_bounds: solve``,
``failures.bounded_vehicles``). Records written before the bounded count existed have none
(``records`` gives them NaN).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from missionsim import io
from missionsim.analysis import failures

#: rows kept per run: what the classifier reads, and the convergence row
KEPT_EVENTS = (*failures.EVENTS, "convergence")
#: columns kept: the classifier's, and the steps asked (update) and flown (step_clipped)
KEPT_COLUMNS = (*failures.COLUMNS, "step_x", "step_y", "step_z")


@dataclass(frozen=True)
class RunTask:
    """Run ``run`` of ``scenario`` into the row folder ``folder`` (picklable)."""

    folder: str
    scenario: object
    run: int


def run_path(folder: str | Path, run: int, suffix: str = ".json") -> Path:
    return Path(folder) / "runs" / f"r{int(run):05d}{suffix}"


def measure(task: RunTask) -> dict:
    """Simulate one run, classify it and store it; returns its record."""
    from missionsim.events import kinds
    from missionsim.log import Recorder
    from missionsim.mission.run import simulate_mission

    sc = task.scenario
    start = time.perf_counter()
    # only the kept kinds are recorded: the others (receptions above all, N^2 a broadcast)
    # would be built into the table and dropped (a 29-AUV ocean run: 1.2 M rows, 43 s)
    recorder = Recorder(task.run, skip=frozenset(kinds()) - set(KEPT_EVENTS))
    summary = dict(simulate_mission(sc, task.run, recorder))
    wall_s = time.perf_counter() - start
    events = recorder.frame()
    events = events[[c for c in KEPT_COLUMNS if c in events.columns]]
    io.write_parquet(run_path(task.folder, task.run, ".events.parquet"),
                     events.reset_index(drop=True))
    record = {"run": int(task.run), "summary": summary, "wall_time_s": wall_s,
              **evidence(summary, events, sc)}
    io.write_json(run_path(task.folder, task.run), record)
    return record


def measure_all(tasks, jobs: int, start: float, every: int | None = 20, what: str = "runs",
                on_each=None) -> int:
    """:func:`measure` every task of the iterable ``tasks`` on ``jobs`` worker processes
    (serially for one), as they end; a progress line on stderr every ``every`` runs (None:
    none), with the seconds since the monotonic time ``start``, and ``on_each(record)``
    after each run when given (a progress bar). Returns how many were measured."""
    import sys

    from missionsim.batch.executors import make_executor

    n = 0
    with make_executor("processes" if jobs > 1 else "serial", jobs) as ex:
        for rec in ex.imap_unordered(measure, tasks):
            n += 1
            if on_each is not None:
                on_each(rec)
            if every and n % every == 0:
                print(f"  {n} {what} measured ({time.monotonic() - start:.0f} s)",
                      file=sys.stderr, flush=True)
    return n


def evidence(summary: dict, events: pd.DataFrame, scenario) -> dict:
    """The pinned and bounded tests (every run) and the classifier's cause and evidence
    (failures)."""
    pinned = failures.pinned_vehicles(events)
    e = failures.classify_run(summary, events, scenario.source.position_m[: scenario.dims],
                              scenario.stop.radius_m, scenario.mission.cycle.cycle_s,
                              failures.gathering(scenario))
    return {"converged": bool(summary.get("converged")),
            "t_converged_s": summary.get("t_converged_s"),
            "pinned_vehicles": len(pinned), "blocked_vehicles": len(blocked(events, pinned)),
            "bounded_vehicles": len(failures.bounded_vehicles(events)),
            "cause": e.cause, "flags": list(e.flags),
            "end_distance_m": e.end_distance_m, "best_distance_m": e.best_distance_m,
            "end_age_s": e.end_age_s, "turn_age_s": e.turn_age_s,
            "fit_failed_share": e.fit_failed_share,
            "delivery_ratio": e.delivery_ratio, "never_cooperative": e.never_cooperative}


def blocked(events: pd.DataFrame, pinned: list[int],
            steps: int = failures.PINNED_STEPS) -> list[int]:
    """The pinned vehicles for which the wall took more than half of each of the last
    ``steps`` steps (``|flown| < |asked| / 2``; the others were sliding along it). Needs
    the ``step_*`` columns of the ``update`` and ``step_clipped`` rows."""
    if not pinned or "step_x" not in events.columns:
        return []
    xyz = [c for c in ("step_x", "step_y", "step_z") if c in events.columns]
    out = []
    for vid in pinned:
        mine = events[events.vehicle == vid]
        asked = mine[mine.event == "update"].set_index("update")[xyz]
        flown = mine[mine.event == "step_clipped"].set_index("update")[xyz]
        last = asked.index.sort_values()[-steps:]
        a2 = (asked.loc[last].fillna(0.0) ** 2).sum(axis=1).to_numpy()
        f2 = (flown.reindex(last).fillna(0.0) ** 2).sum(axis=1).to_numpy()
        if (f2 < 0.25 * a2).all():
            out.append(int(vid))
    return out


def check_row(folder: str | Path, digest: str | None) -> bool:
    """Whether ``folder`` holds a row; ValueError if it holds another row (another
    scenario digest) than the one of ``digest``."""
    folder = Path(folder)
    meta = folder / "row.json"
    if not meta.exists():
        return False
    old = json.loads(meta.read_text())
    if old.get("digest") != digest:
        raise ValueError(f"{folder}: holds another row (scenario digest "
                         f"{old.get('digest')} != {digest}; the "
                         "overrides or the code's defaults changed): use another --out")
    return True


def open_row(folder: str | Path, identity: dict) -> None:
    """Create the row folder, or check that it holds the same row (same digest)."""
    folder = Path(folder)
    if check_row(folder, identity.get("digest")):
        return
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    io.write_json(folder / "row.json", identity)


def done_runs(folder: str | Path) -> set[int]:
    """The run indices recorded whole in ``folder``."""
    return {int(p.name[1:6]) for p in (Path(folder) / "runs").glob("r*.json")}


def first_record(folder: str | Path, scenario=None) -> dict | None:
    """The flat record of the first recorded run of ``folder`` (as :func:`records` gives
    it), or None when no run is recorded yet."""
    rec = records(folder, scenario)
    return None if rec.empty else rec.iloc[0].to_dict()


def outcome(record: dict) -> dict:
    """What a check's report keeps of a flat record: converged and when, the pinned
    count, the classifier's cause (empty when converged) and flags, the end distance and
    the in-run wall time."""
    return {"converged": bool(record["converged"]), "t_converged_s": record["t_converged_s"],
            "pinned_vehicles": int(record["pinned_vehicles"]),
            "cause": "" if record["converged"] else record["cause"],
            "flags": record.get("flags", ""), "end_distance_m": record.get("end_distance_m"),
            "wall_time_s": record["wall_time_s"]}


def group_cells(group: pd.DataFrame) -> list[str]:
    """A report's cells for a group of outcomes: converged with its Wilson interval, the
    median time of the converged ones, the runs that ended pinned, the causes."""
    from missionsim.analysis.convergence import format_rate, rate_row

    r = rate_row(group.converged, group.t_converged_s)
    fails = group.loc[~group.converged]
    causes = ", ".join(f"{c} {k}" for c, k in fails.cause.value_counts().items()) or "-"
    t = f"{r['t_median_s']:g} s" if r["converged"] else "-"
    return [str(r["runs"]), format_rate(r), t, str(int((group.pinned_vehicles > 0).sum())),
            causes]


def records(folder: str | Path, scenario=None) -> pd.DataFrame:
    """One row per recorded run, sorted by run. With ``scenario``, the cause, flags and
    pinned count are recomputed from the kept events by the current classifier."""
    rows = []
    for p in sorted((Path(folder) / "runs").glob("r*.json")):
        rec = json.loads(p.read_text())
        if scenario is not None:
            ev = pd.read_parquet(run_path(folder, rec["run"], ".events.parquet"))
            rec.update(evidence(rec["summary"], ev, scenario))
        flat = {k: v for k, v in rec.items() if k != "summary"}
        flat["flags"] = ",".join(flat.get("flags") or [])
        rows.append(flat)
    cols = ["run", "converged", "t_converged_s", "pinned_vehicles", "cause", "flags",
            "wall_time_s"]
    frame = pd.DataFrame(rows, columns=None if rows else cols)
    if rows:
        frame["t_converged_s"] = pd.to_numeric(frame.t_converged_s, errors="coerce")
        frame = frame.sort_values("run", ignore_index=True)
    return frame
