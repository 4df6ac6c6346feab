"""Tables I-XX: regressions against the thesis on a few cells within stated bands."""

import numpy as np
import pandas as pd
import pytest

from missionsim import cli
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


def test_thesis_findings_hold_on_single_error_cells():
    keys = [("I_noise", 1.0, 0.0, 0.0), ("I_noise", 10.0, 0.0, 0.0),
            ("III_position", 0.0, 1.0, 0.0), ("III_position", 0.0, 2.0, 0.0),
            ("XI_noise", 1.0, 0.0, 0.0), ("XIII_heading", 0.0, 0.0, 30.0),
            ("XIII_heading", 0.0, 0.0, 5.0), ("XII_position", 0.0, 1.0, 0.0)]
    f = run_cells(_cells(*keys), 10).set_index(["table", "noise_pct", "position_m",
                                                 "heading_deg"])
    m = f["mean"]
    assert m[("XI_noise", 1.0, 0.0, 0.0)] < m[("I_noise", 1.0, 0.0, 0.0)]  # surround faster
    assert m[("I_noise", 10.0, 0.0, 0.0)] > m[("I_noise", 1.0, 0.0, 0.0)]  # noise costs
    assert f["std"][("I_noise", 10.0, 0.0, 0.0)] > f["std"][("I_noise", 1.0, 0.0, 0.0)]
    jump = m[("III_position", 0.0, 2.0, 0.0)] - m[("III_position", 0.0, 1.0, 0.0)]
    assert jump > 10  # position error beyond the 1 m step hurts
    heading = m[("XIII_heading", 0.0, 0.0, 30.0)] - m[("XIII_heading", 0.0, 0.0, 5.0)]
    assert heading <= 2  # heading error barely matters in the surround start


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
    assert list(csv.columns[:13]) == rb.COLUMNS
    assert len(csv) == 3 and np.isfinite(csv["mean"]).all()
    text = (out / "report.md").read_text()
    assert "I. Sensor noise, corner" in text and "(47)" in text
