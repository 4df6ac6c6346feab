"""``missionsim plan``, ``plot-manoeuvre`` and ``timing-map``: the manoeuvre planners."""

from __future__ import annotations

import sys

from missionsim.cli import argtypes
from missionsim.cli.options import add_format, add_progress, formats, show_progress, working


def _add_problem_arguments(p):
    p.add_argument("--final", required=True, type=argtypes.state,
                   help="target state alpha,beta,x,y,z (rad, m)")
    p.add_argument("--start", default="0,0,0,0,0", type=argtypes.state,
                   help="start state alpha,beta,x,y,z (rad, m)")
    p.add_argument("--nodes", type=argtypes.nodes, default=25,
                   help="number of nodes N (DPIP; 3-5,000)")
    p.add_argument("--tf", type=argtypes.real(0.0, 1e6), default=None,
                   help="final time (s); default: the eqs. 8.2-8.3 rule")
    p.add_argument("--method", default="dpip",
                   choices=["dpip", "shooting", "genetic", "straight"], help="the planner")
    p.add_argument("--max-iterations", type=argtypes.iterations, default=None,
                   help="iteration limit of the planner (default: the planner's own)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="seed for randomised planners")


def register(subparsers) -> None:
    p = subparsers.add_parser("plan", help="plan one manoeuvre and print it")
    _add_problem_arguments(p)
    add_progress(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--format", choices=("text", "json"), default="text",
                     help="what is printed: the table of states and controls, or JSON")
    fmt.add_argument("--json", dest="format", action="store_const", const="json",
                     help="same as --format json")
    p.set_defaults(func=_cmd_plan)

    p = subparsers.add_parser("plot-manoeuvre", help="draw a manoeuvre like Figs. 34-36 (PNG)")
    _add_problem_arguments(p)
    p.add_argument("--out", required=True, type=argtypes.output_file, help="PNG path")
    add_progress(p)
    p.set_defaults(func=_cmd_plot, draws=True)

    p = subparsers.add_parser("timing-map", help="Fig. 37 from DPIP solves (PNG + CSV)")
    p.add_argument("--out", required=True, type=argtypes.output_dir, help="output folder")
    p.add_argument("--spacing", type=argtypes.real(0.01, 100.0, low_open=False), default=0.2,
                   help="grid spacing (m; 0.01-100)")
    p.add_argument("--nodes", type=argtypes.nodes, default=25,
                   help="number of nodes N of each DPIP solve (3-5,000)")
    p.add_argument("--max-iterations", type=argtypes.iterations, default=10,
                   help="a tf counts as enough if DPIP converges within this many iterations")
    add_format(p, "csv", "formats of timing_map.*")
    add_progress(p)
    p.set_defaults(func=_cmd_timing_map, draws=True)


def _planner(args):
    from missionsim.planning import get_planner

    options = {}
    if args.method == "dpip":
        options["nodes"] = args.nodes
    if args.max_iterations is not None and args.method != "straight":
        options["max_iterations"] = args.max_iterations
    try:
        return get_planner(args.method, **options)
    except TypeError:  # a planner with other option names: fall back on its defaults
        return get_planner(args.method)


def _solve(args):
    from missionsim.planning.timing import integration_time

    start, target = args.start, args.final
    tf = args.tf if args.tf is not None else integration_time(start, target)
    return _planner(args).plan(start, target, tf)


def _solve_or_report(args, command: str):
    """The manoeuvre, or None after printing why it could not be planned."""
    try:
        with working(f"{command}: {args.method}", show_progress(args)):
            return _solve(args)
    except (ValueError, ImportError) as exc:
        print(f"{command}: {exc}", file=sys.stderr)
        return None


def _cmd_plan(args) -> int:
    m = _solve_or_report(args, "plan")
    if m is None:
        return 2
    if args.format == "json":
        from missionsim import io

        print(io.dumps(m.to_dict()))  # strict JSON: null for NaN/inf
    else:
        print(f"method {m.method}: converged={m.converged} ({m.reason})")
        print(f"cost {m.cost:.6f}, iterations {m.iterations}, final-constraint error "
              f"{m.constraint_error:.2e}, {m.seconds * 1e3:.1f} ms")
        print("   t (s)    alpha     beta        x        y        z |      u1      u2      u3")
        import numpy as np

        controls = np.asarray(m.controls)
        for k, (t, q) in enumerate(zip(m.times, m.states, strict=True)):
            u = controls[min(k, len(controls) - 1)] if k < len(controls) else None
            tail = "" if u is None else " | " + " ".join(f"{v:7.3f}" for v in u)
            print(f"{t:8.3f} " + " ".join(f"{v:8.4f}" for v in q) + tail)
    return 0 if m.converged else 1


def _cmd_plot(args) -> int:
    from missionsim.planning.plot import plot_manoeuvre

    m = _solve_or_report(args, "plot-manoeuvre")
    if m is None:
        return 2
    plot_manoeuvre(m, args.out)
    print(f"wrote {args.out} (converged={m.converged}, cost {m.cost:.4f})")
    return 0


def _cmd_timing_map(args) -> int:
    from pathlib import Path

    from missionsim import io
    from missionsim.planning.plot import plot_timing_map
    from missionsim.reproduce.timing_map import timing_map_frame

    kinds = formats(args)
    out = Path(args.out)
    replaceable = io.holds("timing_map.png")
    io.check_dir(out, replaceable=replaceable)  # refuse a bad --out before the solves
    frame = timing_map_frame(args.spacing, args.nodes, args.max_iterations,
                             progress=show_progress(args))
    with io.atomic_dir(out, replaceable=replaceable) as work:  # whole or absent
        io.write_tables(work / "timing_map", frame, kinds)
        plot_timing_map(frame, work / "timing_map.png")
    agree = float((frame["tf_rule"] == frame["tf_needed"]).mean())
    print(f"wrote {out / 'timing_map'}.{{{','.join(kinds)}}} and {out / 'timing_map.png'}: "
          f"{len(frame)} points, rule agrees with the solves at {agree:.0%}")
    return 0
