"""Tables I-XX: regressions against the thesis on a few cells within stated bands."""

import numpy as np
import pandas as pd
import pytest

from missionsim import cli
from missionsim.experiments import findings
from missionsim.experiments.robustness import all_cells, run_cells
from missionsim.experiments.thesis_data import robustness_cells


def test_244_cells_with_the_published_values():
    cells = robustness_cells()
    assert len(cells) == 244
    assert sum(c["config"] == "corner" for c in cells) == 122
    first = cells[0]
    assert (first["table"], first["noise_pct"], first["thesis_mean"]) == ("I_noise", 1.0, 47.0)


def _cells(*keys):
    chosen = []
    for c in all_cells():
        if (c["table"], c["noise_pct"], c["position_m"], c["heading_deg"]) in keys:
            chosen.append(c)
    assert len(chosen) == len(keys)
    return chosen


# Cells whose mean we hold within 0.6-1.6x of the thesis's (20 runs, the thesis's method).
REGRESSION = [("I_noise", 1.0, 0.0, 0.0), ("III_position", 0.0, 2.0, 0.0),
              ("XII_position", 0.0, 1.0, 0.0), ("XI_noise", 1.0, 0.0, 0.0),
              ("VI_noise_position", 1.0, 0.6, 0.0)]


def test_regression_cells_within_band_of_the_thesis():
    frame = run_cells(_cells(*REGRESSION), 20)
    ratio = frame["mean"] / frame["thesis_mean"]
    assert ratio.between(0.6, 1.6).all(), frame[["table", "mean", "thesis_mean"]]
    assert (frame["unconverged"] == 0).all()


SINGLE = ("I_noise", "II_heading", "III_position", "XI_noise", "XII_position",
          "XIII_heading")
ALL_ERRORS = ("VII_all_noise1", "X_all_noise10", "XVII_all_noise1", "XX_all_noise10")


def test_thesis_findings_hold_on_the_single_error_tables():
    # The findings (missionsim/experiments/findings.py) on Tables I-III and XI-XIII, and
    # the spread on the all-error tables at 1 % and 10 % noise, at the thesis's 20 runs a
    # cell under the default reading; finding 1 on the cells these share.
    cells = [c for c in all_cells() if c["table"] in SINGLE + ALL_ERRORS]
    frame = run_cells(cells, 20)
    got = {f.name.split(" (")[0]: f for f in findings.check(frame)}
    assert all(f.holds for f in got.values()), [f for f in got.values() if not f.holds]
    assert len(got) == 5
    assert (frame["unconverged"] == 0).all()


def _frame(corner_pos, surround_pos, noise=(40, 45, 50, 60), head=(12, 12, 12.5, 13)):
    """A hand-made results table: single-error cells of both configurations."""
    rows = []
    for cfg, pos, base in (("corner", corner_pos, 0), ("surround", surround_pos, -25)):
        for level, m in zip((0.2, 0.6, 1.0, 1.5, 2.0), pos, strict=True):
            rows.append((cfg, 0.0, level, 0.0, m, 5.0))
        for level, m, sd in zip((1, 3, 5, 10), noise, (2, 3, 4, 6), strict=True):
            rows.append((cfg, float(level), 0.0, 0.0, m + base, sd))
        for level, m in zip((5, 10, 15, 20, 25, 30), (*head, 13, 13), strict=True):
            rows.append((cfg, 0.0, 0.0, float(level), m + (0 if cfg == "surround" else 30), 1.0))
    return pd.DataFrame(rows, columns=["config", "noise_pct", "position_m", "heading_deg",
                                       "mean", "std"])


def test_findings_knee_is_the_cost_per_metre_above_against_below_one_metre():
    # Corner 47 / 52 / 56 / 73 / 129 (the thesis's Table III): 11.25 updates/m below 1 m,
    # 73 above, 6.5x. A straight line (50 + 20 e) has the same cost per metre: 1x.
    thesis = findings.check(_frame((47, 52, 56, 73, 129), (18, 21, 25, 35, 84)))
    linear = findings.check(_frame((54, 62, 70, 80, 90), (18, 21, 25, 35, 84)))
    knee = [f for f in thesis if "sharply" in f.name][0]
    assert knee.holds and "6.5x" in knee.detail and "6.7x" in knee.detail
    assert not [f for f in linear if "sharply" in f.name][0].holds


