"""analysis/rule_factorial.py: the factorial's cells, contrasts and interaction, by hand."""

import importlib.util
import json
from pathlib import Path

import pandas as pd
import pytest


def _script():
    spec = importlib.util.spec_from_file_location(
        "rule_factorial", Path(__file__).parents[1] / "analysis" / "rule_factorial.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _section(q):
    return json.dumps({"kind": "ideal"} if q == 1 else {"kind": "ideal", "keep_probability": q})


def _write(folder: Path, rows, rules=True):
    folder.mkdir()
    frame = pd.DataFrame(rows)
    if not rules:
        frame = frame.drop(columns=["mission.step_bounds", "mission.recovery.leash_alpha"])
    frame.to_csv(folder / "results.csv", index=False)
    return folder


def _rows(step, alpha, times, converged=None):
    """``times``: {q: [t of run 0, 1, 2]}; every run converged unless listed."""
    out = []
    for q, ts in times.items():
        for run, t in enumerate(ts):
            ok = converged is None or (q, run) not in converged
            out.append({"mission.step_bounds": step, "mission.recovery.leash_alpha": alpha,
                        "mission.comms.protocol": _section(q), "run": run, "converged": ok,
                        "t_converged_s": t if ok else float("nan"),
                        "t_end_s": t if ok else 1000.0, "info_age_mean_s": 10.0 * q})
    return out


def test_contrasts_and_interaction_by_hand(tmp_path, capsys):
    rf = _script()
    # baseline: thinning to 0.25 is slower than 0.75 by 10 s in every run
    base = _write(tmp_path / "base", _rows("clip", 0.0, {
        1: [100, 110, 120], 0.75: [90, 100, 110], 0.25: [100, 110, 120]}))
    # the other cell, measured earlier without the rule columns (filled): 0.25 is 30 s
    # faster than 0.75, so the run's contrast is -30 against the baseline's +10: -40
    other = _write(tmp_path / "other", _rows("solve", 0.05, {
        1: [200, 210, 220], 0.75: [180, 190, 200], 0.25: [150, 160, 170]}), rules=False)
    rf.main([str(base), str(other), "--fill", "mission.step_bounds=solve",
             "--fill", "mission.recovery.leash_alpha=0.05", "--prefix", "X"])
    out = capsys.readouterr().out
    assert "| X1 | step_bounds=clip leash_alpha=0.0 | 1 | 3 / 3 (0.44-1.00) | 110 [" in out
    assert "| X6 | step_bounds=solve leash_alpha=0.05 | 0.25 | 3 / 3" in out
    # within the filled cell: 0.25 against 1 is -50 s in each run, 0.25 against 0.75 -30 s
    assert ("| XP4 | step_bounds=solve leash_alpha=0.05 | q 0.25 against q 1 | 3 | -50.0 "
            "[-50.0, -50.0] | 3 / 0 / 0 |") in out
    assert "| XP6 | step_bounds=solve leash_alpha=0.05 | q 0.25 against q 0.75 | 3 | -30.0" in out
    assert "| XP3 | step_bounds=clip leash_alpha=0.0 | q 0.25 against q 0.75 | 3 | +10.0" in out
    # interaction: -30 - (+10) = -40 in every run; and (-50) - (0) = -50 against the full
    assert "| XI1 | step_bounds=solve leash_alpha=0.05 | step_bounds=clip leash_alpha=0.0 | " \
           "t(q 0.25) - t(q 0.75) | 3 | -40.0 [-40.0, -40.0] | 3 / 0 / 0 |" in out
    assert "t(q 0.25) - t(q 1) | 3 | -50.0 [-50.0, -50.0]" in out


def test_a_run_that_did_not_converge_counts_at_its_end(tmp_path, capsys):
    rf = _script()
    folder = _write(tmp_path / "a", _rows("clip", 0.0, {
        1: [100, 100, 100], 0.25: [100, 100, 100]}, converged={(0.25, 2)}))
    rf.main([str(folder), "--levels", "1,0.25", "--prefix", "C"])
    out = capsys.readouterr().out
    assert "| C2 | step_bounds=clip leash_alpha=0.0 | 0.25 | 2 / 3" in out
    # the censored run enters at its end time, 1000 s: +900 s in that pair
    assert "| CP1 | step_bounds=clip leash_alpha=0.0 | q 0.25 against q 1 | 3 | +0.0" in out
    assert "0 / 1 / 2" in out


def test_a_folder_without_a_rule_column_needs_a_fill(tmp_path):
    rf = _script()
    folder = _write(tmp_path / "a", _rows("clip", 0.0, {1: [1, 2], 0.25: [1, 2]}), rules=False)
    with pytest.raises(SystemExit, match="give --fill mission.step_bounds=VALUE"):
        rf.main([str(folder)])


def test_the_same_run_twice_is_refused(tmp_path):
    rf = _script()
    rows = _rows("clip", 0.0, {1: [1, 2], 0.25: [1, 2]})
    a = _write(tmp_path / "a", rows)
    b = _write(tmp_path / "b", rows)
    with pytest.raises(SystemExit, match="duplicate runs"):
        rf.main([str(a), str(b), "--levels", "1,0.25"])


def test_cells_without_the_full_channel_compare_their_thinned_levels(tmp_path, capsys):
    rf = _script()
    a = _write(tmp_path / "a", _rows("clip", 0.0, {0.75: [10, 20], 0.25: [15, 25]}))
    b = _write(tmp_path / "b", _rows("solve", 0.0, {0.75: [10, 20], 0.25: [5, 15]}))
    rf.main([str(a), str(b), "--levels", "0.75,0.25", "--prefix", "Z"])
    out = capsys.readouterr().out
    assert "q 0.25 against q 1" not in out
    assert "| ZP1 | step_bounds=clip leash_alpha=0.0 | q 0.25 against q 0.75 | 2 | +5.0" in out
    assert "t(q 0.25) - t(q 0.75) | 2 | -10.0 [-10.0, -10.0] | 2 / 0 / 0 |" in out


def test_each_cell_against_the_baseline_at_a_fixed_level(tmp_path, capsys):
    rf = _script()
    a = _write(tmp_path / "a", _rows("clip", 0.0, {0.75: [100, 200], 0.25: [100, 200]}))
    b = _write(tmp_path / "b", _rows("clip", 0.05, {0.75: [90, 180], 0.25: [60, 150]}))
    rf.main([str(a), str(b), "--levels", "0.75,0.25", "--prefix", "K"])
    out = capsys.readouterr().out
    # at q 0.75: -10 and -20 (median -15); at q 0.25: -40 and -50 (median -45)
    assert ("| KC1 | step_bounds=clip leash_alpha=0.05 | step_bounds=clip leash_alpha=0.0 | "
            "0.75 | 2 | -15.0") in out
    assert "| KC2 | step_bounds=clip leash_alpha=0.05 | step_bounds=clip leash_alpha=0.0 | " \
           "0.25 | 2 | -45.0" in out
