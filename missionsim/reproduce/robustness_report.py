"""The Markdown report of ``reproduce robustness``: each table laid out as the thesis's."""

from __future__ import annotations

import math

import pandas as pd

from missionsim.reproduce.findings import check as check_findings
from missionsim.reproduce.findings import markdown as check_markdown
from missionsim.reproduce.findings import other_statements
from missionsim.reproduce.robustness import (
    BAND,
    BOUNDS,
    LIMIT,
    METHODS,
    Reading,
    RobustnessOptions,
    against_bounds,
    contrast,
    is_oracle_variant,
    thesis_layout,
)

THESIS_METHOD = "the thesis: eqs. 2.1-2.7, flip repair"
AXIS_LABEL = {"noise_pct": "sensor noise (+-%)", "position_m": "position error (+-m)",
              "heading_deg": "heading error (+-deg)"}
TITLES = {
    "I_noise": "I. Sensor noise, corner", "II_heading": "II. Heading error, corner",
    "III_position": "III. Position error, corner",
    "IV_noise_heading": "IV. Sensor noise and heading error, corner",
    "V_heading_position": "V. Heading and position error, corner",
    "VI_noise_position": "VI. Sensor noise and position error, corner",
    "VII_all_noise1": "VII. All errors, 1% noise, corner",
    "VIII_all_noise3": "VIII. All errors, 3% noise, corner",
    "IX_all_noise5": "IX. All errors, 5% noise, corner",
    "X_all_noise10": "X. All errors, 10% noise, corner",
    "XI_noise": "XI. Sensor noise, surround", "XII_position": "XII. Position error, surround",
    "XIII_heading": "XIII. Heading error, surround",
    "XIV_heading_position": "XIV. Heading and position error, surround",
    "XV_noise_heading": "XV. Sensor noise and heading error, surround",
    "XVI_noise_position": "XVI. Sensor noise and position error, surround",
    "XVII_all_noise1": "XVII. All errors, 1% noise, surround",
    "XVIII_all_noise3": "XVIII. All errors, 3% noise, surround",
    "XIX_all_noise5": "XIX. All errors, 5% noise, surround",
    "XX_all_noise10": "XX. All errors, 10% noise, surround",
}


def _fmt(x, digits=1):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.{digits}f}"


def _cell_text(thesis_mean, main, other, base=None, base_other=None):
    """One cell: thesis · **default reading** · other reading, and the thesis's method
    under both when the chosen method is another."""
    def mean(row):
        nc = f" [{int(row['unconverged'])} nc]" if row["unconverged"] else ""
        return _fmt(row["mean"]) + nc

    text = f"{_fmt(thesis_mean, 0)} · **{mean(main)}** · {mean(other)}"
    if base is not None:
        text += f" (thesis's method {mean(base)} · {mean(base_other)})"
    return text


def _lookup(frame: pd.DataFrame, table: str) -> dict:
    part = frame[frame.table == table]
    return {(r.noise_pct, r.position_m, r.heading_deg): r._asdict() for r in part.itertuples()}


def _levels(fixed, axis_a, a, axis_b=None, b=None):
    lv = {"noise_pct": 0.0, "position_m": 0.0, "heading_deg": 0.0}
    lv.update({k: float(v) for k, v in fixed.items()})
    lv[axis_a] = float(a)
    if axis_b:
        lv[axis_b] = float(b)
    return (lv["noise_pct"], lv["position_m"], lv["heading_deg"])