def test_findings_each_fails_when_its_pattern_is_absent():
    ok = {f.name: f.holds for f in findings.check(_frame((47, 52, 56, 73, 129),
                                                         (18, 21, 25, 35, 84)))}
    assert all(ok.values()), ok
    # the 2 m position cell no dearer than 10 % noise: not the most disruptive
    weak = findings.check(_frame((47, 52, 56, 58, 59), (18, 21, 25, 35, 84)))
    assert not [f for f in weak if "most disruptive" in f.name][0].holds
    # surround heading cells 12 -> 16 (33 % span): heading error matters
    head = findings.check(_frame((47, 52, 56, 73, 129), (18, 21, 25, 35, 84),
                                 head=(12, 13, 15, 16)))
    assert not [f for f in head if "heading" in f.name][0].holds
    # noise costs nothing: flat means
    flat = findings.check(_frame((47, 52, 56, 73, 129), (18, 21, 25, 35, 84),
                                 noise=(50, 49, 50, 49)))
    assert not [f for f in flat if "noise" in f.name][0].holds
    # a surround cell slower than its corner cell
    slow = _frame((47, 52, 56, 73, 129), (18, 21, 25, 35, 140))
    assert not [f for f in findings.check(slow) if "surround" in f.name][0].holds


@pytest.mark.slow
def test_full_reproduction_keeps_every_finding_and_most_cells_in_band():
    frame = run_cells(all_cells(), 20)
    assert all(f.holds for f in findings.check(frame))
    ratio = frame["mean"] / frame["thesis_mean"]
    assert ratio.between(0.6, 1.6).sum() >= 195  # 205 of 244 measured (seed 2003)
    assert frame["unconverged"].sum() == 0


def test_ratio_to_bound_is_mean_over_bound():
    f = run_cells(_cells(("I_noise", 3.0, 0.0, 0.0)), 3)
    row = f.iloc[0]
    assert row["ratio_to_bound"] == pytest.approx(row["mean"] / row["lower_bound"])
    assert row["lower_bound"] >= 30  # the corner is ~35 m from the light


def test_reproduce_command_writes_csv_and_report(tmp_path, monkeypatch):
    import missionsim.experiments.robustness as rb

    few = _cells(("I_noise", 1.0, 0.0, 0.0), ("XI_noise", 1.0, 0.0, 0.0),
                 ("II_heading", 0.0, 0.0, 30.0))
    # The report lays out every table, so give it every cell but run only a few.
    monkeypatch.setattr(rb, "all_cells", lambda: few)
    monkeypatch.setattr(rb, "thesis_layout", lambda: {
        "corner": {"I_noise": {"axis": "noise_pct", "values": {1: 47}}},
        "surround": {"XI_noise": {"axis": "noise_pct", "values": {1: 19}}}})
    import missionsim.experiments.robustness_report as rr
    monkeypatch.setattr(rr, "thesis_layout", rb.thesis_layout)
    out = tmp_path / "rob"
    assert cli.main(["reproduce", "robustness", "--runs", "3", "--out", str(out),
                     "--quiet"]) == 0
    csv = pd.read_csv(out / "robustness.csv")
    assert list(csv.columns[:14]) == rb.COLUMNS
    assert rb.COLUMNS[:13] == ["table", "config", "noise_pct", "position_m", "heading_deg",
                               "thesis_mean", "thesis_std", "mean", "std", "runs",
                               "unconverged", "lower_bound", "ratio_to_bound"]
    assert len(csv) == 3 and np.isfinite(csv["mean"]).all()
    text = (out / "report.md").read_text()
    assert "I. Sensor noise, corner" in text and "(47)" in text


def test_each_alternate_reading_changes_one_decision():
    import missionsim.experiments.robustness as rb

    chosen = {"reading": "consistent", "team_size": 12, "position_model": "arrival"}
    alts = rb.alternates(chosen)
    assert alts == {"printed geometry": {"reading": "printed"},
                    "10 robots": {"team_size": 10},
                    "fresh position error": {"position_model": "fresh"},
                    "common position error": {"position_model": "common"}}
    other = rb.alternates({"reading": "printed", "team_size": 10, "position_model": "fresh"})
    assert other["consistent geometry"] == {"reading": "consistent"}
    assert other["12 robots"] == {"team_size": 12}
    assert "arrival position error" in other and "fresh position error" not in other
