"""Which rule moves the delivery-volume optimum: a factorial of mission rules x delivery level.

    python analysis/rule_factorial.py DIR [DIR ...] --levels 1,0.75,0.25 --prefix RF
        [--fill PATH=VALUE ...] [--baseline "step_bounds=clip leash_alpha=0"]

``DIR`` is a ``missionsim sweep`` folder (its ``results.csv``) of the ideal channel thinned
to delivery levels q (``mission.comms.protocol`` = ``{kind: ideal, keep_probability: q}``,
q = 1 the full channel) under one or more settings of the rules (``mission.step_bounds``,
``mission.recovery.leash_alpha``, or any other path given with ``--fill``). Folders made by
one code, or by codes that give the same runs, are pooled. A folder that did not sweep a
rule path (its column absent) holds the value given by ``--fill PATH=VALUE`` (e.g. the
scenario file's own setting), so runs measured earlier can fill the factorial's cell they
belong to.

Each *cell* is one combination of the rule values. Runs are paired by run index (the same
starts and error draws at every cell and level). Three tables:

- ``PREFIX``: each cell and level: runs, converged with its 95 % Wilson interval, the
  median convergence time over every run (a run that did not converge counts at its end
  time, a lower bound) with its bootstrap 95 % interval, the median information age;
- ``PREFIX`` + ``P``: within each cell, each level against the full channel (q = 1,
  where the cell has it) and the two extreme thinned levels against each other (the
  lowest minus the highest below 1: negative when thinning further is faster), run by run
  (``missionsim.analysis.paired.paired_stats``);
- ``PREFIX`` + ``C``: each cell against the baseline cell at each level, run by run (what
  the rules change at a fixed delivery level);
- ``PREFIX`` + ``I``: the interaction: for each cell against the baseline cell, the run's
  contrast (lowest level minus highest thinned level, and lowest level minus the full
  channel) minus the same run's contrast in the baseline cell, with the median of those
  differences of differences, its bootstrap 95 % interval and the sign test. A rule that
  moves the optimum towards fewer deliveries makes the first negative.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from missionsim.analysis.censored import bootstrap_median_ci, censored_times
from missionsim.analysis.convergence import wilson
from missionsim.analysis.paired import paired_stats

PROTOCOL = "mission.comms.protocol"
RULES = ("mission.step_bounds", "mission.recovery.leash_alpha")


def level_of(section) -> float:
    """The delivery level q of an ideal-channel section (JSON text; 1 when unthinned)."""
    value = json.loads(section) if isinstance(section, str) else section
    if value.get("kind") != "ideal":
        raise ValueError(f"not an ideal channel: {section!r}")
    return float(value.get("keep_probability", 1.0))


def load(folders, fills: dict[str, str]) -> pd.DataFrame:
    """The pooled runs of ``folders`` with ``q`` and one column per rule path; a missing
    rule column is filled from ``fills`` (an error if neither)."""
    frames = []
    for f in folders:
        frame = pd.read_csv(Path(f) / "results.csv")
        for path in (*RULES, *fills):
            if path not in frame:
                if path not in fills:
                    raise SystemExit(f"{f}: no column {path!r}; give --fill {path}=VALUE")
                frame[path] = fills[path]
            frame[path] = frame[path].astype(str)
        frames.append(frame)
    frame = pd.concat(frames, ignore_index=True)
    frame["q"] = frame[PROTOCOL].map(level_of)
    paths = [p for p in dict.fromkeys((*RULES, *fills))]
    frame["cell"] = frame[paths].apply(
        lambda r: " ".join(f"{p.rsplit('.', 1)[-1]}={r[p]}" for p in paths), axis=1)
    frame["t_s"] = censored_times(frame)
    dup = frame.duplicated(["cell", "q", "run"])
    if dup.any():
        raise SystemExit(f"{int(dup.sum())} duplicate runs (cell, q, run): pool each once")
    return frame


def _times(frame: pd.DataFrame, cell: str, q: float) -> pd.Series:
    rows = frame[(frame["cell"] == cell) & (frame["q"] == q)]
    return rows.set_index("run")["t_s"]


def _pair(a: pd.Series, b: pd.Series, rng) -> dict:
    """Paired statistics over the runs in both (the ratio of medians, unused here, is
    undefined for contrasts that can be 0, hence the silenced division)."""
    runs = a.index.intersection(b.index)
    with np.errstate(divide="ignore", invalid="ignore"):
        return paired_stats(a.loc[runs].to_numpy(), b.loc[runs].to_numpy(), rng)


def _diff(x: float) -> str:
    return f"{x:+.1f}"


def level_rows(frame, levels, prefix) -> list[str]:
    rng = np.random.default_rng(0)
    lines = ["| row | cell | q | converged (95 % CI) | median time (s) [95 % CI] | "
             "median info age (s) |", "|---|---|---|---|---|---|"]
    i = 0
    for cell in sorted(frame["cell"].unique()):
        for q in levels:
            rows = frame[(frame["cell"] == cell) & (frame["q"] == q)]
            if rows.empty:
                continue
            i += 1
            k, n = int(rows["converged"].sum()), len(rows)
            lo, hi = wilson(k, n)
            clo, chi = bootstrap_median_ci(rows["t_s"], rng)
            lines.append(f"| {prefix}{i} | {cell} | {q:g} | {k} / {n} ({lo:.2f}-{hi:.2f}) | "
                         f"{np.median(rows['t_s']):.0f} [{clo:.0f}-{chi:.0f}] | "
                         f"{rows['info_age_mean_s'].median():.1f} |")
    return lines


def _stat_cells(s: dict) -> str:
    return (f"{s['pairs']} | {_diff(s['median_diff_s'])} [{_diff(s['diff_lo_s'])}, "
            f"{_diff(s['diff_hi_s'])}] | {s['faster']} / {s['slower']} / {s['ties']} | "
            f"{s['sign_p']:.2g} | {s['verdict']} |")


def contrast_rows(frame, levels, prefix) -> list[str]:
    rng = np.random.default_rng(0)
    thinned = sorted(q for q in levels if q < 1)
    lines = ["| row | cell | comparison | pairs | median paired difference (s) [95 % CI] | "
             "faster / slower / tied | sign test p | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    i = 0
    for cell in sorted(frame["cell"].unique()):
        full = _times(frame, cell, 1.0)
        pairs = [(q, 1.0) for q in thinned]
        if len(thinned) > 1:
            pairs.append((thinned[0], thinned[-1]))
        for a, b in pairs:
            ta, tb = _times(frame, cell, a), (full if b == 1.0 else _times(frame, cell, b))
            if ta.empty or tb.empty:
                continue
            i += 1
            lines.append(f"| {prefix}P{i} | {cell} | q {a:g} against q {b:g} | "
                         + _stat_cells(_pair(ta, tb, rng)))
    return lines


def _check_baseline(frame, baseline):
    if baseline not in set(frame["cell"]):
        raise SystemExit(f"no baseline cell {baseline!r}; cells: {sorted(frame['cell'].unique())}")


def cell_rows(frame, levels, baseline, prefix) -> list[str]:
    rng = np.random.default_rng(0)
    _check_baseline(frame, baseline)
    lines = ["| row | cell | against the baseline cell | q | pairs | median paired difference "
             "(s) [95 % CI] | faster / slower / tied | sign test p | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    i = 0
    for cell in sorted(c for c in frame["cell"].unique() if c != baseline):
        for q in levels:
            ta, tb = _times(frame, cell, q), _times(frame, baseline, q)
            if ta.empty or tb.empty:
                continue
            i += 1
            lines.append(f"| {prefix}C{i} | {cell} | {baseline} | {q:g} | "
                         + _stat_cells(_pair(ta, tb, rng)))
    return lines


def interaction_rows(frame, levels, baseline, prefix) -> list[str]:
    rng = np.random.default_rng(0)
    thinned = sorted(q for q in levels if q < 1)
    lo_q, hi_q = thinned[0], thinned[-1]
    _check_baseline(frame, baseline)
    lines = ["| row | cell | against the baseline cell | contrast | pairs | median difference "
             "of the run's contrasts (s) [95 % CI] | lower / higher / tied | sign test p | "
             "verdict |", "|---|---|---|---|---|---|---|---|---|"]
    i = 0
    for cell in sorted(c for c in frame["cell"].unique() if c != baseline):
        for a, b in ((lo_q, hi_q), (lo_q, 1.0)):
            con = _times(frame, cell, a) - _times(frame, cell, b)
            base = _times(frame, baseline, a) - _times(frame, baseline, b)
            con, base = con.dropna(), base.dropna()
            if con.empty or base.empty:
                continue
            i += 1
            s = _pair(con, base, rng)
            lines.append(f"| {prefix}I{i} | {cell} | {baseline} | t(q {a:g}) - t(q {b:g}) | "
                         + _stat_cells(s))
    return lines


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folder", type=Path, nargs="+")
    p.add_argument("--levels", default="1,0.75,0.25",
                   help="the delivery levels to tabulate, comma-separated (default 1,0.75,0.25)")
    p.add_argument("--fill", action="append", default=[], metavar="PATH=VALUE",
                   help="a rule path's value for folders that did not sweep it")
    p.add_argument("--baseline", default="step_bounds=clip leash_alpha=0.0",
                   help="the cell the cell and interaction tables compare every other with")
    p.add_argument("--prefix", default="RF")
    a = p.parse_args(argv)
    fills = {}
    for item in a.fill:
        path, eq, value = item.partition("=")
        if not eq:
            p.error(f"--fill {item!r}: expected PATH=VALUE")
        fills[path.strip()] = value.strip()
    levels = [float(x) for x in a.levels.split(",")]
    if len(levels) < 2 or not any(q < 1 for q in levels):
        p.error("--levels needs two levels, at least one of them thinned (below 1)")
    frame = load(a.folder, fills)
    frame = frame[frame["q"].isin(levels)]
    for lines in (level_rows(frame, levels, a.prefix), contrast_rows(frame, levels, a.prefix),
                  cell_rows(frame, levels, a.baseline, a.prefix),
                  interaction_rows(frame, levels, a.baseline, a.prefix)):
        print("\n".join(lines), end="\n\n")


if __name__ == "__main__":
    main()
