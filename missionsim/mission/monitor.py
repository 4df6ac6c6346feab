"""The team's bookkeeping in one mission: detection, phases, updates, convergence, stopping."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from missionsim.comms.timing import LATE, timeout
from missionsim.mission.separation import Encounters, held_polyline, speed_bound
from missionsim.mission.vehicle import COOPERATIVE

if TYPE_CHECKING:
    from missionsim.mission.context import MissionContext


@dataclass
class Monitor:
    """Team-wide bookkeeping: detection, phases, updates, convergence, stopping."""

    ctx: MissionContext
    t_first_detection_s: float = math.nan
    t_all_cooperative_s: float = math.nan
    t_converged_s: float = math.nan
    rounds: int = 0
    vehicle_updates: int = 0
    ages: list[float] = field(default_factory=list)
    max_age_s: float = math.nan
    reason: str = ""
    manoeuvres: int = 0
    planner_failures: int = 0
    fallbacks: int = 0
    clipped_steps: int = 0
    bounded_steps: int = 0
    #: steps changed to keep apart (``mission.avoidance``)
    yielded_steps: int = 0
    near_misses: int = 0
    min_separation_m: float = math.inf
    refused_fits: int = 0
    reacquisitions: int = 0
    #: (time, {alive vehicle: true distance}) at the first cycle end at or after the
    #: first detection (noted when the detecting samples are buffered, which can be a
    #: cycle late), else at the run's end (``note_end``): the analyst's view of why a
    #: run detected too late (``gathering``)
    after_detection: tuple[float, dict[int, float]] | None = None
    #: passages of two vehicles below mission.min_separation_m in continuous time
    #: (``missionsim.mission.separation``); None when no limit is set
    encounters: Encounters | None = None
    _t_checked: float = 0.0
    _round_cycle: int = -1

    def __post_init__(self) -> None:
        limit = self.ctx.mission.min_separation_m
        if limit is not None:
            self.encounters = Encounters(limit)

    def on_plan(self, plan) -> None:
        """A step was planned (``missionsim.mission.manoeuvre.StepPlan``)."""
        self.manoeuvres += 1
        if not plan.primary.converged:
            self.planner_failures += 1
        if plan.fallback:
            self.fallbacks += 1

    def on_detection(self, vehicle, t: float) -> None:
        if math.isnan(self.t_first_detection_s):
            self.t_first_detection_s = t

    def on_update(self, vehicle, t: float, n_readings: int, age_mean_s: float,
                  age_max_s: float) -> None:
        """One vehicle update using ``n_readings`` rows of these mean and max ages."""
        self.vehicle_updates += 1
        cycle = int(math.floor(t / self.ctx.mission.cycle.cycle_s + 1e-9))
        if cycle != self._round_cycle:
            self._round_cycle = cycle
            self.rounds += 1
        if n_readings:
            self.ages.append(age_mean_s)
            m = age_max_s
            self.max_age_s = m if math.isnan(self.max_age_s) else max(self.max_age_s, m)

    def on_phase_switch(self, vehicle, t: float) -> None:
        """Phases are applied lazily (in time order per vehicle), so the team's time is
        computed from each vehicle's own switch time, not from the order of the calls."""
        self._check_all_cooperative()

    def on_failure(self, t: float) -> None:
        if self.encounters is not None and t > self._t_checked:
            self._trace_to_failure(t)
        self._check_all_cooperative()
        if not any(v.alive for v in self.ctx.vehicles):
            self.finish(t, "all vehicles failed")

    def _check_all_cooperative(self) -> None:
        """Every vehicle is cooperative or has failed: the latest of those moments."""
        vs = self.ctx.vehicles
        if not math.isnan(self.t_all_cooperative_s) or not any(v.alive for v in vs):
            return
        if all(v.phase == COOPERATIVE or not v.alive for v in vs):
            self.t_all_cooperative_s = max(
                v.t_switch_s if v.phase == COOPERATIVE and not (v.t_fail_s < v.t_switch_s)
                else v.t_fail_s for v in vs)

    def _separation(self, t: float, alive) -> None:
        """The smallest true distance between two alive vehicles at this cycle's end; with
        ``mission.min_separation_m``, a ``near_miss`` row per pair closer than that."""
        p = np.array([v.position(t) for v in alive])
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
        i, j = np.triu_indices(len(alive), 1)
        pair = d[i, j]
        self.min_separation_m = min(self.min_separation_m, float(pair.min()))
        limit = self.ctx.mission.min_separation_m
        if limit is None:
            return
        for k in np.flatnonzero(pair < limit).tolist():
            self.near_misses += 1
            self.ctx.recorder.emit(t, alive[i[k]].id, "near_miss", other=alive[j[k]].id,
                                   distance_m=float(pair[k]))
        self._encounters(t, alive, p)

    def _encounters(self, t: float, alive, here=None) -> None:
        """Every passage below the limit since the last check, in continuous time: a
        ``close_approach`` row per encounter as it ends (at its closest moment).

        NOTE (speed): only the vehicles of pairs that could have come within the limit
        are traced: at ``t`` (positions ``here``) a pair farther apart than the limit plus
        what both could travel since the last check (``separation.speed_bound``) cannot
        have, nor can a pair with no encounter under way."""
        t_a, self._t_checked = self._t_checked, t
        legs = {v.id: v.take_legs(t) for v in self.ctx.vehicles}
        enc = self.encounters
        if here is None:
            here = np.array([v.position(t) for v in alive])
        reach = np.array([speed_bound(legs[v.id]) for v in alive]) * (t - t_a)
        d = np.linalg.norm(here[:, None, :] - here[None, :, :], axis=-1)
        near = d < enc.limit + reach[:, None] + reach[None, :]
        np.fill_diagonal(near, False)
        self._end_failed()
        row = {v.id: k for k, v in enumerate(alive)}
        for a, b in enc.open:  # only alive pairs remain open
            near[row[a], row[b]] = True
        traced = np.flatnonzero(near.any(axis=1))
        if len(traced) > 1:  # one vehicle has no passage
            self._scan([alive[k] for k in traced], legs, t_a, t)

    def _scan(self, vehicles, legs, t_a: float, t: float) -> None:
        """The passages of ``vehicles`` over ``[t_a, t]`` along their held paths."""
        band = self.ctx.vehicle_view.depth_band
        paths = [held_polyline(legs[v.id], t_a, t, band) for v in vehicles]
        self._emit_encounters(self.encounters.scan([v.id for v in vehicles], paths, t_a, t))

    def _trace_to_failure(self, t: float) -> None:
        """A vehicle failed at ``t``: the passages since the last check are traced now,
        up to the failure, with every vehicle that worked until then (the next check
        follows working vehicles only), and the failed vehicle's end at ``t``."""
        t_a, self._t_checked = self._t_checked, t
        vs = self.ctx.vehicles
        legs = {v.id: v.take_legs(t) for v in vs}
        working = [v for v in vs if v.alive or v.t_fail_s >= t]
        if len(working) > 1:
            self._scan(working, legs, t_a, t)
        self._end_failed()

    def _end_failed(self) -> None:
        """The encounters under way of vehicles that have failed end at their failure."""
        failed = {v.id: v.t_fail_s for v in self.ctx.vehicles if not v.alive}
        if failed:
            self._emit_encounters(self.encounters.end_with(failed))

    def _emit_encounters(self, found) -> None:
        for i, j, t_in, t_out, d_min, t_min in found:
            self.ctx.recorder.emit(t_min, i, "close_approach", other=j, distance_m=d_min,
                                   t_in_s=t_in, t_out_s=t_out)

    def close(self, t: float) -> None:
        """The run ended at ``t``: the encounters still under way end there."""
        if self.encounters is None:
            return
        alive = [v for v in self.ctx.vehicles if v.alive]
        if t > self._t_checked and len(alive) > 1:
            self._encounters(t, alive)
        self._end_failed()
        self._emit_encounters(self.encounters.flush(t))

    def note_end(self, t: float) -> None:
        """The run ended at ``t``: a detection no cycle end noted is noted here."""
        if self.after_detection is None and not math.isnan(self.t_first_detection_s):
            src = np.asarray(self.ctx.source.position_m[: self.ctx.dims])
            self.after_detection = (t, {v.id: float(np.linalg.norm(v.position(t) - src))
                                        for v in self.ctx.vehicles if v.alive})

    def gathering(self) -> tuple[float, float] | None:
        """(when the first detection was noted, the farthest true distance from the
        source then of the vehicles alive now), or None without a detection or a vehicle
        alive (``reach.Gathering.too_late``)."""
        if self.after_detection is None:
            return None
        t, dist = self.after_detection
        alive = [dist[v.id] for v in self.ctx.vehicles if v.alive and v.id in dist]
        return (t, max(alive)) if alive else None

    def finish(self, t: float, reason: str) -> None:
        if not self.ctx.done.triggered:
            self.reason = reason
            self.ctx.done.succeed(t)

    def run(self):
        """At every cycle's end: convergence (all alive within radius) and the update limit."""
        ctx = self.ctx
        cyc_s = ctx.mission.cycle.cycle_s
        src = np.asarray(ctx.source.position_m[: ctx.dims])
        k = 1
        while True:
            delay = k * cyc_s - ctx.env.now
            yield timeout(ctx.env, delay, LATE)
            t = ctx.env.now
            alive = [v for v in ctx.vehicles if v.alive]
            dist = [float(np.linalg.norm(v.position(t) - src)) for v in alive]
            if self.after_detection is None and alive and t >= self.t_first_detection_s:
                self.after_detection = (t, {v.id: d for v, d in zip(alive, dist, strict=True)})
            if len(alive) > 1:
                self._separation(t, alive)
            if alive and max(dist) <= ctx.stop.radius_m:
                self.t_converged_s = t
                ctx.recorder.emit(t, -1, "convergence", max_distance_m=max(dist),
                                  vehicles=len(alive))
                self.finish(t, "")
                return
            if self.rounds >= ctx.stop.max_updates:
                self.finish(t, f"update limit ({ctx.stop.max_updates} update rounds) reached "
                               f"with the farthest vehicle {max(dist):.1f} m from the source")
                return
            k += 1
