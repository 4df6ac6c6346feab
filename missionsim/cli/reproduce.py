"""``missionsim reproduce TARGET``: the thesis's tables and figures beside ours.

Targets: ``robustness`` (Tables I-XX, Ch. II), ``planning`` (Tables XXIV, XXVI-XXX) and
``chapter8`` (DPIP inside the cooperative search, Ch. VIII).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from missionsim.cli import argtypes
from missionsim.cli.options import (
    UsageError,
    add_format,
    add_progress,
    formats,
    show_progress,
)

# Light copies of the reproductions' choices and defaults, so that building the parser
# imports nothing heavy; tests/test_cli_help.py checks that they equal the library's.
#: ``missionsim.reproduce.robustness.METHODS``
METHODS = ("formation", "history", "thesis", "trilateration", "trust_region")
#: ``missionsim.reproduce.robustness.READINGS`` and ``Reading.geometry``
READINGS, GEOMETRY = ("consistent", "printed"), "consistent"
#: ``missionsim.reproduce.robustness.TEAM_SIZE``, ``POSITION_MODEL``, ``POSITION_AXES``
TEAM_SIZE, POSITION_MODEL, POSITION_AXES = 12, "fresh", "xy"
#: the values of ``errors.position_model`` and ``errors.position_axes``
POSITION_MODELS = ("fresh", "arrival", "persistent", "drift", "regressors", "common")
AXES = ("xy", "xyz")
#: ``missionsim.reproduce.planning_tables.TABLES``
TABLES = ("XXIV", "GUESS", "XXVI", "XXVII", "DPIP")
#: the bundled base scenario of ``reproduce chapter8``
CHAPTER8_SCENARIO = "thesis/chapter8_surround_dpip.yaml"
#: ``missionsim.reproduce.chapter8.RUNS``
CHAPTER8_RUNS = 20


def REPLACEABLE(folder) -> bool:  # noqa: N802 - a constant predicate
    """An existing ``--out`` folder a reproduction may replace: one holding an earlier
    reproduction's report."""
    return (Path(folder) / "report.md").is_file()


def register(sub) -> None:
    """Add ``missionsim reproduce`` and its targets."""
    parser = sub.add_parser("reproduce", help="regenerate the thesis's tables")
    targets = parser.add_subparsers(dest="target", metavar="TARGET")
    for add in (_robustness, _planning, _chapter8):
        add(targets)
    parser.set_defaults(func=lambda args: (parser.print_help(sys.stderr), 2)[1])


# ----------------------------------------------------------------------------- robustness

def _robustness(targets) -> None:
    p = targets.add_parser("robustness", help="Tables I-XX (Ch. II), ours beside the thesis's")
    p.add_argument("--runs", type=argtypes.integer(2, 10**6), default=20,
                   help="runs per cell (thesis: 20; a standard deviation needs two)")
    p.add_argument("--out", required=True, type=argtypes.output_dir, help="output folder")
    p.add_argument("--method", default="thesis", choices=METHODS,
                   help="cooperative method (thesis: the thesis's)")
    p.add_argument("--reading", default=GEOMETRY, choices=READINGS,
                   help="geometry reading (docs/interpretation.md)")
    p.add_argument("--seed", type=argtypes.seed, default=2003, help="root seed")
    p.add_argument("--max-updates", type=argtypes.integer(1, 1_000_000), default=500,
                   help="update limit per run")
    p.add_argument("--team-size", type=argtypes.integer(1, 1000), default=TEAM_SIZE,
                   help="robots (12: II.C's 'all 12 robots'; 10 is the other reading)")
    p.add_argument("--position-model", default=POSITION_MODEL, choices=POSITION_MODELS,
                   help="how position error enters (docs/interpretation.md)")
    p.add_argument("--position-axes", default=POSITION_AXES, choices=AXES,
                   help="axes the position error applies to")
    p.add_argument("--confine", action="store_true",
                   help="robots cannot leave the pool (pool.confine_pointmass)")
    p.add_argument("--no-alternate", action="store_true",
                   help="skip re-running out-of-band cells under the other reading")
    add_format(p, "csv", "formats of robustness.* and robustness_alternate.*")
    add_progress(p)
    p.set_defaults(func=cmd_robustness)


