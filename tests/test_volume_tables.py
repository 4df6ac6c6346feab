"""The delivery-volume tables: levels paired by run index, the fastest level, censoring."""

import numpy as np
import pandas as pd
import pytest

from missionsim.analysis import volume as vo


def _frame():
    """Three levels and one protocol, 6 paired runs each: times hand-made so that
    q = 0.5 is fastest (each run 100 s under the full channel), q = 0.125 ties the full
    channel on the median, and the protocol is 30 s under q = 0.5 in every run."""
    full = np.array([1000.0, 1100, 1200, 1300, 1400, 1500])
    times = {"ideal": full, "ideal_q0.5": full - 100,
             "ideal_q0.125": full + np.array([-50.0, 50, -50, 50, -50, 50]),
             "event_triggered": full - 130}
    rows = []
    for label, t in times.items():
        for run, ti in enumerate(t):
            censored = label == "ideal_q0.125" and run == 5
            rows.append({"protocol": label, "run": run, "converged": not censored,
                         "t_converged_s": np.nan if censored else ti,
                         "t_end_s": 2000.0 if censored else ti, "team_size": 6,
                         "receptions": 600.0 * (vo.keep_probability(label)
                                                if vo.is_level(label) else 0.2),
                         "info_age_mean_s": 30.0, "near_misses": 10.0,
                         "t_all_cooperative_s": 500.0})
    return pd.DataFrame(rows)


def test_the_fastest_level_and_the_pairs_against_the_full_channel_and_it():
    frame = _frame()
    assert vo.fastest_level(frame) == "ideal_q0.5"
    t = vo.level_table(frame).set_index("protocol")
    assert list(t.index) == ["ideal", "ideal_q0.5", "ideal_q0.125", "event_triggered"]
    assert t.loc["ideal_q0.5", "q"] == 0.5 and np.isnan(t.loc["event_triggered", "q"])
    assert bool(t.loc["ideal_q0.5", "fastest"]) and not bool(t.loc["ideal", "fastest"])
    # every run of q = 0.5 is 100 s under the full channel: interval [-100, -100]
    assert t.loc["ideal_q0.5", "full_median_diff_s"] == -100.0
    assert t.loc["ideal_q0.5", "full_faster"] == 6
    assert t.loc["ideal_q0.5", "full_verdict"] == "faster"
    # the censored run counts at its end time (2,000 s), never dropped
    assert t.loc["ideal_q0.125", "runs"] == 6 and t.loc["ideal_q0.125", "converged"] == 5
    assert t.loc["ideal_q0.125", "full_slower"] == 3 and t.loc["ideal_q0.125", "full_faster"] == 3
    assert t.loc["ideal", "best_median_diff_s"] == 100.0
    assert t.loc["ideal", "best_verdict"] == "slower"
    # packets per vehicle-second: 300 packets over 6 vehicles and each run's length
    ends = np.array([900.0, 1000, 1100, 1200, 1300, 1400])
    assert t.loc["ideal_q0.5", "rx_per_s"] == pytest.approx(np.median(50.0 / ends))
    assert t.loc["ideal_q0.5", "median_s"] == pytest.approx(1150.0)


def test_a_protocol_against_every_level():
    t = vo.against_levels(_frame(), "event_triggered").set_index("level")
    assert list(t.index) == ["ideal", "ideal_q0.5", "ideal_q0.125"]
    assert t.loc["ideal_q0.5", "median_diff_s"] == -30.0
    assert t.loc["ideal_q0.5", "faster"] == 6 and t.loc["ideal", "median_diff_s"] == -130.0
    with pytest.raises(ValueError, match="no 'aloha'"):
        vo.against_levels(_frame(), "aloha")
    with pytest.raises(ValueError, match="no ideal-channel levels"):
        vo.fastest_level(_frame().query("protocol == 'event_triggered'"))