def table_markdown(table: str, spec: dict, frames: list[dict]) -> str:
    """One table laid out as the thesis's; ``frames``: the cell lookups (``_lookup``) of
    the default reading, the other reading and, when given, the thesis's method under
    both."""
    def cell(key):
        rows = [f[key] for f in frames]
        return _cell_text(rows[0]["thesis_mean"], *rows)

    lines = [f"### {TITLES.get(table, table)}", ""]
    if "values" in spec:
        axis = spec["axis"]
        lines += [f"| {AXIS_LABEL[axis]} | thesis · **default** · other |", "|---|---|"]
        for level in spec["values"]:
            lines.append(f"| {level:g} | {cell(_levels({}, axis, level))} |")
    else:
        rows, cols, fixed = spec["rows"], spec["cols"], spec.get("fixed", {})
        lines.append(f"| {AXIS_LABEL[rows['axis']]} \\ {AXIS_LABEL[cols['axis']]} | "
                     + " | ".join(f"{c:g}" for c in cols["values"]) + " |")
        lines.append("|---" * (len(cols["values"]) + 1) + "|")
        for rv in rows["values"]:
            cells = [cell(_levels(fixed, rows["axis"], rv, cols["axis"], cv))
                     for cv in cols["values"]]
            lines.append(f"| {rv:g} | " + " | ".join(cells) + " |")
    names = ["default", "other", "thesis's method, default", "thesis's method, other"]
    lines += ["", "Converged runs over this table's cells (95 % Wilson): "
              + "; ".join(f"{name} {converged_text(f.values())}"
                          for name, f in zip(names, frames, strict=False)) + "."]
    return "\n".join(lines) + "\n"


def converged_text(rows) -> str:
    """``'k / n (lo-hi)'``: the converged runs of the cells ``rows`` (each with ``runs`` and
    ``unconverged``) and their 95 % Wilson interval; failed runs are counted, not dropped."""
    from missionsim.analysis.convergence import format_rate, wilson

    rows = list(rows)
    n = int(sum(r["runs"] for r in rows))
    k = n - int(sum(r["unconverged"] for r in rows))
    lo, hi = wilson(k, n)
    return format_rate({"converged": k, "runs": n, "rate_lo": lo, "rate_hi": hi})


def report(res: dict, options: RobustnessOptions) -> str:
    """The Markdown report of a reproduction ``res`` made with ``options``."""
    reading = options.reading
    second = contrast(reading)
    methods = [(options.method, "main", "other")]
    if "thesis_method" in res:
        methods.append(("thesis", "thesis_method", "other_thesis_method"))
    lines = [
        "# Tables I-XX reproduced", "",
        f"Command: `{options.command()}`.", "",
        f"Method `{options.method}` ({METHODS[options.method] or THESIS_METHOD}), "
        f"{options.runs} runs a cell, update limit {options.max_updates}. Two readings of "
        "II.C (docs/interpretation.md):", "",
        f"- **default**: {reading.label()}"
        + (" -- the reading chosen from the thesis's text and the physics, then weighed "
           "against the thesis's findings" if reading == Reading() else ""),
        f"- **other**: {second.label()}", ""]
    for rd in (reading, second):
        if is_oracle_variant(rd):
            lines += [f"**`{rd.position_model}` is an oracle variant**: each robot expands "
                      "its fit about its true position, which a robot under position error "
                      "cannot know. Its numbers are a reference, not evidence about any "
                      "method.", ""]
    lines += ["Each cell: thesis's mean · **our mean, default reading** · our mean, other "
              "reading" + (" (the thesis's method under both)" if len(methods) > 1 else "")
              + "; `[k nc]`: k runs did not converge (excluded from the mean).", ""]
    lines += summary(res, methods)
    for key, label in (("", "default"), ("other_", "other")):
        frame = res.get(f"{key}thesis_method", res["other" if key else "main"])
        lines += findings(frame, f"{label} reading")
    layout = thesis_layout()
    keys = [k for _, *pair in methods for k in pair]
    for config in ("corner", "surround"):
        lines += [f"## {config.capitalize()} configuration", ""]
        for table, spec in layout[config].items():
            lines.append(table_markdown(table, spec, [_lookup(res[k], table) for k in keys]))
    if "alternate" in res:
        lines += alternate_section(res.get("thesis_method", res["main"]), res["alternate"])
    return "\n".join(lines) + "\n"


