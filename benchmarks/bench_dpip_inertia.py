"""The inertia count on DPIP's own QP Hessians: the stage recursion specialised to DPIP's
pattern (``banded.negative_eigenvalues``) against the general stage recursion
(``banded._pivot_recursion``), same bands, same run.

Plans ``--n`` steps of :mod:`missionsim.planning.steps` (seed ``--seed``) and records
every band the planner counts (with the early-stop limit it used), then times both
counts over all of them, alternating ``--rounds`` times, checks that they agree on
every band, and prints microseconds a count and the ratio, with the load average.

Usage: ``python benchmarks/bench_dpip_inertia.py [--n 40] [--seed 7] [--rounds 3]``.
"""

from __future__ import annotations

import time

import _steps_cli
import numpy as np

from missionsim.planning import banded
from missionsim.planning.dpip import DPIPPlanner
from missionsim.planning.steps import random_steps


def main(argv=None) -> int:
    args = _steps_cli.parse(argv, 40, 7, "rounds")
    bands = []
    count = banded.negative_eigenvalues

    def record(ab, M, limit=np.inf):
        bands.append((ab.copy(), M, limit))
        return count(ab, M, limit)

    banded.negative_eigenvalues = record
    try:
        planners: dict = {}
        for s in random_steps(np.random.default_rng(args.seed), args.n):
            planners.setdefault(s.nodes, DPIPPlanner(nodes=s.nodes)).plan(s.start, s.target,
                                                                           s.tf)
    finally:
        banded.negative_eigenvalues = count
    if not bands:
        print("no band was counted (every QP's H positive definite)")
        return 0
    same = sum(count(ab, M, lim) == banded._pivot_recursion(ab, M, lim)[1]
               for ab, M, lim in bands)
    t = {"general": [], "dpip": []}
    for _ in range(args.rounds):
        for name, f in (("general", lambda ab, M, lim: banded._pivot_recursion(ab, M, lim)),
                        ("dpip", count)):
            t0 = time.perf_counter()
            for ab, M, lim in bands:
                f(ab, M, lim)
            t[name].append((time.perf_counter() - t0) / len(bands) * 1e6)
    g, d = min(t["general"]), min(t["dpip"])
    print(f"{len(bands)} bands counted in {args.n} plans (median M "
          f"{int(np.median([b[1] for b in bands]))}); counts equal on {same}")
    print(f"general stage recursion {g:.1f} us a count, DPIP's {d:.1f} us "
          f"(best of {args.rounds}): {g / d:.2f}x")
    print(_steps_cli.load_line("after"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
