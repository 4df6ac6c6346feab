"""Wall time of Tables I-XX against a plain per-robot ``lstsq`` loop.

    python benchmarks/bench_robustness.py [--runs 20] [--baseline-runs 1]

*engine*: the default reading's half of ``missionsim reproduce robustness --runs 20``
(which runs every table under two readings), i.e. all 244 cells x ``--runs`` runs (4,880
at 20) of the thesis's method through the batched point-mass model
(``missionsim.pointmass.simulate``).

*baseline*: the same algorithm written plainly: a Python loop over runs, updates and
robots; each robot builds the thesis's D matrix (eqs. 2.2 / 2.7) of the team's latest
readings *centred at itself*, solves it with ``numpy.linalg.lstsq``, repairs the Hessian
with ``numpy.linalg.eigh`` (II.A flip, tol 0.01), takes the capped Newton step (eq. 2.6)
and moves with the same heading, position and sensor errors, drawn from the same
per-run streams in the same order as the engine. It runs ``--baseline-runs`` runs of every
cell (the first of each cell's seeds) and its time per run is extrapolated to the full
reproduction. The two are checked on those same runs. They agree only statistically:
the dynamics amplify rounding differences (an ill-conditioned fit turns a 1e-16 change
into a different step), and where the readings barely determine the quadratic the two
solvers legitimately differ (the baseline's SVD truncates at rcond ~ 1e-15 of an
unscaled, robot-centred D -- on the surround's ring, 15 m from the robot, that drops
real information; the engine's centred, scaled normal equations with a 1e-12 ridge
keep it). So the script prints the fraction of identical runs (overall and in the
perfect-information cells) and the paired mean difference with its standard error.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from missionsim import rng as rngmod
from missionsim.field.light import light_reading, objective
from missionsim.pointmass import RunSpec, rotate, run_uniforms, simulate
from missionsim.reproduce.robustness import all_cells, run_cells, scenario_for
from missionsim.starts import start_positions


def design_row(d: np.ndarray) -> np.ndarray:
    """One row of [D] (eq. 2.7) for the offset ``d`` = reading position - robot."""
    x, y, z = d
    return np.array([1.0, x, y, z, 0.5 * x * x, x * y, x * z, 0.5 * y * y, y * z,
                     0.5 * z * z])


def baseline_step(points, values, center, tol=0.01, max_step=1.0):
    """The thesis's step for one robot: lstsq on D centred at the robot, flip, cap."""
    dmat = np.array([design_row(p - center) for p in points])
    coef = np.linalg.lstsq(dmat, values, rcond=None)[0]
    grad = coef[1:4]
    hess = np.array([[coef[4], coef[5], coef[6]], [coef[5], coef[7], coef[8]],
                     [coef[6], coef[8], coef[9]]])
    lam, vec = np.linalg.eigh(hess)
    if lam[0] < tol:
        hess = vec @ np.diag(np.maximum(np.abs(lam), tol)) @ vec.T
    step = -np.linalg.solve(hess, grad)
    norm = np.linalg.norm(step)
    return step * (max_step / norm) if norm > max_step else step


def baseline_run(scenario, spec: RunSpec) -> int:
    """Updates to convergence of one run (the point-mass model of II.C, plainly)."""
    n, dims, source = scenario.team.size, scenario.dims, scenario.source
    src = np.asarray(source.position_m[:dims])
    draws = run_uniforms(scenario.seed, spec.run, n, dims)  # the engine's numbers
    true = start_positions(scenario.team.start, n, dims, source.position_m,
                           rngmod.stream(scenario.seed, spec.run, "start"))
    noise, pos_err, heading = spec.noise_pct / 100, spec.position_m, np.deg2rad(spec.heading_deg)

    def read(p, u):
        return objective(source.objective, light_reading(source, p) * (1 + noise * u))

    model = scenario.errors.position_model
    if scenario.pool.confine_pointmass:
        raise SystemExit("the baseline does not implement pool.confine_pointmass")
    if model not in ("arrival", "fresh"):
        raise SystemExit(f"the baseline implements position models arrival and fresh, "
                         f"not {model!r}")
    mask = np.ones(dims)
    if scenario.errors.position_axes == "xy" and dims == 3:
        mask[2] = 0.0  # depth is measured
    us, up, uh = next(draws)
    values = np.array([read(true[i], us[i]) for i in range(n)])
    # arrival: the first readings are where the robots are; fresh: misplaced from the start
    points = true.copy() if model == "arrival" else true + pos_err * up * mask
    for k in range(1, scenario.stop.max_updates + 1):
        us, up, uh = next(draws)
        for i in range(n):
            err = pos_err * up[i] * mask
            # both: the robot's fit is centred at where it believes it is, the position
            # it last reported; arrival: its move starts from that update point too
            step = baseline_step(points, values, points[i], scenario.search.repair_tol,
                                 scenario.search.max_step_m)
            base = points[i].copy() if model == "arrival" else true[i]
            true[i] = base + rotate(step[None], np.array([heading * uh[i]]))[0]
            if model == "arrival":  # arrives off by the error, reports the aimed point
                true[i] = true[i] + err
                points[i] = base + step
            else:
                points[i] = true[i] + err
            values[i] = read(true[i], us[i])
        if (np.linalg.norm(true - src, axis=1) <= scenario.stop.radius_m).all():
            return k
    return scenario.stop.max_updates


