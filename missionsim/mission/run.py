"""Run one mission and summarise it.

``simulate_mission(scenario, run, recorder)`` is a plain module-level function of picklable
inputs with no global state, so a pool of worker processes (or Dask) can call it; the
same ``(scenario, run)`` always gives the same event table.
"""

from __future__ import annotations

import math

from missionsim.mission.build import build_mission
from missionsim.mission.reach import detection_limit, too_late
from missionsim.mission.vehicle import COOPERATIVE


def simulate_mission(scenario, run: int = 0, recorder=None, *, planner=None,
                     progress=None) -> dict:
    """Simulate run ``run`` of ``scenario`` (``model: mission``); returns the summary.

    Summary keys: ``converged``, ``reason`` (why not, else ""), ``t_first_detection_s``,
    ``t_all_cooperative_s``, ``t_converged_s`` (NaN when it did not happen), ``updates``
    (update rounds: cycles in which at least one vehicle updated), ``vehicle_updates``,
    ``bytes_on_air``, ``broadcasts``, ``receptions``, ``losses``, ``collisions``,
    ``info_age_mean_s`` (mean over updates of the mean age of the Optdata readings each
    used), ``info_age_max_s``, ``manoeuvres`` (steps planned), ``planner_failures``
    (plans that did not converge), ``fallbacks`` (plans replaced under
    ``mission.planner_fallback``), ``clipped_steps`` (step targets clipped into the
    water), ``bounded_steps`` (steps solved within the water box with a bound active,
    ``mission.step_bounds: solve``), ``yielded_steps`` (steps changed to keep apart,
    ``mission.avoidance``; 0 without it), ``near_misses`` (``mission.min_separation_m``) and
    ``min_separation_m`` (the smallest true distance between two alive vehicles at any cycle's end),
    ``close_approaches`` and ``min_approach_m`` (with ``mission.min_separation_m``: the
    passages of two alive vehicles below it and the smallest distance of any of them, in
    continuous time, ``missionsim.mission.separation``; NaN when there was none, and 0
    and NaN without the limit),
    ``refused_fits`` and ``reacquisitions`` (``mission.recovery``),
    ``failed_vehicles``, ``cooperative_vehicles``, ``t_end_s``, ``t_after_detection_s``
    and ``far_after_detection_m`` (the first cycle end at or after the first detection,
    else the run's end, and the farthest true distance from the source then of the
    vehicles alive at the end: ``reach.Gathering.too_late``'s inputs, NaN without a
    detection or a survivor),
    ``team_size``,
    ``modem_energy_j``, ``modem_tx_energy_j`` and ``propulsion_energy_j`` (team totals, J).

    ``progress``, if given, is called now and then with the simulated time (s); it only
    watches the event loop (the events and their order are the same with and without it).
    """
    if recorder is None:
        from missionsim.log import Recorder

        recorder = Recorder(run)
    ctx = build_mission(scenario, run, recorder, planner)
    t_max = float(scenario.stop.max_time_s)
    stop = ctx.env.timeout(t_max)
    if progress is not None:
        _report_time(ctx.env, progress)
    ctx.env.run(until=ctx.done | stop)
    for v in ctx.vehicles:  # samples queued up to the end instant
        v.advance(ctx.env.now)
    mon = ctx.monitor
    mon.close(float(ctx.env.now))
    mon.note_end(float(ctx.env.now))
    enc = mon.encounters
    if not ctx.done.triggered:
        mon.reason = f"time limit ({t_max:g} s) reached before all vehicles were within " \
                     f"{scenario.stop.radius_m:g} m of the source"
    if mon.reason and math.isnan(mon.t_first_detection_s):
        limit = detection_limit(scenario, run)  # a limit of the scenario, or bad luck
        mon.reason += "; the source was never detected" + (f": {limit}" if limit else "")
    gathering = mon.gathering()   # None when every vehicle failed: lost, not late
    if mon.reason and not math.isnan(mon.t_first_detection_s):
        mon.reason += too_late(scenario, gathering, float(ctx.env.now))
    stats = ctx.channel.stats
    energy = _account_energy(ctx)
    return {
        "converged": not math.isnan(mon.t_converged_s),
        "reason": mon.reason,
        "t_first_detection_s": mon.t_first_detection_s,
        "t_all_cooperative_s": mon.t_all_cooperative_s,
        "t_converged_s": mon.t_converged_s,
        "t_end_s": float(ctx.env.now),
        "t_after_detection_s": math.nan if gathering is None else gathering[0],
        "far_after_detection_m": math.nan if gathering is None else gathering[1],
        "updates": mon.rounds,
        "vehicle_updates": mon.vehicle_updates,
        "bytes_on_air": int(stats["bytes_on_air"]),
        "broadcasts": int(stats["broadcasts"]),
        "receptions": int(stats["receptions"]),
        "losses": int(stats["losses"]),
        "collisions": int(stats["collisions"]),
        "modem_energy_j": sum(e["modem_j"] for e in energy.values()),
        "modem_tx_energy_j": sum(e["tx_j"] for e in energy.values()),
        "propulsion_energy_j": sum(e["propulsion_j"] for e in energy.values()),
        "info_age_mean_s": sum(mon.ages) / len(mon.ages) if mon.ages else math.nan,
        "info_age_max_s": mon.max_age_s,
        "manoeuvres": mon.manoeuvres,
        "planner_failures": mon.planner_failures,
        "fallbacks": mon.fallbacks,
        "clipped_steps": mon.clipped_steps,
        "bounded_steps": mon.bounded_steps,
        "yielded_steps": mon.yielded_steps,
        "near_misses": mon.near_misses,
        "min_separation_m": (mon.min_separation_m if math.isfinite(mon.min_separation_m)
                             else math.nan),
        "close_approaches": 0 if enc is None else enc.count,
        "min_approach_m": math.nan if enc is None or not math.isfinite(enc.min_m) else enc.min_m,
        "refused_fits": mon.refused_fits,
        "reacquisitions": mon.reacquisitions,
        "failed_vehicles": [v.id for v in ctx.vehicles if not v.alive],
        "cooperative_vehicles": sum(v.phase == COOPERATIVE for v in ctx.vehicles),
        "team_size": len(ctx.vehicles),
        "run": int(run),
        "seed": int(scenario.seed),
    }


def _report_time(env, progress, every: int = 2000) -> None:
    """Call ``progress(env.now)`` every ``every`` events that ``env.run`` processes (by
    wrapping this environment's ``step``; nothing is scheduled)."""
    step = env.step
    count = 0

    def counted():
        nonlocal count
        step()
        count += 1
        if count % every == 0:
            progress(env.now)

    env.step = counted


def _account_energy(ctx) -> dict[int, dict[str, float]]:
    """Each vehicle's modem energy by state (``Channel.energy``) and propulsion energy
    (``Vehicle.propulsion_energy_j``) at the end of the run, recorded as one ``energy``
    event per vehicle (fields ``tx_s``, ``rx_s``, ``idle_s``, ``tx_j``, ``rx_j``,
    ``idle_j``, ``modem_j``, ``propulsion_j``). A failed vehicle's account (modem and
    propulsion) ends at its failure, and its event carries that time."""
    t_end = float(ctx.env.now)
    ends = {v.id: min(t_end, v.t_fail_s) for v in ctx.vehicles}
    energy = ctx.channel.energy(t_end, ends)
    for v in ctx.vehicles:
        acc = energy[v.id]
        acc["propulsion_j"] = v.propulsion_energy_j(ends[v.id])
        ctx.recorder.emit(ends[v.id], v.id, "energy", **acc)
    return energy
