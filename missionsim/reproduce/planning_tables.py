"""``missionsim reproduce planning``: the thesis's planning tables beside our numbers.

Writes ``DIR/planning.csv`` (long form: one line per table, case and quantity with the
thesis's value beside ours) and ``DIR/report.md`` (one Markdown table per thesis table).
Covered: Table XXIV (costate shooting, V.D.3) with the guess-rule comparison behind
Tables XXI-XXIII (V.D.1-2), Tables XXVI-XXVII (genetic algorithm, VI.F) and Tables
XXVIII-XXX (DPIP, VII.E, through ``missionsim.planning.dpip.DPIPPlanner``).

Choices the thesis leaves open (see ``docs/variational.md``): the GA's straight line,
left and right turns are ``[0,0,1,0,0]``, ``[pi/2,0,0.3,0.3,0]`` and
``[-pi/2,0,0.3,-0.3,0]`` over 1 s; Table XXVII uses the straight line; the thesis's
single GA runs are replaced by the mean of ``--repeats`` seeded runs.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from missionsim import io
from missionsim.planning.dpip import DPIPPlanner
from missionsim.reproduce.thesis_data import tables

PI2 = float(np.pi / 2)
ORIGIN = np.zeros(5)

# ----------------------------------------------------------------- the thesis's numbers
#: Table XXIV: final [pi/2, pi/2, x, y, z] -> fsolve's multipliers [la, lb, lx, ly, lz].
TABLE_XXIV = [(tuple(r["final_xyz"]), tuple(r["costates"]))
              for r in tables()["shooting"]["XXIV_combined_turn"]]

#: Guess-rule cases of V.D.1-2 (Tables XXI-XXIII and the simple turn): name, start, final, thesis.
GUESS_CASES = [
    ("x-axis line (XXI, XXIII)", ORIGIN, (0, 0, 1, 0, 0),
     "difference rule exact, 7 iterations (XXIII); random: many"),
    ("y-axis line (XXII), facing +y", (PI2, 0, 0, 0, 0), (PI2, 0, 0, 1, 0),
     "difference rule exact (XXIII); random: many"),
    ("simple turn as printed", ORIGIN, (-PI2, 0, 0.3, 0.3, 0),
     "difference rule <= 70; random 60-800"),
    ("simple turn, nose along motion", ORIGIN, (PI2, 0, 0.3, 0.3, 0),
     "difference rule <= 70; random 60-800"),
]

#: Table XXVI: population -> {trajectory: (error, Matlab seconds)}.
TABLE_XXVI = {r["population"]: {k: (r[k]["error"], r[k]["time"]) for k in ("straight", "left",
                                                                         "right")}
              for r in tables()["genetic"]["XXVI_population"]}
GA_TARGETS = {"straight": (0, 0, 1, 0, 0), "left": (PI2, 0, 0.3, 0.3, 0),
              "right": (-PI2, 0, 0.3, -0.3, 0)}

#: Table XXVII (population 20): points -> (time mean, time std, error mean, error std).
TABLE_XXVII = {r["points"]: (r["time_mean"], r["time_std"], r["error_mean"], r["error_std"])
               for r in tables()["genetic"]["XXVII_crossover_points"]}

#: Tables XXVIII-XXX: (table, final [a, b, x, y, z], nodes, tf, iterations, error).
TABLE_DPIP = [(name.split("_")[0], tuple(r["final"]), r["nodes"], r["tf"], r["iterations"],
               r["error"]) for name, rows in tables()["dpip"].items() for r in rows]
COSTATE_NAMES = ("l_alpha", "l_beta", "l_x", "l_y", "l_z")
TABLES = ("XXIV", "GUESS", "XXVI", "XXVII", "DPIP")


# ----------------------------------------------------------------- settings
def settings(quick: bool, repeats: int | None, random_trials: int | None) -> dict:
    """Work sizes: ``--quick`` is a smoke run, the default the full reproduction."""
    return {"repeats": repeats or (1 if quick else 10),
            "random_trials": random_trials or (2 if quick else 10),
            "max_generations": 300 if quick else 2000}


def _fmt(v) -> str:
    return "" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))


def _case(values) -> str:
    return "[" + ", ".join("pi/2" if abs(v - PI2) < 1e-12 else "-pi/2" if abs(v + PI2) < 1e-12
                           else f"{v:g}" for v in values) + "]"


# ----------------------------------------------------------------- shooting (V.D)
def _shoot(guess, start, target, seed=0, run=0):
    from missionsim.planning.shooting import ShootingPlanner

    # the thesis's own problem: no top speed (V.D bounds nothing)
    planner = ShootingPlanner(guess=guess, seed=seed, run=run, u3_max=None)
    return planner.plan(np.asarray(start, float), np.asarray(target, float), 1.0)


def _random_stats(start, target, trials, seed, run0) -> dict:
    runs = [_shoot("random", start, target, seed, run0 + k) for k in range(trials)]
    ok = [m.iterations for m in runs if m.converged]  # evaluations of converged runs only
    if not ok:
        return {"median": None, "min": None, "max": None, "converged": 0, "trials": trials}
    return {"median": statistics.median(ok), "min": min(ok), "max": max(ok),
            "converged": len(ok), "trials": trials}


def _random_text(rnd: dict) -> str:
    if not rnd["converged"]:
        return f"none of {rnd['trials']} converged"
    return (f"{rnd['median']:g} ({rnd['min']}-{rnd['max']}, "
            f"{rnd['converged']}/{rnd['trials']} converged)")


def table_xxiv(cfg, seed, max_rows=None, bar=None) -> tuple[list[dict], list[dict]]:
    """Table XXIV rows (long-form lines, report rows) with the three guess rules."""
    lines, report = [], []
    for i, (xyz, thesis) in enumerate(TABLE_XXIV[:max_rows]):
        target = (PI2, PI2, *xyz)
        diff, sign = _shoot("difference", ORIGIN, target), _shoot("sign", ORIGIN, target)
        rnd = _random_stats(ORIGIN, target, cfg["random_trials"], seed, 1000 * (i + 1))
        ours = diff.info["costates_initial"]
        case = _case(target)
        for name, t, o in zip(COSTATE_NAMES, thesis, ours, strict=True):
            lines.append(_line("XXIV", case, name, t, o, "difference rule"))
        lines += [_line("XXIV", case, f"evaluations_{k}", None, v, "shooting-map integrations")
                  for k, v in (("difference", diff.iterations), ("sign", sign.iterations),
                               ("random_median", rnd["median"]))]
        lines.append(_line("XXIV", case, "random_converged", None, rnd["converged"],
                           f"of {rnd['trials']} random first guesses"))
        lines.append(_line("XXIV", case, "min_u3_mps", None, diff.info["min_u3"],
                           "backward motion if < 0"))
        report.append({"final": case, "thesis": _vec(thesis), "ours": _vec(ours),
                       "max_diff": max(abs(a - b) for a, b in zip(thesis, ours, strict=True)),
                       "error": diff.constraint_error, "diff": diff.iterations,
                       "sign": sign.iterations,
                       "random": _random_text(rnd), "min_u3": diff.info["min_u3"]})
        _tick(bar)
    return lines, report


def guess_rules(cfg, seed, max_rows=None, bar=None) -> tuple[list[dict], list[dict]]:
    """The iteration claims of V.D.1-2 (Tables XXI-XXIII, the simple turn)."""
    lines, report = [], []
    for i, (name, start, target, thesis) in enumerate(GUESS_CASES[:max_rows]):
        diff, sign = _shoot("difference", start, target), _shoot("sign", start, target)
        rnd = _random_stats(start, target, cfg["random_trials"], seed, 100000 + 1000 * i)
        lines += [_line("XXI-XXIII", name, f"evaluations_{k}", None, v, thesis)
                  for k, v in (("difference", diff.iterations), ("sign", sign.iterations),
                               ("random_median", rnd["median"]), ("random_min", rnd["min"]),
                               ("random_max", rnd["max"]),
                               ("random_converged", rnd["converged"]))]
        report.append({"case": name, "final": _case(target), "thesis": thesis,
                       "diff": f"{diff.iterations}{'' if diff.converged else ' (failed)'}",
                       "sign": f"{sign.iterations}{'' if sign.converged else ' (failed)'}",
                       "random": _random_text(rnd),
                       "costates": _vec(diff.info["costates_initial"]),
                       "min_u3": diff.info["min_u3"]})
        _tick(bar)
    return lines, report


# ----------------------------------------------------------------- genetic algorithm (VI.F)
def _ga_runs(cfg, seed, run0, target, **options) -> list:
    from missionsim.planning.genetic import GeneticPlanner

    # the thesis's own problem: no top speed (VI.E bounds nothing)
    return [GeneticPlanner(seed=seed, run=run0 + k, max_generations=cfg["max_generations"],
                           u3_max=None, **options).plan(ORIGIN, np.asarray(target, float), 1.0)
            for k in range(cfg["repeats"])]


def _mean_std(values) -> tuple[float, float]:
    vals = [float(v) for v in values]
    return statistics.fmean(vals), (statistics.stdev(vals) if len(vals) > 1 else 0.0)


def table_xxvi(cfg, seed, max_rows=None, bar=None) -> tuple[list[dict], list[dict]]:
    """Table XXVI: population size against error and time, three trajectories."""
    lines, report = [], []
    for i, (pop, cells) in enumerate(list(TABLE_XXVI.items())[:max_rows]):
        row = {"population": pop}
        for j, (traj, (t_err, t_sec)) in enumerate(cells.items()):
            runs = _ga_runs(cfg, seed, 200000 + 10000 * i + 1000 * j, GA_TARGETS[traj],
                            population=pop)
            err, err_sd = _mean_std(m.info["combined_error"] for m in runs)
            sec, _ = _mean_std(m.seconds for m in runs)
            gens, _ = _mean_std(m.info["generations"] for m in runs)
            case = f"population {pop}, {traj}"
            lines += [_line("XXVI", case, "error", t_err, err, f"mean of {len(runs)} runs"),
                      _line("XXVI", case, "seconds", t_sec, sec, "thesis: Matlab seconds"),
                      _line("XXVI", case, "generations", None, gens, "")]
            row[traj] = (t_err, err, err_sd, t_sec, sec, gens)
            _tick(bar)
        report.append(row)
    return lines, report


def table_xxvii(cfg, seed, max_rows=None, bar=None) -> tuple[list[dict], list[dict]]:
    """Table XXVII: crossover points (population 20, straight line)."""
    lines, report = [], []
    for i, (points, thesis) in enumerate(list(TABLE_XXVII.items())[:max_rows]):
        runs = _ga_runs(cfg, seed, 300000 + 1000 * i, GA_TARGETS["straight"], population=20,
                        crossover_points=points)
        sec = _mean_std(m.seconds for m in runs)
        err = _mean_std(m.info["combined_error"] for m in runs)
        gens = _mean_std(m.info["generations"] for m in runs)
        case = f"{points} crossover points"
        for q, t, o in zip(("time_mean_s", "time_std_s", "error_mean", "error_std"), thesis,
                           (*sec, *err), strict=True):
            lines.append(_line("XXVII", case, q, t, o, f"{len(runs)} runs, population 20"))
        lines.append(_line("XXVII", case, "generations_mean", None, gens[0], ""))
        report.append({"points": points, "thesis": thesis, "ours": (*sec, *err),
                       "gens": gens[0]})
        _tick(bar)
    return lines, report


# ----------------------------------------------------------------- DPIP (VII.E)
def table_dpip(cfg, seed, max_rows=None, bar=None) -> tuple[list[dict], list[dict]]:
    """Tables XXVIII-XXX through ``DPIPPlanner(nodes=...)``."""
    lines, report = [], []
    for table, final, nodes, tf, t_it, t_err in TABLE_DPIP[:max_rows]:
        case = _case(final)
        # the thesis's problem (u3 bounded from below only: no top speed) and its first
        # guess (VII.D), from which its iterations are counted
        m = DPIPPlanner(nodes=nodes, u3_max=None, first_guess="thesis").plan(
            ORIGIN, np.asarray(final, float), float(tf))
        min_u3 = float(np.min(np.asarray(m.controls)[:, 2]))
        note = f"nodes {nodes}, tf {tf} s; {m.reason}"
        lines += [_line(table, case, "iterations", t_it, m.iterations, note),
                  _line(table, case, "error", t_err, m.constraint_error, note),
                  _line(table, case, "cost", None, m.cost, note),
                  _line(table, case, "converged", None, bool(m.converged), note),
                  _line(table, case, "min_u3_mps", None, min_u3, note),
                  _line(table, case, "seconds", None, m.seconds, note)]
        report.append({"table": table, "final": case, "nodes": nodes, "tf": tf,
                       "thesis": (t_it, t_err), "m": m, "min_u3": min_u3})
        _tick(bar)
    return lines, report


# ----------------------------------------------------------------- output
def _line(table, case, quantity, thesis, ours, note) -> dict:
    return {"table": table, "case": case, "quantity": quantity,
            "thesis": np.nan if thesis is None else thesis,
            "ours": np.nan if ours is None else ours, "note": note}


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.2f}" for x in v) + "]"


def _tick(bar) -> None:
    if bar is not None:
        bar.update(1)


def _md(header: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_fmt(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def render_report(parts: dict, cfg: dict, seed: int) -> str:
    """Markdown: one section per thesis table, ours beside the thesis's."""
    s = [f"# Planning tables reproduced (seed {seed}, {cfg['repeats']} GA runs a cell, "
         f"{cfg['random_trials']} random shooting guesses a case)", "",
         "Iterations of shooting are evaluations of the shooting map (integrations of the "
         "Hamiltonian system over tf, finite-difference Jacobians included), as fsolve's "
         "funcCount; the random column gives the median and range over the random first "
         "guesses that converged, and how many did. GA and shooting seconds are this "
         "machine's wall clock; the thesis's seconds are Matlab's (2003).", ""]
    if "XXIV" in parts:
        s += ["## Table XXIV - combined turn to [pi/2, pi/2, x, y, z] in 1 s (shooting)", "",
              _md(["final", "thesis lambdas", "ours (difference rule)", "max |diff|",
                   "final error", "evals diff", "evals sign", "evals random median (range)",
                   "min u3 (m/s)"],
                  [[r["final"], r["thesis"], r["ours"], r["max_diff"], r["error"], r["diff"],
                    r["sign"], r["random"], r["min_u3"]] for r in parts["XXIV"]]), ""]
    if "GUESS" in parts:
        s += ["## Tables XXI-XXIII and V.D.2 - first-guess rules (shooting, 1 s)", "",
              _md(["case", "final", "thesis", "evals difference", "evals sign",
                   "evals random median (range)", "costates (difference)", "min u3"],
                  [[r["case"], r["final"], r["thesis"], r["diff"], r["sign"], r["random"],
                    r["costates"], r["min_u3"]] for r in parts["GUESS"]]), ""]
    if "XXVI" in parts:
        rows = []
        for r in parts["XXVI"]:
            for traj in ("straight", "left", "right"):
                t_err, err, sd, t_sec, sec, gens = r[traj]
                rows.append([r["population"], traj, t_err, f"{err:.4f} +- {sd:.4f}", t_sec,
                             f"{sec:.2f}", f"{gens:.0f}"])
        s += ["## Table XXVI - GA population size", "",
              _md(["population", "trajectory", "thesis error", "our error (mean +- sd)",
                   "thesis s (Matlab)", "our s", "our generations"], rows), ""]
    if "XXVII" in parts:
        s += ["## Table XXVII - GA crossover points (population 20, straight line)", "",
              _md(["points", "thesis time mean/std (s)", "our time mean/std (s)",
                   "thesis error mean/std", "our error mean/std", "our generations"],
                  [[r["points"], f"{r['thesis'][0]} / {r['thesis'][1]}",
                    f"{r['ours'][0]:.2f} / {r['ours'][1]:.2f}",
                    f"{r['thesis'][2]} / {r['thesis'][3]}",
                    f"{r['ours'][2]:.4f} / {r['ours'][3]:.4f}", f"{r['gens']:.0f}"]
                   for r in parts["XXVII"]]), ""]
    if "DPIP" in parts:
        s += _dpip_section(parts["DPIP"])
    return "\n".join(s) + "\n"


