"""Speed of the SimPy mission.

1. 10 AUVs, 1 simulated hour, 5 Hz sampling, straight manoeuvres: the real-time factor
   (simulated seconds per wall second; the target is >= 1000). The pool light with the
   surround start and a convergence radius of 1 mm, so the team never stops: every sample is
   positive (the light has no threshold) and every vehicle makes a cooperative update
   each cycle once it has switched -- the busiest mission the pool gives. Three event
   tables: complete; without sample rows (``log_samples: false``, what a big sweep uses);
   without sample and buffer rows. Each is run ``--repeat`` times: the table gives the
   best, median and worst wall time, the CPU time of the process, the wall time spent
   inside the planner (all three for the simulation alone), and the time to build the
   typed, time-ordered event table afterwards (``Recorder.frame``).
2. Scaling from 10 to 100 AUVs (sample rows off): wall time per simulated second, per AUV,
   with the ratio to the 10-AUV cost measured in the same run (at most linear growth
   means the per-AUV ratio stays near 1 or below).

3. Reception models side by side (``--reception``): the same 10-AUV, 1 h mission (sample
   rows off) under ``reception: collision`` and under ``reception: sinr`` with the image
   model (8 m deep pool, sand bottom), runs alternating, median wall and CPU times and
   their ratios (the target: sinr within 10 % of collision; on a shared machine the CPU
   ratio is the steadier one).
4. Scaling under ``sinr`` + image from 10 to 100 AUVs for the round robin and TDMA (cost
   per AUV-second by wall and by CPU time, ratio to 10 AUVs: flat means linear total
   cost), and ALOHA and event-triggered, whose growth is reported as measured.

The machine's load (``os.getloadavg``) is printed before and after: on a shared machine
the wall time is longer than the CPU time by roughly the competition for the cores.

5. Planners side by side (``--planners-s S``): the pool mission of part 1 (sample rows
   off, the default round-robin protocol, never converging) with 10 and with 40 AUVs
   (``--planner-sizes``) over S simulated s, flown by the straight planner, by DPIP with
   the plans of each instant solved together (``plan_many``, the default) and by DPIP one
   plan at a time (``mission.batch_plans: false``): wall and CPU real-time factors, the
   ratio of each DPIP run's wall time to the straight run's (same process, same size),
   planner time, plans, ms a plan, mean plans an instant and planner failures
   (``--skip-unbatched`` leaves the one-at-a-time run out).

6. Every bundled mission scenario flown by DPIP (``--bundled-s S``): run 0 of each file
   under ``scenarios/`` with ``model: mission``, ``mission.planner: dpip`` (default
   options), to the file's own stop, the ocean-scale files (``ocean`` in the path) capped
   at S simulated s: plans, planner failures (plans that did not converge), wall and CPU.

7. The in-loop plans replayed (``--replay-s S``): the DPIP pool mission of part 5 is
   flown for S simulated s with each instant's problems recorded; they are then solved
   again in one process, by ``plan_many`` an instant at a time and by ``plan`` one at a
   time, ``--repeat`` alternating rounds (CPU time, median): ms a plan, SQP iterations
   a plan (every start), plans that ran more than one start, and per step length the
   single solve's ms and iterations (where the in-loop time goes, without the mission
   around it). ``--record-calls F`` saves the calls flown; ``--replay-calls F`` replays
   a saved set instead of flying the mission now. The never-converging pool mission is
   chaotic (a change of one plan changes every later step), so two commits fly
   different problems; a saved set compares planners on the same ones. Shipped:
   ``benchmarks/data/pool10_hour_every5th.npz`` (10 AUVs, the hour, every 5th instant:
   1,010 plans) and ``pool40_900s_every4th.npz`` (40 AUVs, the first 900 s, every 4th:
   1,242), flown on commit 033604c, and ``pool40_hour_every12th.npz`` (40 AUVs, the
   whole hour, every 12th instant: 1,682 plans, flown on 3bf3b52: the late hour's short
   steps that dominate the in-loop time). ``--save-costs F`` saves plan_many's costs of a
   replayed set, ``--against F`` compares them with another commit's (plans dearer or
   cheaper by more than 1e-6 relative).

Run: ``python benchmarks/bench_mission.py [--hours H] [--repeat R] [--scale-s S]
[--reception] [--planners-s S] [--bundled-s S] [--replay-s S]`` (``--reception`` runs
parts 3 and 4 only, ``--planners-s`` part 5 only, ``--bundled-s`` part 6 only,
``--replay-s`` or ``--replay-calls`` part 7 only).
"""

