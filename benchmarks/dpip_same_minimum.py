"""How close exploring starts that find a cheaper minimum come to the incumbent.

DPIP stops an exploring start (one run after another start has converged, the incumbent)
as "converging to the minimum already found" once it is feasible to
``same_minimum_feasibility`` and its controls are within ``same_minimum`` times
max(1, max |u_incumbent|) of the incumbent's (``DPIPPlanner._explore_stop``). A start
that goes on to a cheaper minimum must never meet that test, or the cheaper minimum is
lost. This script plans ``--n`` steps of :func:`missionsim.planning.steps.random_steps`
(seed ``--seed``, offsets ``--radius`` m) with every exploring stop off (``explore_cut``,
``explore_iterations`` and ``same_minimum`` None, and the dearer-minimum stop skipped), so
each start's whole history is seen, and for every start that converged more than 1e-6
relative below its incumbent (a winner) takes the closest relative distance of its
iterates to the incumbent's controls among those feasible to each of 1e-2, 1e-3 and 1e-4.
It prints the closest winners and, for each ``--rule GAP,FEASIBILITY``, how many winners
that rule would have stopped (it must be 0 for the rule to be safe on these steps).

Usage: ``python benchmarks/dpip_same_minimum.py [--n 300] [--seed 305]
[--radius 0.01 0.3] [--rule 1e-2,1e-3 ...]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field

import numpy as np
from _steps_cli import load_line

from missionsim.planning.dpip import DPIPPlanner
from missionsim.planning.steps import random_steps

FEASIBILITIES = (1e-2, 1e-3, 1e-4)


@dataclass
class _Uncut(DPIPPlanner):
    """DPIP with the exploring stops off, recording each exploring start's iterates."""

    iterates: list = field(default_factory=list, repr=False)
    winners: list = field(default_factory=list, repr=False)

    def _explore_stop(self, it, cost, feasibility, U, incumbent) -> str:
        gap = float(np.max(np.abs(U - incumbent.controls)))
        self.iterates.append((feasibility, gap / max(1.0, float(np.max(np.abs(
            incumbent.controls))))))
        return ""

    def _solve(self, disc, start, target, U, lo, hi, t0, incumbent=None, nu0=None):
        self.iterates = []
        m = super()._solve(disc, start, target, U, lo, hi, t0, incumbent, nu0)
        if incumbent is not None and m.converged and m.cost < incumbent.cost * (1 - 1e-6):
            self.winners.append((m.cost / incumbent.cost, list(self.iterates)))
        return m


def closest(iterates, feasibility: float) -> float:
    """The smallest relative gap among the iterates feasible to ``feasibility``."""
    return min((g for f, g in iterates if f <= feasibility), default=np.inf)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=305)
    ap.add_argument("--radius", type=float, nargs=2, default=(0.01, 0.3),
                    metavar=("LOW", "HIGH"))
    ap.add_argument("--rule", action="append", default=None,
                    help="GAP,FEASIBILITY of a same-minimum rule to check "
                         "(default 1e-2,1e-3 and 0.1,1e-2)")
    args = ap.parse_args(argv)
    rules = []
    for text in args.rule or ["1e-2,1e-3", "0.1,1e-2"]:
        try:
            gap, feas = (float(x) for x in text.split(","))
        except ValueError:
            ap.error(f"--rule {text}: give GAP,FEASIBILITY")
        rules.append((gap, feas))
    print(load_line("before"))
    try:
        steps = random_steps(np.random.default_rng(args.seed), args.n, args.radius)
    except ValueError as exc:
        ap.error(str(exc))
    planners: dict[int, _Uncut] = {}
    found = []
    t0 = time.process_time()
    for i, s in enumerate(steps):
        p = planners.setdefault(s.nodes, _Uncut(nodes=s.nodes, explore_cut=None,
                                                explore_iterations=None, same_minimum=None))
        p.winners = []
        p.plan(s.start, s.target, s.tf)
        found += [(i, s.nodes, ratio, its) for ratio, its in p.winners]
    print(f"# {args.n} steps, seed {args.seed}, {args.radius[0]:g}-{args.radius[1]:g} m: "
          f"{len(found)} winners, {time.process_time() - t0:.1f} CPU s")
    print("# closest relative gap of a winner's iterates feasible to " +
          ", ".join(f"{f:g}" for f in FEASIBILITIES))
    for f in FEASIBILITIES:
        rows = sorted(found, key=lambda w: closest(w[3], f))[:3]
        print(f"feasible to {f:g}: " + "; ".join(
            f"step {i} (N {n}, cost {r:.5f} x) {closest(its, f):.3g}"
            for i, n, r, its in rows))
    for gap, feas in rules:
        hit = [i for i, _, _, its in found if any(f <= feas and g <= gap for f, g in its)]
        print(f"rule gap {gap:g}, feasibility {feas:g}: stops {len(hit)} of {len(found)} "
              f"winners {hit}")
    print(load_line("after"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
