"""What DPIP's first guesses cost before a plan, against the plan itself (same run).

Draws ``--n`` steps from :mod:`missionsim.planning.steps` (seed ``--seed``) and, for each,
interleaved in one process: the first guesses the planner builds before its first SQP
iteration (``DPIPPlanner._first_guesses``: the manoeuvre library's warm starts, and
whatever the later tiers build up front; the best of ``--repeats`` and, beside it, the
first of those calls), the library query alone (:func:`library.warm_starts`, best of
``--repeats``), and one whole plan
(``plan``, after ``prepare``: the discretisation's set-up not timed). Prints medians,
means and p90s and the ratio of the guesses' time to the plan's (the baseline measured
in the same run), with the load average before and after.

Usage: ``python benchmarks/bench_dpip_guesses.py [--n 200] [--seed 20261217] [--repeats 3]``.
"""

from __future__ import annotations

import time

import _steps_cli
import numpy as np

from missionsim.planning import library
from missionsim.planning.dpip import DPIPPlanner
from missionsim.planning.steps import random_steps


def _timed(repeats: int, f, *args) -> tuple[float, float]:
    """(first call, best of ``repeats`` calls) of f(*args), in s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f(*args)
        times.append(time.perf_counter() - t0)
    return times[0], min(times)


def main(argv=None) -> int:
    args = _steps_cli.parse(argv, 200, 20261217, "repeats")
    if library.available():
        library.load().shapes  # noqa: B018 - the one-off load is not a plan's cost
    planners: dict = {}
    t_guess, t_first, t_query, t_plan = [], [], [], []
    for s in random_steps(np.random.default_rng(args.seed), args.n):
        p = planners.setdefault(s.nodes, DPIPPlanner(nodes=s.nodes))
        p.prepare(s.tf)
        lo, hi = p._bounds()
        M = s.nodes - 1
        first, best = _timed(args.repeats, p._first_guesses, s.start, s.target, M, s.tf,
                             lo, hi)
        t_first.append(first)
        t_guess.append(best)
        t_query.append(_timed(args.repeats, library.warm_starts,
                              library.body_frame(s.start, s.target), s.tf, s.nodes)[1])
        t_plan.append(p.plan(s.start, s.target, s.tf).seconds)
    ms = {k: 1e3 * np.array(v) for k, v in
          (("first guesses", t_guess), ("(first call)", t_first),
           ("library query", t_query), ("plan", t_plan))}
    print(f"{'':16s} {'median ms':>10s} {'mean ms':>9s} {'p90 ms':>8s}")
    for k, v in ms.items():
        print(f"{k:16s} {np.median(v):10.3f} {v.mean():9.3f} {np.percentile(v, 90):8.3f}")
    g, pl = ms["first guesses"], ms["plan"]
    print(f"first guesses / plan: mean {g.mean() / pl.mean():.3f}, median of per-step "
          f"ratios {np.median(g / pl):.3f} ({args.n} steps, seed {args.seed})")
    print(_steps_cli.load_line("after"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