from __future__ import annotations

import argparse
import glob
import os
import statistics
import time

import numpy as np

from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.planning import get_planner

TABLES = {  # label -> (log_samples, log_buffers)
    "complete": (True, True),
    "no sample rows": (False, True),
    "no sample/buffer rows": (False, False),
}


#: the physical channel of the pool: SINR over the image model of the 8 m deep pool
SINR_POOL = {"reception": "sinr", "acoustics": {"propagation": "image", "water_depth_m": 8.0,
                                                "sediment": "sand"}}


def pool_scenario(size: int, t_s: float, samples: bool, buffers: bool | None = None,
                  seed: int = 1, comms: dict | None = None, batch_plans: bool = True):
    """The pool light, surround start, never converging (radius 1 mm)."""
    mission = {"log_samples": samples, "log_buffers": samples if buffers is None else buffers,
               "batch_plans": batch_plans}
    if comms:
        mission["comms"] = comms
    return scenarios.validate({
        "model": "mission", "seed": seed, "mission": mission,
        "team": {"size": size, "start": {"kind": "surround"}},
        "errors": {"sensor_noise_pct": 3.0, "position_m": 0.2, "heading_deg": 10.0},
        "stop": {"radius_m": 0.001, "max_time_s": t_s, "max_updates": 10**6}})


class TimedPlanner:
    """The real planner, with the wall time spent inside ``plan`` and ``plan_many``
    accumulated (and how many batches ``plan_many`` was handed)."""

    def __init__(self, planner):
        self.planner, self.name, self.seconds, self.batches = planner, planner.name, 0.0, 0
        if hasattr(planner, "plan_many"):
            self.plan_many = self._plan_many

    def plan(self, start, target, tf):
        t0 = time.perf_counter()
        try:
            return self.planner.plan(start, target, tf)
        finally:
            self.seconds += time.perf_counter() - t0

    def _plan_many(self, problems):
        t0 = time.perf_counter()
        try:
            self.batches += 1
            return self.planner.plan_many(problems)
        finally:
            self.seconds += time.perf_counter() - t0


def measure(size: int, t_s: float, samples: bool, buffers: bool | None = None,
            comms: dict | None = None, planner_name: str = "straight",
            batch_plans: bool = True) -> dict:
    """One run: wall s, CPU s, wall s inside the planner, summary, event rows."""
    sc = pool_scenario(size, t_s, samples, buffers, comms=comms, batch_plans=batch_plans)
    rec = Recorder()
    planner = TimedPlanner(get_planner(planner_name))
    c0, t0 = time.process_time(), time.perf_counter()
    summary = simulate_mission(sc, 0, rec, planner=planner)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    t1 = time.perf_counter()
    rec.frame()
    return dict(wall=wall, cpu=cpu, plan=planner.seconds, summary=summary, rows=len(rec),
                frame=time.perf_counter() - t1, batches=planner.batches)


def _load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg()) + \
        f" ({os.cpu_count()} cores)"


def speed_table(t_s: float, repeat: int) -> None:
    print(f"1. 10 AUVs, {t_s:g} simulated s, 5 Hz sampling, straight planner, "
          f"{repeat} runs each")
    print(f"{'event table':<22}{'wall s best/med/worst':>24}{'x real time best/med/worst':>30}"
          f"{'CPU s':>7}{'x CPU':>7}{'plan s':>8}{'rows':>8}{'plans':>7}{'table s':>9}")
    for label, (samples, buffers) in TABLES.items():
        runs = [measure(10, t_s, samples, buffers) for _ in range(repeat)]
        walls = sorted(r["wall"] for r in runs)
        med, cpu = statistics.median(walls), statistics.median(r["cpu"] for r in runs)
        plan = statistics.median(r["plan"] for r in runs)
        table = statistics.median(r["frame"] for r in runs)
        w = f"{walls[0]:.2f}/{med:.2f}/{walls[-1]:.2f}"
        x = f"{t_s / walls[0]:.0f}/{t_s / med:.0f}/{t_s / walls[-1]:.0f}"
        print(f"{label:<22}{w:>24}{x:>30}{cpu:>7.2f}{t_s / cpu:>7.0f}{plan:>8.2f}"
              f"{runs[0]['rows']:>8}{runs[0]['summary']['vehicle_updates']:>7}{table:>9.2f}")


