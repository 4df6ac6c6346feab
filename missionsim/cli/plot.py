"""``missionsim plot``: a run's trajectories (top and side views) or timeline (PNG)."""

from __future__ import annotations

import sys
from pathlib import Path

from missionsim.cli import argtypes
from missionsim.cli.options import UsageError, add_progress, show_progress, working


def register(sub) -> None:
    p = sub.add_parser("plot", help="draw a run's trajectories (top and side views, PNG) or, "
                       "with --timeline, its per-vehicle timeline")
    p.add_argument("run_dir", help="a folder written by 'missionsim run'")
    p.add_argument("--out", default=None, type=argtypes.output_file,
                   help="PNG path (default RUN_DIR/trajectories.png, "
                   "or RUN_DIR/timeline.png with --timeline)")
    p.add_argument("--timeline", action="store_true",
                   help="per vehicle: fixes, sampling windows, broadcasts, receptions, "
                   "collisions, losses, manoeuvres")
    p.add_argument("--window", default=None, metavar="T0:T1",
                   help="time window of the timeline in s (default: 12 cycles from one "
                   "cycle before the first broadcast)")
    add_progress(p)
    p.set_defaults(func=cmd_plot, draws=True)


def _window(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    a, sep, b = text.partition(":")
    try:
        t0, t1 = float(a), float(b)
    except ValueError:
        t0 = t1 = float("nan")
    if not sep or not (t0 < t1):
        raise ValueError(f"--window {text!r}: expected T0:T1 with T0 < T1 (s)")
    return t0, t1


def check_run_dir(run_dir: Path) -> None:
    """Raise :class:`UsageError` unless ``run_dir`` holds a complete, readable run."""
    import json

    import pyarrow.parquet as pq

    if not run_dir.exists():
        raise UsageError(f"{run_dir}: no such folder")
    if not run_dir.is_dir():
        raise UsageError(f"{run_dir}: a file, not a folder written by 'missionsim run'")
    missing = [n for n in ("events.parquet", "summary.json") if not (run_dir / n).is_file()]
    if missing:
        raise UsageError(f"{run_dir}: not a complete run folder (no {' or '.join(missing)}; "
                         "an interrupted or different command?)")
    try:
        pq.read_metadata(run_dir / "events.parquet")
        json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise UsageError(f"{run_dir}: unreadable run files (half-written?): {exc}") from None


def cmd_plot(args) -> int:
    run_dir = Path(args.run_dir)
    check_run_dir(run_dir)
    default = "timeline.png" if args.timeline else "trajectories.png"
    out = Path(args.out) if args.out else run_dir / default
    if out.is_dir():
        raise UsageError(f"--out {out}: a folder; give the PNG file's path")
    try:
        with working(f"drawing {out.name}", show_progress(args)):
            if args.timeline:
                from missionsim.analysis.timeline import plot_timeline

                try:
                    plot_timeline(run_dir, out, _window(args.window))
                except ValueError as exc:
                    print(f"missionsim plot: {exc}", file=sys.stderr)
                    return 2
            else:
                from missionsim.analysis.plots import plot_trajectories

                plot_trajectories(run_dir, out)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    print(f"wrote {out}")
    return 0
