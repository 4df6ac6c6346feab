"""Builds one mission: the SimPy environment, the vehicles, the channel, the protocol, faults.

Random streams (``missionsim.rng.RunStreams``): ``start`` for start positions; ``sensor``,
``position`` and ``heading`` each spawn one child generator per vehicle (so one vehicle's
draws never shift another's); ``channel`` and ``protocol`` go to the comms package.
"""

from __future__ import annotations

import numpy as np

from missionsim.comms.channel import Channel
from missionsim.comms.protocol_base import listens_to_data
from missionsim.comms.registry import make_protocol
from missionsim.mission.context import MissionContext
from missionsim.mission.vehicle import (
    EVICT_FIELDS,
    INSERT_FIELDS,
    SAMPLE_FIELDS,
    SCRATCH_FIELDS,
    Vehicle,
)
from missionsim.planning import PLANNERS, get_planner
from missionsim.rng import RunStreams
from missionsim.search.exhaustive import lawnmower_lanes
from missionsim.starts import start_positions


def _start_positions(scenario, rng) -> np.ndarray:
    team = scenario.team
    return np.asarray(start_positions(team.start, team.size, scenario.dims,
                                      scenario.source.position_m, rng), float)


def _area(scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    ex = scenario.mission.exhaustive
    pool = getattr(scenario, "pool", None)
    low = ex.low_m or (pool.low_m[:2] if pool is not None else None)
    high = ex.high_m or (pool.high_m[:2] if pool is not None else None)
    if low is None or high is None:
        raise ValueError("mission.exhaustive.low_m/high_m are needed when there is no pool")
    return tuple(low), tuple(high)


def _default_planner(mission):
    return PLANNERS.build(PLANNERS.options(mission.planner, mission.planner_options),
                          mission.planner)


def build_mission(scenario, run: int, recorder, planner=None) -> MissionContext:
    """The whole mission of run ``run``, ready for ``ctx.env.run(until=ctx.done)``."""
    mission = scenario.mission
    for event, names in (("sample", SAMPLE_FIELDS), ("buffer_insert", INSERT_FIELDS),
                         ("buffer_evict", EVICT_FIELDS), ("scratch_load", SCRATCH_FIELDS)):
        recorder.schema(event, names)
    ctx = MissionContext(scenario, run, recorder, planner or _default_planner(mission),
                         get_planner("straight"))
    streams = RunStreams(scenario.seed, run)
    starts = _start_positions(scenario, streams.start)
    n = len(starts)
    children = {p: getattr(streams, p).spawn(n) for p in ("sensor", "position", "heading")}
    low, high = ctx.vehicle_view.area = _area(scenario)
    for i, start in enumerate(starts):
        wp = lawnmower_lanes(start, i, n, mission.exhaustive, low, high)
        rngs = {p: children[p][i] for p in children}
        ctx.vehicles.append(Vehicle(i, ctx.vehicle_view, start, wp, rngs))
    bad = [v for v in mission.planner_vehicles or () if not 0 <= v < n]
    if bad:
        raise ValueError(f"mission.planner_vehicles: no vehicle {bad[0]} in a team of {n}")
    ctx.channel = Channel(ctx.env, mission.comms.channel, ctx.vehicles, streams.channel,
                          recorder)
    ctx.protocol = make_protocol(mission.comms.protocol, env=ctx.env, nodes=ctx.vehicles,
                                 channel=ctx.channel, rng=streams.protocol, recorder=recorder,
                                 cycle_s=mission.cycle.cycle_s)
    if listens_to_data(ctx.protocol):
        ctx.vehicle_view.notify = ctx.protocol.notify_new_data
    ctx.protocol.start()
    ctx.env.process(ctx.monitor.run())
    _schedule_faults(ctx)
    return ctx


def _schedule_faults(ctx: MissionContext) -> None:
    faults = ctx.mission.faults
    for f in faults.failures:
        if f.vehicle >= len(ctx.vehicles):
            raise ValueError(f"mission.faults.failures: no vehicle {f.vehicle} in a team of "
                             f"{len(ctx.vehicles)}")
        ctx.env.process(_failure(ctx, f))
    for b in faults.burst_loss:
        ctx.env.process(_burst(ctx, b))


def _failure(ctx: MissionContext, f):
    yield ctx.env.timeout(f.t_s)
    ctx.vehicles[f.vehicle].fail(ctx.env.now)
    ctx.monitor.on_failure(ctx.env.now)


def _burst(ctx: MissionContext, b):
    yield ctx.env.timeout(b.t_start_s)
    ctx.channel.set_burst_loss(b.probability)
    ctx.recorder.emit(ctx.env.now, -1, "outage", kind="burst_loss", state="start",
                      probability=b.probability)
    yield ctx.env.timeout(b.t_end_s - b.t_start_s)
    ctx.channel.set_burst_loss(0.0)
    ctx.recorder.emit(ctx.env.now, -1, "outage", kind="burst_loss", state="end",
                      probability=b.probability)