def scaling_table(t_s: float) -> None:
    print(f"\n2. scaling, {t_s:g} simulated s each, sample rows off")
    print(f"{'AUVs':>5}{'wall s':>9}{'CPU s':>8}{'ms / sim s':>12}{'us / sim s / AUV':>18}"
          f"{'ratio to 10':>13}{'ratio per AUV':>15}{'x real time':>13}")
    base = None
    for n in (10, 20, 50, 100):
        r = measure(n, t_s, False, True)
        per = r["wall"] / t_s
        base = base or per
        print(f"{n:>5}{r['wall']:>9.2f}{r['cpu']:>8.2f}{1e3 * per:>12.2f}"
              f"{1e6 * per / n:>18.1f}{per / base:>13.2f}{per / base * 10 / n:>15.2f}"
              f"{t_s / r['wall']:>13.0f}")


def reception_table(t_s: float, repeat: int) -> None:
    print(f"\n3. reception models, 10 AUVs, {t_s:g} simulated s, sample rows off, "
          f"{repeat} alternating runs each")
    runs = {"collision": [], "sinr + image": []}
    for _ in range(repeat):
        runs["collision"].append(measure(10, t_s, False, True))
        r = measure(10, t_s, False, True, comms={"channel": SINR_POOL})
        runs["sinr + image"].append(r)
    base = {k: statistics.median(x[k] for x in runs["collision"]) for k in ("wall", "cpu")}
    for label, rs in runs.items():
        w = [x["wall"] for x in rs]
        med, cpu = statistics.median(w), statistics.median(x["cpu"] for x in rs)
        print(f"{label:<14} wall s median {med:.2f} (best {min(w):.2f}, worst {max(w):.2f})"
              f"  x real time {t_s / med:.0f}  ratio to collision {med / base['wall']:.3f}"
              f"  | CPU s median {cpu:.2f}  ratio {cpu / base['cpu']:.3f}")
    print(f"sinr + image losses in the last run: {r['summary']['losses']} of "
          f"{r['summary']['receptions'] + r['summary']['losses']} receptions")


PROTOCOL_SECTIONS = {
    "round_robin": {"kind": "round_robin"},
    "tdma": {"kind": "tdma", "slot_s": 7.0, "guard_s": 0.5},
    "aloha": {"kind": "aloha"},
    "event_triggered": {"kind": "event_triggered"},
}


def sinr_scaling_table(t_s: float) -> None:
    print(f"\n4. scaling under sinr + image, {t_s:g} simulated s each, sample rows off "
          "(per AUV-second and its ratio to 10 AUVs, by wall and by CPU time)")
    print(f"{'protocol':<16}{'AUVs':>5}{'wall s':>9}{'us / sim s / AUV':>18}"
          f"{'ratio per AUV':>15}{'CPU s':>8}{'CPU ratio':>11}{'broadcasts':>12}"
          f"{'receptions':>12}")
    for kind, section in PROTOCOL_SECTIONS.items():
        base = None
        for n in (10, 20, 50, 100):
            r = measure(n, t_s, False, False, comms={"channel": SINR_POOL,
                                                     "protocol": section})
            per_auv = r["wall"] / t_s / n
            cpu_auv = r["cpu"] / t_s / n
            base = base or (per_auv, cpu_auv)
            s = r["summary"]
            print(f"{kind:<16}{n:>5}{r['wall']:>9.2f}{1e6 * per_auv:>18.1f}"
                  f"{per_auv / base[0]:>15.2f}{r['cpu']:>8.2f}{cpu_auv / base[1]:>11.2f}"
                  f"{s['broadcasts']:>12}{s['receptions'] + s['losses']:>12}")


