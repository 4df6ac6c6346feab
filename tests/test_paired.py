"""Paired-seed comparison with the reference: hand-worked cases, pairing, censoring."""

import math

import numpy as np
import pandas as pd
import pytest

from missionsim.analysis import paired as pa


def test_sign_test_matches_the_binomial_by_hand():
    # 9 faster, 1 slower: P(X <= 1) = (1 + 10) / 1024, two-sided 22 / 1024
    assert pa.sign_test_p(9, 1) == pytest.approx(22 / 1024)
    assert pa.sign_test_p(1, 9) == pytest.approx(22 / 1024)
    assert pa.sign_test_p(5, 5) == 1.0           # capped at 1
    assert pa.sign_test_p(0, 0) == 1.0           # no untied pairs: no evidence
    assert pa.sign_test_p(20, 0) == pytest.approx(2 / 2 ** 20)


def test_paired_stats_hand_worked():
    a = np.array([110.0, 220.0, 330.0, 400.0, 500.0])
    b = np.array([100.0, 200.0, 300.0, 400.0, 520.0])   # differences 10, 20, 30, 0, -20
    s = pa.paired_stats(a, b, np.random.default_rng(0))
    assert s["pairs"] == 5 and s["median_diff_s"] == 10.0
    assert s["mean_diff_s"] == pytest.approx(8.0)
    assert (s["faster"], s["slower"], s["ties"]) == (1, 3, 1)
    assert s["sign_p"] == pytest.approx(2 * 5 / 16)      # P(X <= 1 | n = 4) = 5/16
    assert s["ratio"] == pytest.approx(330.0 / 300.0)
    assert s["diff_lo_s"] <= 10.0 <= s["diff_hi_s"]
    assert s["ratio_lo"] <= s["ratio"] <= s["ratio_hi"]
    # a resampled median difference is always one of the differences' order statistics
    assert s["diff_lo_s"] >= -20.0 and s["diff_hi_s"] <= 30.0
    assert s["verdict"] == "indistinguishable"


def test_a_constant_shift_is_found_and_its_sign_named():
    rng = np.random.default_rng(1)
    b = rng.uniform(200, 300, 40)
    slower = pa.paired_stats(b + 25.0, b, np.random.default_rng(2))
    assert slower["median_diff_s"] == pytest.approx(25.0)
    assert slower["diff_lo_s"] == pytest.approx(25.0) and slower["verdict"] == "slower"
    faster = pa.paired_stats(b - 5.0, b, np.random.default_rng(2))
    assert faster["verdict"] == "faster" and faster["faster"] == 40
    with pytest.raises(ValueError, match="unpaired"):
        pa.paired_stats(b[:3], b, np.random.default_rng(0))


def _rows(protocol, times, *, team=4, bitrate=80.0, loss=0.0, limit=1800.0):
    return [{"protocol": protocol, "team_size": team, "bitrate_bps": bitrate, "loss": loss,
             "run": j, "converged": not math.isnan(t), "t_converged_s": t,
             "t_end_s": limit if math.isnan(t) else t} for j, t in enumerate(times)]


def test_paired_table_pairs_by_run_and_counts_censored_pairs():
    nan = math.nan
    frame = pd.DataFrame(
        _rows("ideal", [100, 110, 120, nan]) + _rows("ideal", [200, 200, 200, 200], team=8)
        + _rows("round_robin", [130, 100, 150, 160])
        + _rows("round_robin", [210, 220, 230], team=8))
    t = pa.paired_table(frame)
    r4 = t[t.team_size == 4].iloc[0]
    # differences 30, -10, 30, 160 - 1800 (the ideal run 3 censored at the limit)
    assert r4.pairs == 4 and r4.censored_pairs == 1 and r4.unpaired == 0
    assert r4.median_diff_s == pytest.approx(10.0)    # (-10 + 30) / 2
    assert (r4.faster, r4.slower) == (2, 2)
    r8 = t[t.team_size == 8].iloc[0]
    assert r8.pairs == 3 and r8.median_diff_s == 20.0 and r8.slower == 3
    assert r8.reference_median_s == 200.0


def test_a_reference_without_bitrate_or_loss_stands_for_every_setting():
    ref = pd.DataFrame(_rows("ideal", [100, 100, 100])).drop(columns=["bitrate_bps", "loss"])
    frame = pd.DataFrame(_rows("aloha", [90, 95, 99]) +
                         _rows("aloha", [150, 160, 170], bitrate=5400.0) +
                         _rows("aloha", [100, 100, 100], loss=0.2))
    t = pa.paired_table(frame, reference_runs=ref)
    assert len(t) == 3 and set(t.pairs) == {3}
    assert list(t.sort_values(["bitrate_bps", "loss"]).verdict) == [
        "faster", "indistinguishable", "slower"]
    assert t.loc[t.loss == 0.2, "ties"].item() == 3
    with pytest.raises(ValueError, match="no 'ideal' runs"):
        pa.paired_table(frame)
