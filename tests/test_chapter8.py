"""Ch. VIII: DPIP manoeuvres in the mission (planner outcome, tf rule, fallback, the water
box) and the ``reproduce chapter8`` command on a reduced scenario."""

import numpy as np
import pandas as pd
import pytest
import yaml

from missionsim import cli
from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.planning.timing import integration_time
from missionsim.reproduce import chapter8

SHORT = {"team.size": 4, "stop.max_time_s": 23.0}  # updates at the fixes of 9 and 16 s


def mission(overrides=None, planner="dpip"):
    raw = chapter8.base_document()
    sc = chapter8.case_scenario(raw, {**SHORT, **(overrides or {})}, planner)
    rec = Recorder(0)
    return sc, simulate_mission(sc, 0, rec), rec.frame()


@pytest.fixture(scope="module")
def dpip_run():
    return mission()


def test_manoeuvre_start_carries_the_dpip_outcome(dpip_run):
    _, summary, df = dpip_run
    m = df[df.event == "manoeuvre_start"]
    assert len(m) >= 4 and (m.planner == "dpip").all()
    ok = m[m.converged.astype(bool)]
    assert len(ok) == len(m) - summary["planner_failures"] and len(ok) > 0
    assert (ok.method == "dpip").all() and (ok.iterations >= 1).all()
    assert (ok.constraint_error < 1e-6).all()
    assert (m.min_u3_mps >= 0.01 - 1e-9).all()  # DPIP's forward-motion bound
    np.testing.assert_allclose(ok.planned_duration_s, ok.tf_s)
    np.testing.assert_allclose(ok.duration_s, ok.tf_s)
    assert summary["manoeuvres"] == len(m)


def test_tf_follows_the_integration_time_rule(dpip_run):
    _, _, df = dpip_run
    m = df[df.event == "manoeuvre_start"].drop(columns=["x", "y", "z"])
    up = df[df.event == "update"][["vehicle", "update", "x", "y", "z"]]
    both = m.merge(up, on=["vehicle", "update"])
    assert len(both) == len(m)
    for r in both.itertuples():
        start = [r.start_heading_rad, 0.0, r.x, r.y, r.z]
        target = [0.0, 0.0, r.target_x, r.target_y, r.target_z]
        assert r.tf_s == integration_time(start, target)


def test_dpip_flown_path_reaches_the_target(dpip_run):
    _, _, df = dpip_run
    m = df[(df.event == "manoeuvre_start") & df.converged.fillna(False).astype(bool)]
    e = df[df.event == "manoeuvre_end"].set_index(["vehicle", "update"])
    for r in m.itertuples():
        end = e.loc[(r.vehicle, r.update)]
        assert np.allclose([end.x, end.y, end.z], [r.target_x, r.target_y, r.target_z],
                           atol=1e-6)


def test_speed_rule_and_unconverged_plans_fall_back_to_straight():
    opts = {"mission.manoeuvre_time": "speed",
            "mission.planner_options": {"max_iterations": 1}}
    _, summary, df = mission(opts)
    m = df[df.event == "manoeuvre_start"]
    assert len(m) > 0 and summary["planner_failures"] == (~m.converged.astype(bool)).sum() > 0
    failed = m[~m.converged.astype(bool)]
    assert (failed.method == "straight").all() and (failed.fallback == "straight").all()
    assert (failed.plan_reason.str.contains("iteration limit")).all()
    assert summary["fallbacks"] == len(failed)
    up = df[df.event == "update"].set_index(["vehicle", "update"])
    for r in m.itertuples():
        u = up.loc[(r.vehicle, r.update)]
        length = np.linalg.norm([r.target_x - u.x, r.target_y - u.y, r.target_z - u.z])
        assert r.tf_s == pytest.approx(length / 1.0)


def test_hold_fallback_keeps_station():
    _, summary, df = mission({"mission.planner_options": {"max_iterations": 1},
                              "mission.planner_fallback": "hold"})
    m = df[(df.event == "manoeuvre_start") & (df.fallback == "hold")]
    assert len(m) > 0 and (m.duration_s == 0).all() and summary["fallbacks"] >= len(m)


MARGIN_M = 1.5


