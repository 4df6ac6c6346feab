"""DPIP option sets side by side on random cooperative steps: times and costs.

Draws ``--n`` steps from :mod:`missionsim.planning.steps` (seed ``--seed``) and solves
each with DPIP under the ``--base`` options and under every ``--variant NAME=JSON``,
one after the other in the same process (interleaved step by step, so the load is
shared). No reference optimum is taken (see ``bench_dpip_steps.py`` for that): each
variant's cost is compared with the base's on the same step, and the steps where it is
dearer or cheaper by more than 1e-4 relative are listed. Counts the plans solved only
by the rescue pass (``DPIPPlanner._rescue``: no start of the first pass converged, so
without it they fail) and prints the median, p90 and
mean solve times, SQP iterations and interior-point steps over all starts, and each
variant's ratios to the base, with the load average before and after.

``--radius LOW HIGH`` draws the offsets' lengths from [LOW, HIGH] m instead of the target
distribution's 0.3-1.5 m (the rest of the distribution as it is).

``--batch K`` solves by ``BatchDPIPPlanner.plan_many`` instead of ``plan``, K consecutive
steps a batch, all at ``--nodes`` nodes (a planner has one N; default 25), each plan's
time the batch's wall time over K.

Usage: ``python benchmarks/bench_dpip_ab.py [--n 300] [--seed 20261217] [--radius LOW HIGH]
[--batch K [--nodes N]] [--base JSON] --variant NAME=JSON [...]``.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace

import numpy as np

from missionsim.planning.dpip import DPIPPlanner
from missionsim.planning.dpip_batch import BatchDPIPPlanner
from missionsim.planning.steps import random_steps


def _planner(opts: dict, nodes: int, batch: int):
    return (BatchDPIPPlanner if batch else DPIPPlanner)(nodes=nodes, **opts)


def _options(ap, text: str, what: str, batch: int) -> dict:
    try:
        opts = json.loads(text)
        _planner(opts, 25, batch)
    except (ValueError, TypeError) as exc:
        ap.error(f"{what} {text}: {exc}")
    return opts


def _row(k, m, seconds):
    return (k, seconds, m.cost if m.converged else np.inf,
            m.info.get("total_iterations", m.iterations),
            m.info.get("inner_iterations", 0) - m.info.get("active_set_qps", 0),
            m.converged and str(m.info.get("start", "")).endswith("(rescue)"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=20261217)
    ap.add_argument("--radius", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                    help="offset lengths (m) of the steps drawn; default the target "
                         "distribution's 0.3-1.5 m (e.g. 0.01 0.1 for short steps)")
    ap.add_argument("--base", default="{}", help="JSON options of the base configuration")
    ap.add_argument("--variant", action="append", default=[],
                    help="NAME=JSON options of another configuration")
    ap.add_argument("--batch", type=int, default=0,
                    help="solve by plan_many in batches of this many steps (0: plan)")
    ap.add_argument("--nodes", type=int, default=25, help="N of every step with --batch")
    args = ap.parse_args(argv)
    if args.batch < 0 or args.nodes < 3:
        ap.error("--batch must be >= 0 and --nodes >= 3")
    configs = {"base": _options(ap, args.base, "--base", args.batch)}
    for v in args.variant:
        name, _, text = v.partition("=")
        if not name or name in configs:
            ap.error(f"--variant {v}: give a new NAME=JSON")
        configs[name] = _options(ap, text, f"--variant {name}", args.batch)
    print("# load average before: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    try:
        steps = random_steps(np.random.default_rng(args.seed), args.n,
                             *([args.radius] if args.radius else []))
    except ValueError as exc:
        ap.error(f"--radius: {exc}")
    if args.batch:
        steps = [replace(s, nodes=args.nodes) for s in steps]
    planners: dict = {}
    rows = {name: [] for name in configs}
    for k0 in range(0, len(steps), max(1, args.batch)):
        chunk = steps[k0:k0 + max(1, args.batch)]
        for name, opts in configs.items():
            for k, step in enumerate(chunk, k0):
                planner = planners.setdefault((name, step.nodes),
                                              _planner(opts, step.nodes, args.batch))
                planner.prepare(step.tf)
                if not args.batch:
                    m = planner.plan(step.start, step.target, step.tf)
                    rows[name].append(_row(k, m, m.seconds))
            if args.batch:
                out = planner.plan_many([(s.start, s.target, s.tf) for s in chunk])
                rows[name].extend(_row(k, m, m.seconds) for k, m in enumerate(out, k0))
    base = rows["base"]
    t_base = np.array([r[1] for r in base])
    c_base = np.array([r[2] for r in base])
    for name, r in rows.items():
        t = np.array([x[1] for x in r])
        c = np.array([x[2] for x in r])
        rescued = [x[0] for x in r if x[5]]
        line = (f"{name}: converged {int(np.isfinite(c).sum())}/{len(c)} (by the rescue "
                f"pass {len(rescued)}{': steps ' if rescued else ''}"
                f"{', '.join(map(str, rescued))}); median "
                f"{1e3 * np.median(t):.2f} ms, p90 {1e3 * np.percentile(t, 90):.2f} ms, mean "
                f"{1e3 * t.mean():.2f} ms; SQP iterations {sum(x[3] for x in r)}, "
                f"interior-point steps {sum(x[4] for x in r)}")
        if name != "base":
            with np.errstate(invalid="ignore"):
                rel = np.where(np.isfinite(c) & np.isfinite(c_base),
                               (c - c_base) / np.abs(c_base), 0.0)
            dearer = [k for k in range(len(c)) if rel[k] > 1e-4
                      or (np.isinf(c[k]) and np.isfinite(c_base[k]))]
            cheaper = [k for k in range(len(c)) if rel[k] < -1e-4
                       or (np.isfinite(c[k]) and np.isinf(c_base[k]))]
            line += (f"; /base: median {np.median(t) / np.median(t_base):.3f}, p90 "
                     f"{np.percentile(t, 90) / np.percentile(t_base, 90):.3f}, mean "
                     f"{t.mean() / t_base.mean():.3f}; dearer on {len(dearer)}, cheaper on "
                     f"{len(cheaper)}")
            for k in dearer + cheaper:
                print(f"  {name} step {k}: {steps[k].label()}: cost {c[k]:.6g} vs base "
                      f"{c_base[k]:.6g}")
        print(line)
    print("# load average after: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