def cmd_robustness(args) -> int:
    from missionsim import io
    from missionsim.reproduce import robustness_report
    from missionsim.reproduce.findings import check as check_findings
    from missionsim.reproduce.robustness import (
        BAND,
        LIMIT,
        RobustnessOptions,
        against_bounds,
        contrast,
        with_thesis_method,
    )

    kinds = formats(args)
    if args.confine and args.reading == "printed":
        raise UsageError("--confine cannot be used with --reading printed: its starts are "
                         "6 m above the surface, outside the pool")
    try:
        options = RobustnessOptions(
            args.runs, args.method, args.reading, args.seed, args.max_updates,
            args.team_size, args.position_model, args.position_axes, args.confine,
            alternate=not args.no_alternate)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    reading = options.reading
    out = Path(args.out)
    io.check_dir(out, replaceable=REPLACEABLE)  # refuse a bad --out before the runs
    res = options.reproduce(quiet=not show_progress(args))
    written = []
    with io.atomic_dir(out, replaceable=REPLACEABLE) as work:  # whole or absent
        for prefix, stem in (("", "robustness"), ("other_", "robustness_other_reading")):
            frame = with_thesis_method(res["other" if prefix else "main"],
                                       res.get(f"{prefix}thesis_method"))
            written += io.write_tables(work / stem, frame, kinds)
        if "alternate" in res:
            io.write_tables(work / "robustness_alternate", res["alternate"], kinds)
        io.write_text(work / "report.md", robustness_report.report(res, options))
    written = io.moved(written, work, out)
    print(f"wrote {', '.join(str(w) for w in written)} and {out / 'report.md'}")
    for prefix, rd in (("", reading), ("other_", contrast(reading))):
        frame = res["other" if prefix else "main"]
        ratio = frame["mean"] / frame["thesis_mean"]
        held = check_findings(res.get(f"{prefix}thesis_method", frame))
        print(f"{'default' if not prefix else 'other'} reading ({rd.label()}): "
              f"{int(ratio.between(*BAND).sum())}/{len(frame)} cells within "
              f"{BAND[0]}-{BAND[1]}x of the thesis; unconverged runs: "
              f"{int(frame['unconverged'].sum())}; the thesis's findings (thesis's method): "
              f"{sum(f.holds for f in held)} of {len(held)} hold"
              + "".join(f"; FAILS: {f.name}" for f in held if not f.holds))
        if args.method != "thesis":
            print(f"  method {args.method}, cells with position error <= 1 m: "
                  + "; ".join(f"against {b}: max {v['max']:.3f}, {v['within']}/{v['cells']} "
                              f"<= {LIMIT}" for b, v in against_bounds(frame).items()))
    return 0


# ----------------------------------------------------------------------------- planning

def cmd_planning(args) -> int:
    from missionsim import io
    from missionsim.reproduce import planning_tables

    kinds = formats(args)
    tables = tuple(t.strip().upper() for t in args.tables.split(",")) if args.tables else TABLES
    unknown = [t for t in tables if t not in TABLES]
    if unknown:
        print(f"unknown table(s) {unknown}; choose from {', '.join(TABLES)}")
        return 2
    out = Path(args.out)
    io.check_dir(out, replaceable=REPLACEABLE)  # refuse a bad --out before the solves
    written = []
    with io.atomic_dir(out, replaceable=REPLACEABLE) as work:  # whole or absent
        parts = planning_tables.reproduce(work, seed=args.seed, quick=args.quick,
                                          tables=tables, repeats=args.repeats,
                                          random_trials=args.random_trials,
                                          max_rows=args.max_rows, progress=show_progress(args),
                                          formats=kinds)
        if not args.no_figures and "DPIP" in tables:
            from missionsim.reproduce.planning_figures import figures

            written = figures(parts, work, timing_spacing=args.timing_spacing,
                              progress=show_progress(args))
    print(f"wrote {out / 'planning'}.{{{','.join(kinds)}}} and {out / 'report.md'}")
    if written:
        print(f"wrote {len(written)} figure files: "
              + ", ".join(str(Path(w).name) for w in written))
    return 0