def planner_table(t_s: float, sizes=(10, 40), unbatched: bool = True) -> None:
    """Straight and DPIP (batched, one at a time) side by side: same pool mission."""
    print(f"\n5. planners side by side, {t_s:g} simulated s, sample rows off, round robin")
    print(f"{'AUVs':>5} {'planner':<20}{'wall s':>9}{'CPU s':>8}{'x real time':>13}"
          f"{'x CPU':>8}{'wall / straight':>17}{'plan s':>9}{'plans':>7}{'ms / plan':>11}"
          f"{'plans / instant':>17}{'failures':>10}")
    for n in sizes:
        base = None
        runs = [("straight", "straight", True), ("dpip (plan_many)", "dpip", True)]
        if unbatched:
            runs.append(("dpip (one at a time)", "dpip", False))
        for label, name, batch in runs:
            r = measure(n, t_s, False, True, planner_name=name, batch_plans=batch)
            base = base or r["wall"]
            s = r["summary"]
            plans = max(int(s["manoeuvres"]), 1)
            per = f"{plans / r['batches']:.1f}" if r["batches"] else "-"
            print(f"{n:>5} {label:<20}{r['wall']:>9.2f}{r['cpu']:>8.2f}"
                  f"{t_s / r['wall']:>13.1f}{t_s / r['cpu']:>8.1f}{r['wall'] / base:>17.2f}"
                  f"{r['plan']:>9.2f}{s['manoeuvres']:>7}{1e3 * r['plan'] / plans:>11.1f}"
                  f"{per:>17}{s['planner_failures']:>10}", flush=True)


def bundled_table(cap_s: float) -> None:
    """Run 0 of every bundled mission scenario flown by DPIP (part 6)."""
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenarios")
    print(f"\n6. bundled mission scenarios, run 0, flown by DPIP (ocean files capped at "
          f"{cap_s:g} s)")
    print(f"{'scenario':<38}{'t_end s':>9}{'converged':>11}{'plans':>7}{'failures':>10}"
          f"{'wall s':>8}{'CPU s':>7}")
    total = failures = 0
    for path in sorted(glob.glob(os.path.join(root, "*", "*.yaml"))):
        data, _ = scenarios.load_raw(path)
        if data.get("model") != "mission":
            continue
        data.setdefault("mission", {}).update(planner="dpip", planner_options={})
        if "ocean" in os.path.relpath(path, root):
            stop = data.setdefault("stop", {})
            stop["max_time_s"] = min(float(stop.get("max_time_s", cap_s)), cap_s)
        sc = scenarios.validate(data, path)
        c0, t0 = time.process_time(), time.perf_counter()
        s = simulate_mission(sc, 0, Recorder())
        total += int(s["manoeuvres"])
        failures += int(s["planner_failures"])
        print(f"{os.path.relpath(path, root):<38}{s['t_end_s']:>9.0f}{str(s['converged']):>11}"
              f"{s['manoeuvres']:>7}{s['planner_failures']:>10}"
              f"{time.perf_counter() - t0:>8.1f}{time.process_time() - c0:>7.1f}", flush=True)
    print(f"{'all':<38}{'':>9}{'':>11}{total:>7}{failures:>10}")


class RecordingPlanner(TimedPlanner):
    """The real planner, with every ``plan_many`` call's problems kept."""

    def __init__(self, planner):
        super().__init__(planner)
        self.calls: list[list] = []

    def _plan_many(self, problems):
        self.calls.append([tuple(p) for p in problems])
        return super()._plan_many(problems)


LENGTH_CLASSES_M = (0.1, 0.3, 0.7)


def _length_class(problem) -> str:
    start, target, _ = problem
    length = float(np.linalg.norm(np.asarray(target)[2:] - np.asarray(start)[2:]))
    for edge, label in zip(LENGTH_CLASSES_M, ("< 0.1 m", "0.1-0.3 m", "0.3-0.7 m"),
                           strict=True):
        if length < edge:
            return label
    return ">= 0.7 m"


def save_calls(path: str, calls: list[list]) -> None:
    """The recorded plan_many calls as one npz (start, target, tf per problem and the
    index of its call), written atomically."""
    flat = [(k, p) for k, c in enumerate(calls) for p in c]
    tmp = path + ".tmp.npz"
    np.savez_compressed(tmp, call=np.array([k for k, _ in flat]),
                        start=np.array([p[0] for _, p in flat], float),
                        target=np.array([p[1] for _, p in flat], float),
                        tf=np.array([p[2] for _, p in flat], float))
    os.replace(tmp, path)


