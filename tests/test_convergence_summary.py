"""Convergence as a rate: the Wilson interval against hand-worked cases, and the sweep
summary that puts the rate beside every time and never drops a failed run."""

import math

import pandas as pd
import pytest

from missionsim.analysis.convergence import (
    format_rate,
    paired_medians,
    rate_row,
    sweep_lines,
    sweep_summary,
    wilson,
)


def test_wilson_hand_worked():
    z2 = 1.959963984540054 ** 2
    lo, hi = wilson(0, 10)  # k = 0: centre = half = (z^2/2) / (n + z^2)
    assert lo == 0.0 and hi == pytest.approx(z2 / (10 + z2))
    lo, hi = wilson(100, 100)  # k = n: low = n / (n + z^2)
    assert lo == pytest.approx(100 / (100 + z2)) and hi == 1.0
    assert f"{lo:.3f}" == "0.963"
    lo, hi = wilson(5, 10)  # symmetric about 1/2
    assert lo + hi == pytest.approx(1.0) and lo == pytest.approx(0.2366, abs=1e-4)
    assert all(math.isnan(v) for v in wilson(0, 0))
    with pytest.raises(ValueError):
        wilson(11, 10)


def test_rate_row_counts_failures_and_times_only_converged_runs():
    r = rate_row([True, False, True, True], [100.0, 7200.0, 300.0, 200.0])
    assert (r["runs"], r["converged"], r["rate"]) == (4, 3, 0.75)
    assert r["t_median_s"] == 200.0 and r["t_q1_s"] == 150.0 and r["t_q3_s"] == 250.0
    assert math.isnan(rate_row([False], [1.0])["t_median_s"])


def _frame():
    return pd.DataFrame({
        "point": [0, 0, 0, 1, 1, 1], "loss": [0.0, 0.0, 0.0, 0.2, 0.2, 0.2],
        "run": [0, 1, 2, 0, 1, 2], "converged": [True, True, False, False, False, True],
        "t_converged_s": [300.0, 500.0, None, None, None, 800.0]})


def test_sweep_summary_gives_the_rate_beside_the_time_per_point():
    t = sweep_summary(_frame(), ["loss"])
    assert list(t.point) == [0, 1] and list(t.runs) == [3, 3]
    assert list(t.converged) == [2, 1]
    assert list(t.t_converged_s_median) == [400.0, 800.0]
    assert t.rate_lo.iloc[1] == pytest.approx(wilson(1, 3)[0])
    lines = sweep_lines(_frame(), ["loss"])
    assert lines[0] == ("  point 0 (loss=0): converged 2 / 3 (0.208-0.939), median 400 s "
                        "(IQR 350-450) (converged runs)")
    assert "1 / 3" in lines[1]


def test_sweep_summary_of_point_mass_runs_is_in_updates():
    f = pd.DataFrame({"point": [0, 0], "run": [0, 1], "converged": [True, False],
                      "updates": [40, 500]})
    t = sweep_summary(f, [])
    assert t.updates_median.iloc[0] == 40.0 and t.runs.iloc[0] == 2
    assert "median 40 updates" in sweep_lines(f, [])[0]
    assert sweep_summary(pd.DataFrame({"point": [0], "x": [1]}), []).empty


def test_no_run_converged_is_said_so():
    f = _frame().assign(converged=False, t_converged_s=None)
    assert all("no run converged" in line and "0 / 3" in line
               for line in sweep_lines(f, ["loss"]))


def test_format_rate_and_paired_medians():
    assert format_rate({"converged": 98.0, "runs": 100.0, "rate_lo": 0.93, "rate_hi": 0.994}
                       ) == "98 / 100 (0.930-0.994)"
    before = pd.DataFrame({"run": [0, 1, 2], "converged": [True, True, False],
                           "t_converged_s": [100.0, 300.0, None]})
    after = pd.DataFrame({"run": [0, 1, 2], "converged": [True, False, True],
                          "t_converged_s": [90.0, None, 50.0]})
    assert paired_medians(before, after) == {"pairs": 1, "t_median_before_s": 100.0,
                                             "t_median_after_s": 90.0}
