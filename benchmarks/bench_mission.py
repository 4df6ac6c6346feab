"""Speed of the SimPy mission (issue 3, requirement 11).

1. 10 AUVs, 1 simulated hour, 5 Hz sampling, straight manoeuvres: the real-time factor
   (simulated seconds per wall second; the target is >= 1000). The pool light with the
   surround start and a convergence radius of 1 mm, so the team never stops: every sample is
   positive (the light has no threshold) and every vehicle makes a cooperative update
   each cycle once it has switched -- the busiest mission the pool gives. Run with the
   event table complete (sample rows on) and with ``log_samples``/``log_buffers`` off.
2. Scaling from 10 to 100 AUVs: wall time per simulated second, per AUV, with the ratio to
   the 10-AUV cost measured in the same run (at most linear growth means the per-AUV
   ratio stays near 1 or below).

Run: ``python benchmarks/bench_mission.py [--hours H] [--scale-s S]``.
"""

from __future__ import annotations

import argparse
import time
import types

from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.mission.spec import MissionSpec
from missionsim.planning import get_planner
from missionsim.scenario import Scenario


def pool_scenario(size: int, t_s: float, logs: bool, seed: int = 1):
    """The pool light, surround start, never converging (radius 1 mm)."""
    mission = MissionSpec(log_samples=logs, log_buffers=logs)
    kw = dict(model="mission", seed=seed, team={"size": size, "start": {"kind": "surround"}},
              errors={"sensor_noise_pct": 3.0, "position_m": 0.2, "heading_deg": 10.0},
              stop={"radius_m": 0.001, "max_time_s": t_s, "max_updates": 10**9})
    if "mission" in Scenario.model_fields:
        return Scenario.model_validate({**kw, "mission": mission.model_dump()})
    base = Scenario.model_validate(kw)
    return types.SimpleNamespace(**{k: getattr(base, k) for k in Scenario.model_fields},
                                 mission=mission)


class TimedPlanner:
    """The real planner, with the wall time spent inside ``plan`` accumulated."""

    def __init__(self, planner):
        self.planner, self.name, self.seconds = planner, planner.name, 0.0

    def plan(self, start, target, tf):
        t0 = time.perf_counter()
        try:
            return self.planner.plan(start, target, tf)
        finally:
            self.seconds += time.perf_counter() - t0


def measure(size: int, t_s: float, logs: bool) -> tuple[float, float, dict, int]:
    """(wall s, wall s inside the planner, summary, event rows)."""
    sc = pool_scenario(size, t_s, logs)
    rec = Recorder()
    planner = TimedPlanner(get_planner("straight"))
    t0 = time.perf_counter()
    summary = simulate_mission(sc, 0, rec, planner=planner)
    return time.perf_counter() - t0, planner.seconds, summary, len(rec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="simulated hours, part 1")
    ap.add_argument("--scale-s", type=float, default=700.0, help="simulated s per scaling run")
    args = ap.parse_args(argv)
    measure(4, 30.0, True)  # warm-up: imports, first calls

    t_s = 3600.0 * args.hours
    print(f"1. 10 AUVs, {t_s:g} simulated s, 5 Hz sampling, straight planner")
    print(f"{'event table':<22}{'wall s':>9}{'x real time':>13}{'planner s':>11}"
          f"{'x real time w/o planner':>25}{'events':>10}{'plans':>8}{'samples':>9}")
    for logs in (True, False):
        wall, plan_s, s, rows = measure(10, t_s, logs)
        label = "complete" if logs else "no sample/buffer rows"
        samples = 10 * int(t_s / 7.0) * 25
        print(f"{label:<22}{wall:>9.2f}{t_s / wall:>13.0f}{plan_s:>11.2f}"
              f"{t_s / (wall - plan_s):>25.0f}{rows:>10}{s['vehicle_updates']:>8}"
              f"{samples:>9}")

    print(f"\n2. scaling, {args.scale_s:g} simulated s each, complete event table")
    print(f"{'AUVs':>5}{'wall s':>9}{'ms / sim s':>12}{'us / sim s / AUV':>18}"
          f"{'ratio per AUV':>15}{'x real time':>13}")
    base = None
    for n in (10, 20, 50, 100):
        wall, _, _, _ = measure(n, args.scale_s, True)
        per = wall / args.scale_s
        per_auv = per / n
        base = base or per_auv
        print(f"{n:>5}{wall:>9.2f}{1e3 * per:>12.2f}{1e6 * per_auv:>18.1f}"
              f"{per_auv / base:>15.2f}{args.scale_s / wall:>13.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