def load_calls(path: str) -> list[list]:
    """The calls saved by :func:`save_calls`, in their order."""
    with np.load(path) as f:
        call, start, target, tf = f["call"], f["start"], f["target"], f["tf"]
    calls: list[list] = [[] for _ in range(int(call.max()) + 1 if call.size else 0)]
    for k, a, b, t in zip(call, start, target, tf, strict=True):
        calls[int(k)].append((a, b, float(t)))
    return [c for c in calls if c]


def compare_costs(costs: np.ndarray, converged: np.ndarray, path: str) -> str:
    """plan_many's costs against those saved in ``path`` (``--save-costs`` of another
    commit on the same calls): among the plans converged in both, how many are dearer /
    cheaper by more than 1e-6 relative, and the extremes; then the plans that converged
    before and no longer do (a lost plan is never counted as cheaper), and the reverse."""
    with np.load(path) as f:
        old, old_ok = f["cost"], f["converged"].astype(bool)
    if old.shape != costs.shape:
        raise SystemExit(f"{path}: {old.size} plans saved, {costs.size} replayed")
    ok = np.asarray(converged, bool)
    both = ok & old_ok
    rel = (costs[both] - old[both]) / np.abs(old[both])
    hi, lo = (rel.max(), rel.min()) if rel.size else (0.0, 0.0)
    return (f"  against {path}: of {int(both.sum())} converged in both, dearer > 1e-6 "
            f"relative {int((rel > 1e-6).sum())} (largest {hi:+.2e}), cheaper "
            f"{int((rel < -1e-6).sum())} (largest {lo:+.2e}); no longer converged "
            f"{int((old_ok & ~ok).sum())}, newly converged {int((ok & ~old_ok).sum())}; "
            f"converged {int(ok.sum())} / {ok.size} (saved {int(old_ok.sum())})")


