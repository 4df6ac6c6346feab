"""``missionsim run``: one scenario, one run; writes events.parquet and summary.json."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from missionsim.cli import argtypes
from missionsim.cli.options import UsageError, add_format, add_progress, formats, show_progress


def register(sub) -> None:
    p = sub.add_parser("run", help="run one scenario; write events.parquet and summary.json")
    p.add_argument("scenario", help="scenario: a YAML file or a bundled name such as thesis/corner")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--run", type=argtypes.seed, default=0,
                   help="run index (seeds stream (seed, run))")
    p.add_argument("--seed", type=argtypes.seed, default=None,
                   help="root seed (default: the scenario's)")
    add_format(p, "parquet", "formats of the event log (events.parquet, events.csv)")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="override one scenario value (repeatable)")
    add_progress(p)
    p.set_defaults(func=cmd_run)


def parse_sets(items: list[str]) -> tuple[dict, dict]:
    """``["a.b=3", ...]`` -> ``({"a.b": 3}, {"a.b": "3"})``: the values, YAML-parsed, and
    the texts as typed."""
    from missionsim.errors import Problem, ScenarioError
    from missionsim.scenario import parse_value

    out, texts = {}, {}
    for item in items:
        path, sep, value = item.partition("=")
        path = path.strip()
        if not sep or not path:
            raise ScenarioError([Problem("--set", None, item, "expected PATH=VALUE")])
        if path in out:
            raise ScenarioError([Problem(f"--set {item}", None, path,
                                         f"already set (--set {path}={texts[path]})")])
        out[path], texts[path] = parse_value(value, path), value.strip()
    return out, texts


def cmd_run(args) -> int:
    from missionsim import api, io
    from missionsim.batch.runner import is_run_folder

    overrides, texts = parse_sets(args.set)
    if args.seed is not None:
        overrides["seed"], texts["seed"] = args.seed, str(args.seed)
    scenario = api.load(args.scenario, overrides, texts)
    kinds = formats(args)
    if args.run < 0:
        raise UsageError(f"--run {args.run}: a run index is >= 0")
    out = Path(args.out)
    try:  # refuse an unusable --out before the simulation, not after it
        io.check_dir(out, replaceable=is_run_folder)
    except (io.OutputError, OSError) as exc:
        print(f"missionsim run: --out: {exc}", file=sys.stderr)
        return 2
    result = api.run(scenario, args.run, out=out, formats=kinds, progress=show_progress(args))
    row, events = result.summary, result.events
    state = "converged" if row.get("converged") else "NOT converged"
    detail = f"after {row.get('updates')} updates" if "updates" in row else ""
    if _finite(row.get("t_converged_s")):
        detail = f"at t = {row['t_converged_s']:.0f} s ({row.get('updates')} team updates)"
    elif row.get("reason"):
        detail = f"({row['reason']})"
    print(f"{scenario.name}: {state} {detail}; wrote {len(events)} events, the summary and "
          f"the resolved scenario to {out}")
    return 0


def _finite(x) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)
