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


def test_paired_medians_markdown_numbers_rows_and_differences():
    rows = pd.DataFrame({"group": ["a", "b", "a", "b", "a"], "run": [0, 0, 1, 1, 2],
                         "t_s": [10.0, 4.0, 20.0, 30.0, 99.0]})
    lines = pa.paired_medians_markdown(rows, ("a", "b"), {"t_s": "time", "x": "absent"},
                                       "M")
    assert lines[0] == "2 paired runs (a - b): 0, 1"         # run 2 has no partner
    # medians over the pairs only: a 15, b 17; differences +6 and -10 -> median -2
    assert lines[-1] == "| M1 | time | 15 | 17 | -2 | 1 / 1 |"
    flipped = pa.paired_medians_markdown(rows, ("a", "b"), {"t_s": "time"}, "M",
                                         minus=("b", "a"))
    assert flipped[-1].endswith("| +2 | 1 / 1 |") and len(lines) == 5
    # with the bootstrap: resamples of the two differences +6, -10 have medians -10, -2
    # or +6, so the 95 % interval is [-10, +6]; the header says so
    ci = pa.paired_medians_markdown(rows, ("a", "b"), {"t_s": "time"}, "M", ci_seed=1)
    assert "median paired difference [95 % CI]" in ci[2]
    assert ci[-1] == "| M1 | time | 15 | 17 | -2 [-10, +6] | 1 / 1 |"


def test_levels_markdown_gives_each_groups_median_and_the_trend():
    rows = pd.DataFrame({"group": ["q1", "q2", "q3"] * 3 + ["q1"],
                         "run": [0, 0, 0, 1, 1, 1, 2, 2, 2, 3],
                         "t_s": [10.0, 20, 30, 12, 18, 40, 11, 25, 35, 99],
                         "u": [5.0, 1, 3, 5, 1, 3, 5, 1, 3, 0]})
    lines = pa.paired_medians_markdown(rows, ("q1", "q2", "q3"),
                                       {"t_s": "time", "u": "other", "x": "absent"}, "L")
    assert lines[0] == "groups in order: q1, q2, q3; runs present in every group: 3"
    # run 3 is in q1 only, so it is left out: medians 11, 20, 35 rise at every step
    assert lines[-2] == "| L1 | time | 11 | 20 | 35 | +1.00 | 3 |"
    assert lines[-1] == "| L2 | other | 5 | 1 | 3 | -0.33 | 3 |"


def _script(name):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        name, Path(__file__).parents[1] / "analysis" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_log_scripts_measure_a_real_run_consistently(tmp_path):
    from missionsim import api

    sc = api.load("protocols/latency_base.yaml", {"team": {"size": 4},
                                                 "stop": {"max_time_s": 400.0}})
    api.run(sc, 0, out=tmp_path / "ideal_0")
    assert [(g, r) for g, r, _ in pa.run_folders(tmp_path, ("ideal",))] == [("ideal", 0)]
    assert pa.run_folders(tmp_path, ("aloha",)) == []
    e = _script("energy_phases").run_energy(tmp_path / "ideal_0")
    summary = __import__("json").loads((tmp_path / "ideal_0" / "summary.json").read_text())
    # the phases split every vehicle's time and the team's propulsion energy exactly
    assert e["exhaustive_vs"] + e["coop_vs"] == pytest.approx(4 * summary["t_end_s"])
    assert e["total_j"] == pytest.approx(summary["propulsion_energy_j"])
    assert e["exhaustive_j"] + e["coop_j"] == pytest.approx(e["total_j"])
    assert 0 < e["coop_j"] < e["total_j"] and e["coop_speed_mps"] > 0
    m = _script("paired_mechanism").run_metrics(tmp_path / "ideal_0", period_s=7.0)
    assert m["t_conv_s"] == summary["t_converged_s"]
    assert m["t_coop_s"] <= m["t_conv_s"] and 0 < m["step_m"] <= 1.0 + 1e-9
    assert -1.0 <= m["aim"] <= 1.0 and -1.0 <= m["parallel"] <= 1.0
    assert np.isnan(m["short_far"]) and m["updates_far"] == 0   # the pool: all within 1 km


