"""The dose-response study's statistics: censoring, bootstrap intervals, the fit, sets."""

import numpy as np
import pandas as pd
import pytest

from missionsim.cli.main import main
from missionsim.studies import dose_response as dr


def _table():
    rng = np.random.default_rng(0)
    rows = []
    for ttl in (np.nan, 140.0):
        for d in (0.0, 70.0, 140.0):
            for run in range(30):
                age = 40.0 + d + rng.normal(0, 3)
                t = 200.0 + 2.0 * age + rng.normal(0, 20)
                conv = not (d == 140.0 and run < 3)
                rows.append({"delay_s": d, "ttl_s": ttl, "run": run, "converged": conv,
                             "t_converged_s": t if conv else np.nan,
                             "t_end_s": t if conv else 2400.0, "info_age_mean_s": age,
                             "modem_energy_j": 100.0, "propulsion_energy_j": 10.0})
    return pd.DataFrame(rows)


def test_sets_sweep_the_delay_and_the_rule():
    s = dr.sets((0.0, 7.0), (None, 140.0))
    assert s == ["mission.comms.protocol={kind: ideal, delay_s: 0},{kind: ideal, delay_s: 7}",
                 "mission.memory.ttl_s=null,140"]


def test_non_converged_runs_count_at_the_time_limit():
    t = _table()
    cens = dr.censored_times(t)
    assert np.all(cens[~t.converged.to_numpy()] == 2400.0)
    pts = dr.point_table(t)
    row = pts[(pts.delay_s == 140.0) & pts.ttl_s.isna()].iloc[0]
    assert row.runs == 30 and row.converged == 27
    assert row.t_ci_low_s <= row.t_median_s <= row.t_ci_high_s


def test_bootstrap_interval_covers_the_median_of_a_known_distribution():
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(60):
        x = rng.normal(10.0, 2.0, 25)
        lo, hi = dr.bootstrap_median_ci(x, rng, n=400)
        hits += lo <= 10.0 <= hi
    assert hits >= 50          # nominal 95 %: about 57 of 60
    assert all(np.isnan(v) for v in dr.bootstrap_median_ci([], rng))


def test_fit_recovers_the_slope():
    fits = dr.fit_table(_table())
    assert len(fits) == 2
    for _, f in fits.iterrows():
        assert f.slope_ci_low < f.slope_s_per_s < f.slope_ci_high
        assert f.slope_ci_low < 2.6 and f.slope_ci_high > 1.5   # the censored runs pull up
        assert f.spearman > 0.8


def test_bad_delays_are_a_cli_error(tmp_path, capsys):
    assert main(["study", "dose", "--out", str(tmp_path / "o"), "--delays", "0,x"]) == 2
    assert "--delays" in capsys.readouterr().err
    assert main(["study", "dose", "--out", str(tmp_path / "o"), "--delays", "-5"]) == 2


def test_sets_sweep_the_stale_fit_give_up_when_asked():
    s = dr.sets((0.0,), (None,), ("a.b=1",), (None, 400.0))
    assert s == ["mission.comms.protocol={kind: ideal, delay_s: 0}", "mission.memory.ttl_s=null",
                 "mission.recovery.stale_s=null,400", "a.b=1"]
    ocean = dr.SCALES["ocean"]
    assert ocean.stales_s == (None, 400.0) and ocean.ttls_s == (None,)
    assert len(ocean.delays_s) >= 5 and ocean.delays_s[0] == 0.0
    assert dr.SCALES["pool"].stales_s is None   # the pool keeps its base's give-up


def test_the_band_of_an_exact_line_is_the_line_and_widens_away_from_the_mean():
    rng = np.random.default_rng(4)
    x = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    fit, lo, hi = dr.fit_band(x, 3.0 + 2.0 * x, np.array([0.0, 30.0, 60.0]), rng, n=200)
    np.testing.assert_allclose(fit, [3.0, 63.0, 123.0])
    np.testing.assert_allclose(lo, fit, atol=1e-9)
    np.testing.assert_allclose(hi, fit, atol=1e-9)
    x = rng.uniform(0, 100, 60)
    y = 5.0 + 1.5 * x + rng.normal(0, 10, 60)
    ages = np.array([x.min(), x.mean(), x.max()])
    fit, lo, hi = dr.fit_band(x, y, ages, rng, n=500)
    width = hi - lo
    assert np.all(lo <= fit) and np.all(fit <= hi)
    assert width[1] < width[0] and width[1] < width[2]   # narrowest at the mean age
    # one age only: no line
    assert np.isnan(dr.fit_band([1.0, 1.0], [2.0, 3.0], [1.0], rng)[0]).all()


def test_the_band_covers_the_true_line_about_95_in_100():
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(40):
        x = rng.uniform(0, 100, 40)
        y = 5.0 + 1.5 * x + rng.normal(0, 10, 40)
        _, lo, hi = dr.fit_band(x, y, np.array([50.0]), rng, n=300)
        hits += bool(lo[0] <= 80.0 <= hi[0])
    assert hits >= 33      # nominal 38 of 40


def test_points_and_fits_are_per_rule_pair():
    t = pd.concat([_table().assign(stale_s=np.nan), _table().assign(stale_s=400.0)])
    pts = dr.point_table(t)
    assert len(pts) == 2 * 2 * 3
    row = pts[(pts.delay_s == 140.0) & pts.ttl_s.isna() & (pts.stale_s == 400.0)].iloc[0]
    assert row.runs == 30 and row.converged == 27 and row.not_converged == 3
    fits = dr.fit_table(t)
    assert len(fits) == 4 and set(fits.stale_s.dropna()) == {400.0}
    band = dr.band_table(t)
    assert len(band) == 4 * len(dr.BAND_QUANTILES)
    assert (band.t_band_low_s <= band.t_fit_s).all() and (band.t_fit_s <= band.t_band_high_s).all()
    # an older study's runs without the column: the tables leave it out
    assert "stale_s" not in dr.point_table(_table()) and "stale_s" not in dr.fit_table(_table())
    assert dr.rule_text(None, 400.0, "entered") == ("memory.ttl_s: off; recovery.stale_s: "
                                                    "400 s, entered clock")
    assert dr.rule_text(140.0, np.nan) == "memory.ttl_s: 140 s; recovery.stale_s: off"