def summary(res: dict, methods: list[tuple[str, str, str]]) -> list[str]:
    """The readings side by side: cells in band, ratio to the thesis, unconverged runs,
    and each method against both bounds (cells with position error <= 1 m)."""
    lines = ["| | default reading | other reading |", "|---|---|---|"]
    main, other = res["main"], res["other"]

    def both(fn):
        return f"| {fn(main)} | {fn(other)} |"

    def band(f):
        ratio = f["mean"] / f["thesis_mean"]
        return f"{int(ratio.between(*BAND).sum())} / {len(f)}"

    def spread(f):
        ratio = f["mean"] / f["thesis_mean"]
        return f"median {ratio.median():.2f}, range {ratio.min():.2f}-{ratio.max():.2f}"

    lines += [f"| cells within {BAND[0]}-{BAND[1]}x of the thesis " + both(band),
              "| ratio to the thesis " + both(spread),
              "| unconverged runs " + both(lambda f: str(int(f["unconverged"].sum()))),
              "| converged runs (95 % Wilson) "
              + both(lambda f: converged_text(f.to_dict("records"))), ""]
    lines += [f"Against the bounds, cells with position error <= 1 m: how many have a mean "
              f"within {LIMIT}x of the bound (max, median ratio there; max over all 244 "
              "cells). The perfect-information bound (`lower_bound`) is a team that knows "
              "the source and its own position, under the run's own motion errors; the "
              "straight flight (`straight_bound`) has no error at all.", "",
              "| method | reading | " + " | ".join(BOUNDS) + " |", "|---|---|---|---|"]
    for method, key, okey in methods:
        for label, frame in (("default", res[key]), ("other", res[okey])):
            parts = [f"{v['within']} / {v['cells']} (max {v['max']:.3f}, median "
                     f"{v['median']:.3f}; all {v['max_all']:.3f})"
                     for v in against_bounds(frame).values()]
            lines.append(f"| `{method}` | {label} | " + " | ".join(parts) + " |")
    return lines + [""]


def findings(frame: pd.DataFrame, under: str = "") -> list[str]:
    """The thesis's qualitative findings, checked on our numbers (the thesis's method)."""
    return check_markdown(check_findings(frame), other_statements(frame), under)


def alternate_section(base: pd.DataFrame, alt: pd.DataFrame) -> list[str]:
    """Every out-of-band cell beside the same cell under each other reading."""
    keys = ["table", "config", "noise_pct", "position_m", "heading_deg"]
    ratio = base["mean"] / base["thesis_mean"]
    outside = base[~ratio.between(*BAND)]
    names = list(dict.fromkeys(alt["reading"]))
    wide = outside[keys + ["thesis_mean", "mean"]].copy()
    for name in names:
        part = alt[alt["reading"] == name][keys + ["mean"]].rename(columns={"mean": name})
        wide = wide.merge(part, on=keys, how="left")
    inside = {n: int((wide[n] / wide["thesis_mean"]).between(*BAND).sum()) for n in names}
    lines = [f"## Cells outside {BAND[0]}-{BAND[1]}x, and the same cells under the other "
             "readings", "",
             f"{len(outside)} cells fall outside the band. Each is re-run under each other "
             "reading of the thesis, changing one decision at a time (docs/interpretation.md); "
             "the last column names the readings that bring it inside, i.e. the "
             "interpretation that puts it outside. Cells it brings inside: "
             + ", ".join(f"{n}: {k}" for n, k in inside.items()) + ".", "",
             "| table | noise % | position m | heading deg | thesis | ours (ratio) | "
             + " | ".join(names) + " | inside under |",
             "|---" * (7 + len(names)) + "|"]
    for r in wide.to_dict("records"):
        t = r["thesis_mean"]
        ins = [n for n in names if BAND[0] <= r[n] / t <= BAND[1]]
        lines.append(f"| {r['table']} | {r['noise_pct']:g} | {r['position_m']:g} | "
                     f"{r['heading_deg']:g} | {_fmt(t, 0)} | {_fmt(r['mean'])} "
                     f"({_fmt(r['mean'] / t, 2)}) | "
                     + " | ".join(f"{_fmt(r[n])} ({_fmt(r[n] / t, 2)})" for n in names)
                     + f" | {', '.join(ins) if ins else 'none'} |")
    return lines + [""]