def test_paired_mechanism_takes_zero_length_steps_without_a_warning(tmp_path, monkeypatch):
    """A held update (zero step) has no direction: its aim is NaN, left out of the medians,
    and no divide-by-zero warning is raised; the other steps' numbers are hand-worked."""
    import warnings

    import missionsim.analysis.load as load

    m = _script("paired_mechanism")
    cos = m.row_cosines(np.array([[3.0, 4, 0], [0, 0, 0], [1, 0, 0]]),
                    np.array([[3.0, 4, 0], [1, 0, 0], [0, 0, 0]]))
    assert cos[0] == pytest.approx(1.0) and np.isnan(cos[1:]).all()
    (tmp_path / "scenario.resolved.yaml").write_text("source:\n  position_m: [100, 0, 0]\n")
    fix = pd.DataFrame({"t": [1.0, 1.0], "vehicle": [0, 1], "true_x": [0.0, 0.0],
                        "true_y": [0.0, 10.0], "true_z": [0.0, 0.0]})
    # vehicle 0 steps 2 m straight at the source, vehicle 1 steps 1 m across it, and
    # vehicle 0 is held (zero step) in the next cycle
    upd = pd.DataFrame({"t": [2.0, 2.0, 12.0], "vehicle": [0, 1, 0],
                        "x": [0.0, 0.0, 2.0], "y": [0.0, 10.0, 0.0], "z": [0.0] * 3,
                        "step_x": [2.0, 0.0, 0.0], "step_y": [0.0, 1.0, 0.0],
                        "step_z": [0.0] * 3, "cond": [1.0, 2.0, 3.0]})
    tabs = {"fix": fix, "update": upd,
            "phase_switch": pd.DataFrame({"t": [0.5], "vehicle": [0],
                                          "phase": ["cooperative"]})}
    monkeypatch.setattr(load, "load_tables", lambda folder: tabs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = m.run_metrics(tmp_path)
    across = -10.0 / np.hypot(100.0, 10.0)             # cos of (0, 1, 0) to (100, -10, 0)
    assert out["aim"] == pytest.approx((1.0 + across) / 2)
    assert out["gain_m"] == pytest.approx((2.0 * 1.0 + 1.0 * across) / 2)
    assert out["step_m"] == 1.0                         # median of 2, 1, 0
    assert out["parallel"] == pytest.approx(0.0)        # (1,0,0) and (0,1,0) in cycle 0
    # every step held: no direction at all, NaN rather than an all-NaN warning
    tabs["update"] = upd.assign(step_x=0.0, step_y=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        held = m.run_metrics(tmp_path)
    assert np.isnan(held["aim"]) and np.isnan(held["gain_m"]) and held["step_m"] == 0.0
    assert np.isnan(held["parallel"])


def test_the_fit_replay_rebuilds_every_optdata_and_redoes_its_step(tmp_path):
    """analysis/fit_forensics.py: the rows rebuilt from the log are the vehicle's (their
    count is each update's n_readings) and the fit redone on them gives the logged step."""
    from missionsim import api

    # the ocean search's first 600 s of cooperative updates, all beyond 1 km: there no
    # rule but the leash changes a fitted step (the pool's trust radius and excitation do)
    sc = api.load("ocean/pinger_search", {"stop.max_time_s": 2700.0,
                                          "mission.comms.protocol": {"kind": "ideal"}})
    assert sc.mission.log_buffers and sc.mission.recovery.subspace_fit
    api.run(sc, 0, out=tmp_path / "ideal_0")
    f = _script("fit_forensics")
    m = f.run_metrics(tmp_path / "ideal_0")
    assert m["updates"] > 200
    assert m["counts_ok"] == 1.0 and m["agree"] == 1.0
    assert 0.0 <= m["own_held"] <= 1.0 and 0.0 < m["no_min"] < 1.0
    assert m["spread_m"] > 0 and m["best_m"] >= 0 and m["reach"] > 0
    # the selected rows are the low noise draws of a 3 % noise: biased low, within 3 sigma
    assert -0.09 < m["bias"] < 0.0
    # without the buffer rows there is nothing to replay: a vehicle's fit is unknown
    tabs = {"buffer_insert": pd.DataFrame(columns=["t", "vehicle", "buffer", "origin",
                                                   "value", "x", "y", "z"]),
            "buffer_evict": pd.DataFrame(columns=["t", "vehicle", "buffer", "value", "x",
                                                  "y", "z"]),
            "update": pd.DataFrame({"t": [9.0], "vehicle": [0], "n_readings": [0],
                                    "x": [0.0], "y": [0.0], "z": [0.0], "step_x": [0.0],
                                    "step_y": [0.0], "step_z": [0.0]})}
    assert [u["n"] for u in f.replay(tabs)] == [0]
    with pytest.raises(ValueError, match="log_buffers"):
        f.replay({"update": tabs["update"]})


def test_paired_variants_labels_the_swept_sections_and_pairs_by_run(tmp_path):
    v = _script("paired_variants")
    runs = np.arange(6)
    base = {"mission.comms.channel.reception": "sinr", "team_size": 6, "run": runs,
            "converged": True, "t_end_s": 7000.0, "t_all_cooperative_s": 2000.0,
            "info_age_mean_s": 30.0, "receptions": 6 * 7000.0}
    ref = pd.DataFrame({**base, "mission.comms.protocol": '{"kind": "ideal"}',
                        "t_converged_s": 6000.0 + 10.0 * runs})
    thin = pd.DataFrame({**base, "mission.comms.protocol":
                         '{"keep_probability": 0.125, "kind": "ideal", "thinning": "packet"}',
                         "t_converged_s": 6000.0 + 10.0 * runs - [50, 60, 70, 80, 90, -10],
                         "converged": [True] * 5 + [False], "t_end_s": 14400.0})
    ref.to_csv(tmp_path / "results.csv", index=False)
    (tmp_path / "b").mkdir()
    thin.to_csv(tmp_path / "b" / "results.csv", index=False)
    frame = v.load([tmp_path, tmp_path / "b"])
    assert list(dict.fromkeys(frame["variant"])) == [
        "ideal", "ideal keep_probability=0.125 thinning=packet"]  # the fixed path is no variant
    (tmp_path / "c").mkdir()
    ref.assign(**{"errors.sensor_noise_pct": 0.0}).to_csv(tmp_path / "c" / "results.csv",
                                                         index=False)
    pooled = v.load([tmp_path, tmp_path / "c"])   # a path only one folder swept
    assert list(dict.fromkeys(pooled["variant"])) == ["ideal", "ideal sensor_noise_pct=0.0"]
    rows = v.paired_rows(frame, "ideal")
    r = rows.iloc[1]
    # run 5 did not converge: it counts at its end time, 14,400 s
    d = np.array([-50, -60, -70, -80, -90, 14400 - 6050])
    assert r["median_diff_s"] == np.median(d) and (r["faster"], r["slower"]) == (5, 1)
    # packets per vehicle-second: 42,000 receptions / 6 vehicles / the run's end time
    assert r["converged"] == 5 and r["rx_per_s"] == pytest.approx(7000.0 / 14400.0)
    assert rows.iloc[0]["rx_per_s"] == pytest.approx(1.0)
    lines = v.markdown(rows, "AB", "ideal")
    assert lines[2].startswith("| AB1 | ideal |") and "(reference)" in lines[2]
    assert "| 6 | -65.0 [" in lines[3] and "| 5 / 1 / 0 |" in lines[3]
    with pytest.raises(v.UsageError, match="no variant 'aloha'"):
        v.paired_rows(frame, "aloha")
    kept = v.only(pooled, ["ideal sensor_noise_pct=0.0"], "ideal")
    assert list(dict.fromkeys(kept["variant"])) == ["ideal", "ideal sensor_noise_pct=0.0"]
    assert list(dict.fromkeys(v.only(pooled, [], "ideal")["variant"])) == ["ideal"]
    with pytest.raises(v.UsageError, match="no variant 'tdma'"):
        v.only(pooled, ["tdma"], "ideal")


def test_paired_variants_pairs_a_latency_studys_protocols_with_a_variant(tmp_path):
    v = _script("paired_variants")
    runs = np.arange(4)
    sweep = pd.DataFrame({"mission.comms.protocol": '{"kind": "ideal"}', "team_size": 6,
                          "run": runs, "converged": True, "t_end_s": 7000.0,
                          "t_converged_s": [6000.0, 6100.0, 6200.0, 6300.0]})
    sweep.to_csv(tmp_path / "results.csv", index=False)
    study = tmp_path / "study"
    study.mkdir()
    pd.DataFrame({"protocol": ["round_robin"] * 4 + ["ideal"] * 4, "team_size": 6,
                  "bitrate_bps": 80.0, "loss": 0.0, "run": [*runs, *runs],
                  "converged": True, "t_end_s": 7000.0,
                  "t_converged_s": [5990.0, 6150.0, 6180.0, 6250.0, 1, 1, 1, 1]}
                 ).to_csv(study / "results.csv", index=False)
    lines = v.study_lines(study, v.load([tmp_path]), "ideal", "X")
    # the study's own ideal runs are not the reference: the sweep's are (differences
    # -10, +50, -20, -50 s: median -15 s, 3 faster, 1 slower)
    assert len(lines) == 3 and lines[2].startswith("| X1 | round_robin | 6 | 80 | 0 | 4 | -15.0 [")
    assert "| 3 / 1 / 0 |" in lines[2]


def test_the_loss_table_pairs_each_protocol_with_itself_without_loss_at_the_same_rate():
    nan = math.nan
    frame = pd.DataFrame(
        _rows("ideal", [100, 100, 100]) +
        _rows("aloha", [200, 210, 220], bitrate=80.0) +
        _rows("aloha", [300, 300, 300], bitrate=1350.0) +
        _rows("aloha", [230, 200, 260], bitrate=80.0, loss=0.2) +     # +30, -10, +40
        _rows("aloha", [300, 290, nan], bitrate=1350.0, loss=0.2) +   # 0, -10, limit 1800
        _rows("tdma", [400, 400, 400], loss=0.1))                     # no loss-free runs
    t = pa.loss_table(frame)
    assert t[["protocol", "bitrate_bps", "loss"]].values.tolist() == [
        ["aloha", 80.0, 0.2], ["aloha", 1350.0, 0.2]]
    slow = t.iloc[0]
    assert slow.pairs == 3 and slow.median_diff_s == 30.0 and (slow.faster, slow.slower) == (1, 2)
    assert slow.reference_median_s == 210.0          # its own loss-free runs, not the ideal's
    mixed = t.iloc[1]
    assert mixed.median_diff_s == 0.0 and mixed.censored_pairs == 1 and mixed.ties == 1
    assert pa.loss_table(frame[frame.loss == 0]).empty


def test_paired_variants_refuses_a_folder_without_results(tmp_path, capsys):
    v = _script("paired_variants")
    with pytest.raises(SystemExit) as exc:
        v.main([str(tmp_path / "nothing")])
    assert exc.value.code == 2
    assert "no results.csv (a sweep's output) in" in capsys.readouterr().err


@pytest.mark.parametrize("table, args, says", [
    ("run,converged\n0,True\n", ["--reference", "aloha"], "no variant 'aloha'"),
    ("run,converged\n0,True\n", ["--only", "tdma"], "no variant 'tdma'"),
    ("", [], "an empty results.csv in"),
    ("a,b\n1,2\n", [], "no variant 'ideal'; variants: ['all']"),
    ('mission.comms.protocol,run\n"{""kind"": ""ideal""}",0\n', [],
     "results.csv lacks the column"),
])
def test_paired_variants_bad_requests_exit_2_with_the_reason(tmp_path, capsys, table, args,
                                                             says):
    v = _script("paired_variants")
    (tmp_path / "results.csv").write_text(table)
    with pytest.raises(SystemExit) as exc:
        v.main([str(tmp_path), *args])
    assert exc.value.code == 2
    assert says in capsys.readouterr().err