def test_bad_rule_lists_are_a_cli_error(tmp_path, capsys):
    out = str(tmp_path / "o")
    for option, text in (("--stale", "0,x"), ("--stale", "400,400"), ("--ttl", "-3"),
                         ("--delays", "null")):
        assert main(["study", "dose", "--out", out, option, text]) == 2
        assert option in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_small_dose_study_sweeps_both_stale_rules(tmp_path):
    """Four runs of a 4-AUV pool, 300 s: the runs table names each run's rules and clock,
    and the band table and figure are written."""
    import yaml

    from missionsim import bundled

    doc = yaml.safe_load(bundled.path("protocols/latency_base.yaml").read_text())
    doc["team"]["size"] = 4
    doc["stop"]["max_time_s"] = 300.0
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(doc))
    table, points, fits, paths = dr.run_study(
        tmp_path / "dose", runs=1, delays=(0.0, 70.0), ttls=(None,), stales=(None, 280.0),
        executor="serial", jobs=1, scenario=base)
    assert len(table) == 4 and set(table.stale_clock) == {"entered"}
    assert table.stale_s.isna().sum() == 2 and (table.stale_s == 280.0).sum() == 2
    assert len(points) == 4 and points.runs.eq(1).all()
    assert {"runs", "points", "fit", "band", "figure"} <= set(paths)
    assert (tmp_path / "dose" / "fit_band.csv").is_file()
    runs = pd.read_csv(tmp_path / "dose" / "runs.csv")
    assert set(runs.columns) >= {"delay_s", "ttl_s", "stale_s", "stale_clock", "converged"}


def test_the_log_curve_is_recovered_and_beats_the_line_on_a_bent_relation():
    rng = np.random.default_rng(6)
    age = rng.uniform(20, 1500, 80)
    t = pd.DataFrame({"delay_s": 0.0, "ttl_s": np.nan, "run": range(80), "converged": True,
                      "t_converged_s": 5000.0 + 900.0 * np.log(age) + rng.normal(0, 50, 80),
                      "t_end_s": 14400.0, "info_age_mean_s": age})
    f = dr.fit_table(t).iloc[0]
    assert f.log_slope_ci_low < 900.0 < f.log_slope_ci_high
    assert f.r2_log > 0.95 and f.r2_log > f.r2_linear
    exact = t.assign(t_converged_s=1.0 + 2.0 * age)
    g = dr.fit_table(exact).iloc[0]
    assert abs(g.r2_linear - 1.0) < 1e-12 and g.r2_log < 1.0


def test_rule_pairs_pair_the_give_up_with_the_same_runs_without_it():
    rows = []
    for stale, times in ((np.nan, [100.0, 200.0, 300.0]), (400.0, [90.0, 200.0, 250.0])):
        for run, t in enumerate(times):
            rows.append({"delay_s": 70.0, "ttl_s": np.nan, "stale_s": stale, "run": run,
                         "converged": True, "t_converged_s": t, "t_end_s": t,
                         "t_all_cooperative_s": 50.0, "reacquisitions": 1 if stale > 0 else 0,
                         "info_age_mean_s": 60.0})
    pairs = dr.rule_pairs(pd.DataFrame(rows))
    assert len(pairs) == 1
    p = pairs.iloc[0]
    assert (p.pairs, p.faster, p.slower, p.ties) == (3, 2, 0, 1)
    assert p.median_diff_s == -10.0 and p.stale_s == 400.0
    assert p.reacquisitions_on == 3 and p.reacquisitions_off == 0
    assert p.coop_phase_on_s == 150.0 and p.coop_phase_off_s == 150.0
    assert dr.rule_pairs(_table()).empty      # the give-up was not swept


def test_a_dose_studys_chunk_size_cuts_its_tasks_and_leaves_its_runs_alone(tmp_path):
    """``--chunk-size 1``: every run is stored as its own task (what an interrupted study
    keeps), and the runs table is the default chunking's, value for value."""
    import yaml

    from missionsim import bundled

    doc = yaml.safe_load(bundled.path("protocols/latency_base.yaml").read_text())
    doc["team"]["size"] = 4
    doc["stop"]["max_time_s"] = 300.0
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(doc))
    tables = {}
    for size in (None, 1):
        table, *_ = dr.run_study(tmp_path / f"dose{size}", runs=2, delays=(0.0,),
                                 ttls=(None,), executor="serial", jobs=1, scenario=base,
                                 chunk_size=size)
        tables[size] = table
    parts = sorted((tmp_path / "dose1" / "sweep").rglob("parts/*.parquet"))
    assert len(parts) == 2                          # one task a run
    assert len(list((tmp_path / "doseNone" / "sweep").rglob("parts/*.parquet"))) == 1
    pd.testing.assert_frame_equal(tables[None].drop(columns=["wall_time_s"], errors="ignore"),
                                  tables[1].drop(columns=["wall_time_s"], errors="ignore"))
    with pytest.raises(SystemExit) as stop:
        main(["study", "dose", "--out", str(tmp_path / "bad"), "--chunk-size", "0"])
    assert stop.value.code == 2 and not (tmp_path / "bad").exists()
