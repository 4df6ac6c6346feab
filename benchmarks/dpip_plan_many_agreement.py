"""Where ``plan_many`` and ``plan`` part: the steps on which their costs differ.

Draws ``--n`` short steps (seed ``--seed``; per step a direction uniform on the sphere,
heading uniform in [-pi, pi], pitches in [-0.5, 0.5] rad, offset length uniform in
``--radius`` m, tf by the integration-time rule or 1, 2 or 3 s, all with ``--nodes``),
plans each with ``BatchDPIPPlanner.plan`` and, in batches of ``--batch``, with
``plan_many``, under the planner options ``--options`` (JSON), and prints how many plans
differ in bits, how many in cost by more than 1e-6 and 1e-9 relative (and the largest
relative difference), and every step whose costs differ by more than 1e-6 (plan's,
plan_many's).

Usage: ``python benchmarks/dpip_plan_many_agreement.py [--seed 401] [--n 200]
[--radius 0.01 0.3] [--nodes 25] [--batch 10] [--options JSON]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from _steps_cli import load_line

from missionsim.planning.dpip_batch import BatchDPIPPlanner
from missionsim.planning.steps import step_from


def short_steps(seed: int, n: int, radius_m, nodes: int) -> list:
    rng = np.random.default_rng(seed)
    steps = []
    for _ in range(n):
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        steps.append(step_from(rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5),
                               rng.uniform(*radius_m) * v, rng.uniform(-0.5, 0.5),
                               ["rule", 1.0, 2.0, 3.0][rng.integers(4)], nodes))
    return steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=401)
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--radius", type=float, nargs=2, default=(0.01, 0.3))
    ap.add_argument("--nodes", type=int, default=25)
    ap.add_argument("--batch", type=int, default=10)
    ap.add_argument("--options", default="{}")
    args = ap.parse_args(argv)
    try:
        opts = json.loads(args.options)
        planner = BatchDPIPPlanner(nodes=args.nodes, **opts)
    except (ValueError, TypeError) as exc:
        ap.error(f"--options {args.options}: {exc}")
    if args.batch < 1 or args.n < 1:
        ap.error("--n and --batch must be >= 1")
    print(load_line("before"))
    steps = short_steps(args.seed, args.n, args.radius, args.nodes)
    t0 = time.process_time()
    single = [planner.plan(s.start, s.target, s.tf) for s in steps]
    many = []
    for k in range(0, len(steps), args.batch):
        many += planner.plan_many([(s.start, s.target, s.tf) for s in steps[k:k + args.batch]])
    bits = [i for i in range(len(steps)) if not np.array_equal(single[i].controls,
                                                                 many[i].controls)]
    rel = [abs(single[i].cost - many[i].cost) / abs(single[i].cost) for i in bits]
    cost = [i for i, r in zip(bits, rel, strict=True) if r > 1e-6]
    fine = sum(r > 1e-9 for r in rel)
    print(f"seed {args.seed}, options {opts}: {len(bits)} of {len(steps)} differ in bits, "
          f"{len(cost)} in cost by more than 1e-6 relative, {fine} by more than 1e-9 "
          f"(largest {max(rel, default=0.0):.1e}; {time.process_time() - t0:.1f} CPU s)")
    for i in cost:
        print(f"  step {i}: plan {single[i].cost:.6f} ({single[i].info.get('start')}), "
              f"plan_many {many[i].cost:.6f} ({many[i].info.get('start')})")
    print(load_line("after"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