def _above_surface(keep: bool):
    """A light 0.3 m under the surface, inside the 1.5 m margin the mission keeps from
    every face: its steps aim above the margin's plane, and ``keep_in_water`` clips them."""
    doc = {"model": "mission", "seed": 3, "team": {"size": 4, "start": {
        "kind": "surround", "radius_m": 6.0, "center_m": [0.0, 0.0, -1.0]}},
        "source": {"kind": "light", "position_m": [0.0, 0.0, -0.3]},
        "stop": {"max_time_s": 80.0},
        "mission": {"keep_in_water": keep, "water_margin_m": MARGIN_M,
                    "comms": {"protocol": {"kind": "ideal"}},
                    "exhaustive": {"speed_mps": 0.1}}}
    rec = Recorder(0)
    summary = simulate_mission(scenarios.validate(doc), 0, rec)
    return summary, rec.frame()


def test_steps_are_clipped_into_the_water():
    summary, df = _above_surface(True)
    m = df[df.event == "manoeuvre_start"]
    assert len(m) > 0 and summary["clipped_steps"] > 0
    assert (m.target_z <= -MARGIN_M + 1e-12).all()
    assert summary["clipped_steps"] == (df.event == "step_clipped").sum()
    summary, df = _above_surface(False)  # the switch: the light pulls them past the margin
    assert summary["clipped_steps"] == 0
    assert (df[df.event == "manoeuvre_start"].target_z > -MARGIN_M).any()


def test_path_agreement_is_the_distance_after_each_update():
    rows = []
    for v in (0, 1):
        rows.append({"t": 2.0, "vehicle": v, "event": "fix", "true_x": 0.0, "true_y": 0.0,
                     "true_z": 0.0})
        rows.append({"t": 2.0, "vehicle": v, "event": "update", "update": 1})
        rows.append({"t": 3.0, "vehicle": v, "event": "manoeuvre_end", "update": 1,
                     "true_x": 1.0, "true_y": 0.0, "true_z": 0.0})
        rows.append({"t": 9.0, "vehicle": v, "event": "fix", "true_x": 1.0, "true_y": 0.0,
                     "true_z": 0.0})
        rows.append({"t": 9.0, "vehicle": v, "event": "update", "update": 2})  # no manoeuvre
    a = pd.DataFrame(rows)
    b = a.copy()
    b.loc[(b.event == "manoeuvre_end") & (b.vehicle == 1), "true_z"] = 0.3
    b.loc[(b.event == "fix") & (b.t == 9.0) & (b.vehicle == 0), "true_y"] = 0.4
    got = chapter8.path_agreement(a, b)
    assert got["agreement_pairs"] == 4
    assert got["agreement_max_m"] == pytest.approx(0.4)
    assert got["agreement_mean_m"] == pytest.approx(0.7 / 4)
    assert got["agreement_z_max_m"] == pytest.approx(0.3)
    assert chapter8.path_agreement(a, b, vehicles=[1])["agreement_max_m"] == pytest.approx(0.3)


def test_reproduce_chapter8_writes_its_files(tmp_path, monkeypatch):
    # one condition and one corner keep it fast; the full set is what the command runs
    monkeypatch.setattr(chapter8, "CONDITIONS", {"heading_30deg": {"errors.heading_deg": 30.0}})
    monkeypatch.setattr(chapter8, "CORNERS", {"top_left": (-24.0, 24.0)})
    raw = chapter8.base_document()
    raw["team"]["size"] = 4
    raw["stop"]["max_time_s"] = 23.0
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    assert cli.main(["reproduce", "chapter8", "--out", str(out), "--runs", "1", "--jobs", "1",
                     "--scenario", str(small), "--quiet"]) == 0
    table = pd.read_csv(out / "chapter8.csv")
    assert set(table.case) == set(chapter8.CONDITIONS) and set(table.planner) == {
        "dpip", "straight"}
    dpip = table[table.planner == "dpip"]
    assert (dpip.plans > 0).all() and dpip.agreement_pairs.gt(0).all()
    corners = pd.read_csv(out / "chapter8_corners.csv")
    assert len(corners) == 2 * len(chapter8.CORNERS)
    team = corners[corners.planner == "dpip"]
    assert (team.plans == team.manoeuvres).all()  # the whole team flies DPIP
    for name in [*chapter8.CONDITIONS, *(f"corner_{c}" for c in chapter8.CORNERS)]:
        assert (out / f"{name}.png").stat().st_size > 1000
    report = (out / "report.md").read_text()
    assert "heading_30deg" in report and "agree max" in report
    assert "converged (95 % CI)" in report and "Against the thesis" in report