def _planning(targets) -> None:
    p = targets.add_parser("planning", help="Tables XXIV, XXVI-XXX (shooting, GA, DPIP) and "
                           "Figs. 34-37")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the figures (Figs. 34-36 from Table XXVIII's DPIP rows, and "
                   "Fig. 37's timing map, which needs its own DPIP solves)")
    p.add_argument("--timing-spacing", type=argtypes.real(0.01, 1.0, low_open=False),
                   default=0.2, metavar="M", help="grid spacing of Fig. 37's map (m; 0.01-1)")
    p.add_argument("--out", required=True, type=argtypes.output_dir, help="output folder")
    p.add_argument("--seed", type=argtypes.seed, default=0,
                   help="root seed of random guesses and GA")
    p.add_argument("--quick", action="store_true", help="smoke run: 1 GA run a cell, "
                   "2 random guesses, 300 generations")
    p.add_argument("--tables", default="", help=f"comma list of {','.join(TABLES)} "
                   "(default: all)")
    p.add_argument("--repeats", type=argtypes.count, default=None,
                   help="GA runs per cell (default: 10, 1 with --quick)")
    p.add_argument("--random-trials", type=argtypes.count, default=None,
                   help="random first guesses per shooting case (default: 10, 2 with --quick)")
    p.add_argument("--max-rows", type=argtypes.count, default=None,
                   help="first N rows of each table (default: every row)")
    add_format(p, "csv", "formats of planning.*")
    add_progress(p)
    p.set_defaults(func=cmd_planning, draws=True)


# ----------------------------------------------------------------------------- chapter 8

def _chapter8(targets) -> None:
    p = targets.add_parser("chapter8", help="Ch. VIII: DPIP manoeuvres in the cooperative "
                           "search, beside the straight-line (particle) planner")
    p.add_argument("--out", required=True, type=argtypes.output_dir, help="output folder")
    p.add_argument("--runs", type=argtypes.count, default=CHAPTER8_RUNS,
                   help="runs per case and planner (the thesis ran 10)")
    p.add_argument("--scenario", default=CHAPTER8_SCENARIO,
                   help="base scenario: a YAML file or a bundled name")
    p.add_argument("--jobs", type=argtypes.jobs, default=2, help="worker processes")
    p.add_argument("--no-corners", action="store_true", help="skip the corner check")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_format(p, "csv", "formats of chapter8.* and chapter8_corners.*")
    add_progress(p)
    p.set_defaults(func=cmd_chapter8, draws=True)


def cmd_chapter8(args) -> int:
    from tqdm import tqdm

    from missionsim import api, io
    from missionsim.reproduce import chapter8, chapter8_report

    if args.runs < 1:
        raise SystemExit("--runs must be at least 1")
    kinds = formats(args)
    t0 = time.perf_counter()
    scenario = api.scenario_file(args.scenario)
    out = Path(args.out)
    io.check_dir(out, replaceable=REPLACEABLE)  # refuse a bad --out before the runs
    with tqdm(desc="chapter 8 runs", unit="run", file=sys.stderr,
              disable=not show_progress(args)) as bar:
        def progress(case, run):
            bar.set_postfix_str(f"{case} run {run}", refresh=False)
            bar.update(1)

        res = chapter8.reproduce(args.runs, scenario=scenario, corners=not args.no_corners,
                                 jobs=args.jobs, progress=progress)
    with io.atomic_dir(out, replaceable=REPLACEABLE) as work:  # whole or absent
        written = io.write_tables(work / "chapter8", res["surround"], kinds)
        if len(res["corners"]):
            written += io.write_tables(work / "chapter8_corners", res["corners"], kinds)
        if not args.no_figures:
            written += chapter8_report.figures(res, work)
        io.write_text(work / "report.md",
                      chapter8_report.report(res, args, time.perf_counter() - t0))
        written.append(work / "report.md")
    written = io.moved(written, work, out)
    print(f"wrote {', '.join(str(p) for p in written)} in {time.perf_counter() - t0:.0f} s")
    return 0
