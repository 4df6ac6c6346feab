"""Throughput of ``plan_many``: K DPIP manoeuvres at once against one at a time.

K cooperative steps drawn from the step distribution of ``missionsim.planning.steps``
(any heading and pitch, final position on spheres of 0.3-1.5 m, final pitch in
[-0.5, 0.5], tf from the integration-time rule or 1, 2, 3 s) at the mission's N = 25
nodes, solved, in the same process and interleaved round by round:

* ``plan_many`` on all K at once (the registry's ``dpip`` planner);
* DPIP's ``plan`` one at a time;
* CasADi + FATROP one at a time (``missionsim.planning.reference``, built once, tf a
  parameter), from DPIP's line guess (one start, as FATROP would be used in the loop);
* the same with IPOPT.

Printed: the wall time of each round, ms a plan (median over rounds) and throughput
ratios, in wall time and in CPU time (``time.process_time``, which a busy machine's
waits do not inflate), which plans converged, and how far plan_many's costs are from
the single solves' and from FATROP's where both converged. Then (unless
``--skip-reference``) each step's multi-start reference optimum
(``missionsim.planning.optimality``: CasADi + IPOPT from 9 first guesses on the same
discretisation, built after the timed rounds): how many of plan_many's plans reach it
(converged, cost within 1e-4 relative). The load (``os.getloadavg``) before and after.

Run: ``python benchmarks/bench_plan_many.py [--k 40] [--rounds 3] [--seed 0]
[--nodes 25] [--skip-ipopt] [--skip-reference]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from dataclasses import replace

import numpy as np

from missionsim.planning import get_planner, guesses, optimality
from missionsim.planning.discretise import Discretisation
from missionsim.planning.reference import CasadiReference
from missionsim.planning.steps import random_steps


def _load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg()) + \
        f" ({os.cpu_count()} cores)"


def problems(k: int, seed: int, nodes: int) -> tuple[list, int]:
    """K (start, target, tf) of the step distribution (at ``nodes`` nodes), and N."""
    return [(s.start, s.target, s.tf) for s in steps_at(k, seed, nodes)], nodes


def steps_at(k: int, seed: int, nodes: int) -> list:
    return [replace(s, nodes=nodes) for s in random_steps(np.random.default_rng(seed), k)]


def reference_solves(refs, probs, nodes, lo, hi) -> tuple[float, list]:
    t0 = time.perf_counter()
    out = []
    for start, target, tf in probs:
        ref = refs[tf]
        U = guesses.line_guess(start, target, nodes - 1, tf, lo, hi)
        U[:, 2] = np.clip(U[:, 2], 1.5 * lo[2], 0.99 * hi[2])
        X = Discretisation(nodes, tf).rollout(start, U)
        out.append(ref.solve(start, target, U, X))
    return time.perf_counter() - t0, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=int, default=40, help="problems a batch")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nodes", type=int, default=25)
    ap.add_argument("--skip-ipopt", action="store_true")
    ap.add_argument("--skip-reference", action="store_true",
                    help="do not compare with the multi-start reference optimum")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", RuntimeWarning)
    probs, nodes = problems(args.k, args.seed, args.nodes)
    planner = get_planner("dpip", nodes=nodes)
    lo = np.array([-np.inf, -np.inf, planner.u3_min])
    hi = np.array([np.inf, np.inf, planner.u3_max])
    solvers = ["fatrop"] + ([] if args.skip_ipopt else ["ipopt"])
    refs = {name: {tf: CasadiReference(nodes, tf, name, u3_max=hi[2])
                   for tf in sorted({p[2] for p in probs})} for name in solvers}
    planner.plan_many(probs[:2])   # warm-up: imports, caches
    for name in solvers:
        reference_solves(refs[name], probs[:2], nodes, lo, hi)
    print(_load())
    print(f"K = {args.k} steps (seed {args.seed}), N = {nodes}, tf "
          f"{sorted({p[2] for p in probs})}, {args.rounds} interleaved rounds")
    times = {k: [] for k in ["plan_many", "dpip one at a time", *solvers]}
    cpu = {k: [] for k in times}

    def timed(name, run):
        t0, c0 = time.perf_counter(), time.process_time()
        out = run()
        times[name].append(time.perf_counter() - t0)
        cpu[name].append(time.process_time() - c0)
        return out

    for _ in range(args.rounds):
        many = timed("plan_many", lambda: planner.plan_many(probs))
        single = timed("dpip one at a time", lambda: [planner.plan(*p) for p in probs])
        refs_out = {}
        for name in solvers:
            refs_out[name] = timed(name, lambda name=name: reference_solves(
                refs[name], probs, nodes, lo, hi)[1])
    base = statistics.median(times["plan_many"])
    base_cpu = statistics.median(cpu["plan_many"])
    print(f"{'solver':<22}{'round wall s':>26}{'ms / plan':>11}{'plan_many faster':>18}"
          f"{'CPU ms / plan':>15}{'faster in CPU':>15}")
    for name, walls in times.items():
        med, med_cpu = statistics.median(walls), statistics.median(cpu[name])
        print(f"{name:<22}{'/'.join(f'{w:.3f}' for w in walls):>26}"
              f"{1e3 * med / args.k:>11.2f}{med / base:>17.1f}x"
              f"{1e3 * med_cpu / args.k:>15.2f}{med_cpu / base_cpu:>14.1f}x")
    conv = np.array([m.converged for m in many])
    same = [abs(a.cost - b.cost) / b.cost for a, b in zip(many, single, strict=True)
            if a.converged and b.converged]
    print(f"converged: plan_many {conv.sum()}/{args.k}, single "
          f"{sum(m.converged for m in single)}/{args.k}, " + ", ".join(
              f"{n} {sum(o['success'] for o in refs_out[n])}/{args.k}" for n in solvers))
    print(f"plan_many vs single solves: max relative cost difference "
          f"{max(same) if same else float('nan'):.1e} over {len(same)} converged pairs")
    for name in solvers:
        gap = [(m.cost - o["cost"]) / o["cost"] for m, o in zip(many, refs_out[name],
                                                                 strict=True)
               if m.converged and o["success"]]
        gap = np.array(gap)
        print(f"plan_many vs {name} (one start): {len(gap)} both converged; DPIP cheaper "
              f"by > 1e-4 in {(gap < -1e-4).sum()}, dearer by > 1e-4 in {(gap > 1e-4).sum()}, "
              f"within 1e-4 in {(abs(gap) <= 1e-4).sum()}")
    if not args.skip_reference:
        reached, gaps = 0, []
        for step, m in zip(steps_at(args.k, args.seed, nodes), many, strict=True):
            out = optimality.compare(m, optimality.reference_optimum(
                step, u3_min=planner.u3_min, u3_max=planner.u3_max))
            reached += bool(out.get("reached"))
            if out["feasible"]:
                gaps.append(out["relative_gap"])
        gaps = gaps or [float("nan")]
        print(f"plan_many vs the multi-start reference optimum: {reached}/{args.k} reached "
              f"(converged, within {optimality.REL_TOL:g} relative); largest gap "
              f"{max(gaps):.1e}, smallest {min(gaps):.1e}")
    print(_load())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