def replay_table(t_s: float, sizes, repeat: int, record: str | None = None,
                 replay: str | None = None, save_costs: str | None = None,
                 against: str | None = None) -> None:
    """Part 7: the plans of the DPIP pool mission, solved again batched and one by one.
    ``replay``: a file of :func:`save_calls` instead of a mission flown now (the same
    problems whatever the code: the never-converging pool mission is chaotic, so a
    change of one plan changes every later step, and the step lengths' mix with it);
    ``record``: save the calls flown (``{n}`` in the name: the team size);
    ``save_costs``: save plan_many's costs and converged flags (npz, atomically);
    ``against``: compare them with such a file (:func:`compare_costs`)."""
    print("\n7. in-loop plans replayed, "
          + (f"from {replay}" if replay else
             f"pool mission of part 5, {t_s:g} simulated s")
          + f", {repeat} alternating rounds (CPU)")
    for n in ([None] if replay else sizes):
        if replay:
            calls = load_calls(replay)
        else:
            rec = RecordingPlanner(get_planner("dpip"))
            simulate_mission(pool_scenario(n, t_s, False, True), 0, Recorder(), planner=rec)
            calls = rec.calls
            if record:
                save_calls(record.format(n=n), calls)
        planner = get_planner("dpip")
        plans = sum(len(c) for c in calls)
        cpu = {"plan_many": [], "one at a time": []}
        per_class: dict = {}
        for _ in range(repeat):
            c0 = time.process_time()
            many = [m for c in calls for m in planner.plan_many(c)]
            cpu["plan_many"].append(time.process_time() - c0)
            c0 = time.process_time()
            for c in calls:
                for p in c:
                    t0 = time.process_time()
                    m = planner.plan(*p)
                    per_class.setdefault(_length_class(p), []).append(
                        (time.process_time() - t0, m.info.get("total_iterations", 0)))
            cpu["one at a time"].append(time.process_time() - c0)
        its = sum(m.info.get("total_iterations", m.iterations) for m in many)
        multi = sum(m.info.get("starts", 1) > 1 for m in many)
        failed = sum(not m.converged for m in many)
        costs = np.array([m.cost for m in many])
        ok = np.array([m.converged for m in many])
        if save_costs:
            tmp = save_costs + ".tmp.npz"
            np.savez(tmp, cost=costs, converged=ok)
            os.replace(tmp, save_costs)
        base = statistics.median(cpu["one at a time"])
        label = f"{n} AUVs" if n else os.path.basename(replay)
        print(f"{label}: {plans} plans in {len(calls)} instants; "
              f"plan_many: SQP "
              f"iterations {its / plans:.2f} a plan (every start), {multi} plans with more "
              f"than one start, {failed} not converged")
        for label, runs in cpu.items():
            med = statistics.median(runs)
            print(f"  {label:<14} {1e3 * med / plans:7.2f} ms a plan  (x{base / med:.2f} "
                  f"against one at a time)")
        print(f"  {'step length':<12}{'plans':>7}{'ms a plan (one at a time)':>28}"
              f"{'SQP it. a plan':>16}")
        for label in ("< 0.1 m", "0.1-0.3 m", "0.3-0.7 m", ">= 0.7 m"):
            rows = per_class.get(label, [])
            if rows:
                k = len(rows) // repeat
                print(f"  {label:<12}{k:>7}{1e3 * np.mean([r[0] for r in rows]):>28.2f}"
                      f"{np.mean([r[1] for r in rows]):>16.2f}", flush=True)
        if against:
            print(compare_costs(costs, ok, against), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="simulated hours, part 1")
    ap.add_argument("--repeat", type=int, default=3, help="runs per event table, part 1")
    ap.add_argument("--scale-s", type=float, default=700.0,
                    help="simulated s per scaling run (0: none; with --reception, part 3 alone)")
    ap.add_argument("--reception", action="store_true",
                    help="only parts 3 and 4: sinr + image against collision, and scaling")
    ap.add_argument("--planners-s", type=float, default=None,
                    help="only part 5: straight and DPIP side by side over this many "
                         "simulated s")
    ap.add_argument("--planner-sizes", type=int, nargs="+", default=[10, 40],
                    help="team sizes of part 5")
    ap.add_argument("--bundled-s", type=float, default=None,
                    help="only part 6: every bundled mission scenario flown by DPIP, the "
                         "ocean ones capped at this many simulated s")
    ap.add_argument("--skip-unbatched", action="store_true",
                    help="part 5 without the one-plan-at-a-time DPIP run")
    ap.add_argument("--replay-s", type=float, default=None,
                    help="only part 7: the DPIP pool mission's plans over this many "
                         "simulated s, replayed batched and one at a time")
    ap.add_argument("--record-calls", default=None,
                    help="with --replay-s: save the recorded calls to this npz ({n}: "
                         "the team size)")
    ap.add_argument("--replay-calls", default=None,
                    help="only part 7, on the calls of this npz (--record-calls) "
                         "instead of a mission flown now")
    ap.add_argument("--save-costs", default=None,
                    help="with --replay-calls: save plan_many's costs to this npz")
    ap.add_argument("--against", default=None,
                    help="with --replay-calls: compare plan_many's costs with this npz "
                         "(--save-costs of another commit on the same calls)")
    args = ap.parse_args(argv)
    if (args.save_costs or args.against) and not args.replay_calls:
        ap.error("--save-costs and --against need --replay-calls")
    if args.against and not os.path.exists(args.against):
        ap.error(f"--against {args.against}: no such file")
    if args.replay_s is not None or args.replay_calls:
        print(_load())
        replay_table(args.replay_s or 0.0, args.planner_sizes, args.repeat,
                     args.record_calls, args.replay_calls, args.save_costs, args.against)
        print(_load())
        return 0
    if args.bundled_s is not None:
        print(_load())
        bundled_table(args.bundled_s)
        print(_load())
        return 0
    if args.planners_s is not None:
        print(_load())
        planner_table(args.planners_s, args.planner_sizes, not args.skip_unbatched)
        print(_load())
        return 0
    measure(4, 30.0, True)  # warm-up: imports, first calls
    measure(4, 30.0, True, comms={"channel": SINR_POOL})  # and the physical channel's
    print(_load())
    if not args.reception:
        speed_table(3600.0 * args.hours, args.repeat)
        if args.scale_s > 0:
            scaling_table(args.scale_s)
    reception_table(3600.0 * args.hours, args.repeat)
    if args.scale_s > 0:  # --scale-s 0: part 3 alone
        sinr_scaling_table(args.scale_s)
    print(_load())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
