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
    # the cooperative phase: convergence (the censored run at its end) minus 500 s
    assert t.loc["ideal_q0.125", "coop_phase_s"] == pytest.approx(
        np.median([450.0, 650, 650, 850, 850, 1500]))


def test_a_protocol_against_every_level():
    t = vo.against_levels(_frame(), "event_triggered").set_index("level")
    assert list(t.index) == ["ideal", "ideal_q0.5", "ideal_q0.125"]
    assert t.loc["ideal_q0.5", "median_diff_s"] == -30.0
    assert t.loc["ideal_q0.5", "faster"] == 6 and t.loc["ideal", "median_diff_s"] == -130.0
    with pytest.raises(ValueError, match="no 'aloha'"):
        vo.against_levels(_frame(), "aloha")
    with pytest.raises(ValueError, match="no ideal-channel levels"):
        vo.fastest_level(_frame().query("protocol == 'event_triggered'"))


def test_the_volume_tables_script_marks_the_fastest_level(tmp_path):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "latency_tables", Path(__file__).parents[1] / "analysis" / "latency_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    _frame().to_csv(tmp_path / "results.csv", index=False)
    lines = mod.volume_rows(tmp_path, "V")
    rows = [ln for ln in lines if ln.startswith("| V")]
    assert [r.split(" | ")[0] for r in rows] == [
        "| V1", "| V2", "| V3", "| V4", "| VB1", "| VB2", "| VB3", "| VB4",
        "| VD1", "| VD2", "| VD3", "| VE1", "| VE2", "| VE3"]
    assert "**ideal_q0.5** (fastest)" in rows[1] and "(reference)" in rows[0]
    assert "against the fastest level (ideal_q0.5)" in "".join(lines)
    assert "| -30.0 [-30.0, -30.0] | 6 / 0 / 0 |" in rows[12]


def test_the_decomposition_splits_the_paired_time_into_switch_delay_and_phase():
    frame = _frame()
    late = (frame.protocol == "ideal_q0.5")
    frame.loc[late, "t_all_cooperative_s"] = 540.0       # the team turns cooperative 40 s later
    d = vo.decomposition(frame).set_index("protocol")
    assert list(d.index) == ["ideal_q0.5", "ideal_q0.125", "event_triggered"]
    assert d.loc["ideal_q0.5", "switch_delay_s"] == 40.0
    assert d.loc["ideal_q0.5", "phase_diff_s"] == -140.0  # -100 s in all, 40 s of it later
    assert d.loc["ideal_q0.5", "total_diff_s"] == -100.0
    assert d.loc["event_triggered", "pairs"] == 6 and np.isnan(d.loc["event_triggered", "q"])


def test_the_level_figure_is_written(tmp_path):
    path = vo.plot_levels(_frame(), tmp_path / "levels.png")
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