def _dpip_section(rows) -> list[str]:
    out = []
    for r in rows:
        m = r["m"]
        ours = [m.iterations, m.constraint_error, m.converged, m.cost, r["min_u3"],
                f"{m.seconds * 1e3:.1f}"]
        out.append([r["table"], r["final"], r["nodes"], r["tf"], r["thesis"][0],
                    r["thesis"][1], *ours])
    return ["## Tables XXVIII-XXX - DPIP", "",
            _md(["table", "final", "nodes", "tf (s)", "thesis iterations", "thesis error",
                 "our iterations", "our error", "converged", "cost", "min u3", "ms"], out), ""]


BUILDERS = {"XXIV": (table_xxiv, len(TABLE_XXIV)), "GUESS": (guess_rules, len(GUESS_CASES)),
            "XXVI": (table_xxvi, 3 * len(TABLE_XXVI)), "XXVII": (table_xxvii, len(TABLE_XXVII)),
            "DPIP": (table_dpip, len(TABLE_DPIP))}


def reproduce(out: Path, *, seed: int = 0, quick: bool = False, tables=TABLES,
              repeats: int | None = None, random_trials: int | None = None,
              max_rows: int | None = None, progress: bool = True,
              formats: tuple[str, ...] = ("csv",)) -> dict:
    """Run the chosen tables and write ``planning.csv`` (and/or ``.parquet``: ``formats``)
    and ``report.md`` under ``out``."""
    cfg = settings(quick, repeats, random_trials)
    total = sum(min(n, (max_rows or n) * (3 if t == "XXVI" else 1))
                for t, (_, n) in BUILDERS.items() if t in tables)
    lines, parts = [], {}
    with tqdm(total=total, desc="reproduce planning", disable=not progress,
              file=sys.stderr) as bar:
        for name in tables:
            table_lines, parts[name] = BUILDERS[name][0](cfg, seed, max_rows, bar)
            lines += table_lines
    out = Path(out)
    io.write_tables(out / "planning", pd.DataFrame(lines, columns=list(_line(0, 0, 0, 0, 0, 0))),
                    formats)
    io.write_text(out / "report.md", render_report(parts, cfg, seed))
    return parts