def subset(runs_per_cell: int, runs: int) -> dict[str, list[RunSpec]]:
    out: dict[str, list[RunSpec]] = {"corner": [], "surround": []}
    for c in all_cells():
        out[c["config"]] += [RunSpec(c["index"] * runs + j, c["noise_pct"], c["position_m"],
                                     c["heading_deg"]) for j in range(runs_per_cell)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20, help="runs per cell (engine)")
    ap.add_argument("--baseline-runs", type=int, default=1, help="runs per cell (baseline)")
    args = ap.parse_args()
    ncells = len(all_cells())
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} "
          "(shared; wall times move with it)")

    start = time.perf_counter()
    table = run_cells(all_cells(), args.runs)
    engine_s = time.perf_counter() - start
    engine_runs = ncells * args.runs
    assert len(table) == ncells

    picked = subset(args.baseline_runs, args.runs)
    base_updates, eng_updates, base_s = [], [], 0.0
    for config, specs in picked.items():
        scenario = scenario_for(config, "thesis", 2003)
        eng_updates.append(simulate(scenario, specs).updates)
        start = time.perf_counter()
        base_updates.append(np.array([baseline_run(scenario, s) for s in specs]))
        base_s += time.perf_counter() - start
    base_runs = sum(len(s) for s in picked.values())
    per_run = base_s / base_runs
    extrapolated = per_run * engine_runs

    print("\n| case | runs | wall s | runs/s | engine speed-up |\n|---|---|---|---|---|")
    print(f"| engine (batched, Tables I-XX) | {engine_runs} | {engine_s:.1f} | "
          f"{engine_runs / engine_s:.0f} | 1.0 |")
    print(f"| baseline, measured ({args.baseline_runs} run/cell) | {base_runs} | "
          f"{base_s:.1f} | {base_runs / base_s:.1f} | {extrapolated / engine_s:.1f} |")
    print(f"| baseline, extrapolated per run | {engine_runs} | {extrapolated:.0f} | "
          f"{1 / per_run:.1f} | {extrapolated / engine_s:.1f} |")
    print(f"\nengine {engine_s:.1f} s (target <= 30 s: {engine_s <= 30}); "
          f"speed-up {extrapolated / engine_s:.1f}x (target >= 10x: "
          f"{extrapolated / engine_s >= 10})")

    b, e = np.concatenate(base_updates), np.concatenate(eng_updates)
    diff = e - b
    print(f"\nagreement on the {base_runs} baseline runs: identical update counts "
          f"{int((diff == 0).sum())}/{base_runs}; mean updates engine "
          f"{e.mean():.2f} vs baseline {b.mean():.2f} (paired difference "
          f"{diff.mean():+.2f} +- {diff.std(ddof=1) / np.sqrt(len(diff)):.2f} s.e.)")
    for config in ("corner", "surround"):  # no cell of Tables I-XX is error-free
        scenario = scenario_for(config, "thesis", 2003)
        clean = [RunSpec(10_000 + i, 0.0, 0.0, 0.0) for i in range(5)]
        res = simulate(scenario, clean)
        base = [baseline_run(scenario, s) for s in clean]
        print(f"perfect information, {config}: lower bound {res.lower_bound.tolist()}, "
              f"engine {res.updates.tolist()}, baseline {base}")


if __name__ == "__main__":
    main()
