"""The SimPy mission of Ch. III: the cycle, buffers, phases, faults, reproducibility."""

import pickle

import numpy as np
import pytest

from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.planning import get_planner
from missionsim.search.cooperative import well_posed

POOL = dict(team={"size": 6, "start": {"kind": "surround"}})


def planner():
    return get_planner("straight")


def scenario(mission: dict | None = None, **kw):
    """The real Scenario with ``model: mission`` and the given mission section."""
    return scenarios.validate({"model": "mission", **kw, "mission": mission or {}})


def test_the_scenario_text_carries_the_mission_section():
    sc = scenarios.loads("model: mission\nteam: {size: 3}\n"
                         "mission: {log_samples: false, cycle: {sample_hz: 4}}\n")
    assert sc.mission.cycle.n_samples == 20 and not sc.mission.log_samples


def run(mission=None, seed=1, run_index=0, **kw):
    kw = {**POOL, **kw}
    sc = scenario(mission or {}, seed=seed, **kw)
    rec = Recorder(run_index)
    summary = simulate_mission(sc, run_index, rec, planner=planner())
    return sc, summary, rec.frame()


@pytest.fixture(scope="module")
def pool_run():
    return run(stop={"max_time_s": 140.0})


def test_25_samples_per_vehicle_per_cycle_at_5hz(pool_run):
    _, _, df = pool_run
    s = df[df.event == "sample"]
    cycle = np.floor((s.t.to_numpy() - 1e-9) / 7.0).astype(int)
    counts = s.groupby([s.vehicle, cycle]).size()
    full = counts[counts.index.get_level_values(1) < 140 // 7 - 1]
    assert (full == 25).all() and len(full) == 6 * (140 // 7 - 1)
    v0 = s[s.vehicle == 0].t.to_numpy()[:25]
    np.testing.assert_allclose(v0, 2.0 + np.arange(1, 26) / 5.0)


def test_fix_at_the_end_of_each_positioning_window(pool_run):
    _, _, df = pool_run
    fixes = df[(df.event == "fix") & (df.vehicle == 3)].t.to_numpy()
    np.testing.assert_allclose(fixes, 2.0 + 7.0 * np.arange(len(fixes)))


def _replay_optdata_switch(df, vehicle, spec):
    """Rebuild Optdata from the event rows: (row of the first well-posed state, row of the
    phase switch), either None when it never happens."""
    rows = df[df.vehicle == vehicle].reset_index(drop=True)
    switch = rows.index[rows.event == "phase_switch"]
    switch = int(switch[0]) if len(switch) else None
    held = []
    for i, r in rows.iterrows():
        if r.buffer != "optdata" or r.event not in ("buffer_insert", "buffer_evict"):
            continue
        key = (r.value, r.x, r.y, r.z)
        if r.event == "buffer_insert":
            held.append(key)
        else:
            held.remove(key)
        if i + 1 < len(rows) and rows.event[i + 1] == "buffer_evict":
            continue  # the state is complete after the eviction
        if len(held) >= 10:
            pts = np.array(held)[None, :, 1:]
            if well_posed(pts, np.ones(pts.shape[:2], bool), spec)[0]:
                return i, switch
    return None, switch


def test_phase_switch_happens_exactly_when_optdata_first_allows_a_fit(pool_run):
    sc, _, df = pool_run
    switched = 0
    for v in range(6):
        first_ok, switch = _replay_optdata_switch(df, v, sc.search)
        if first_ok is None:
            assert switch is None, f"vehicle {v} switched without a well-posed Optdata"
            continue
        assert switch == first_ok + 1, f"vehicle {v}: well posed at row {first_ok}, " \
            f"switch at row {switch}"
        switched += 1
    assert switched >= 3


def test_updates_one_per_cycle_after_the_fix_and_capped(pool_run):
    sc, _, df = pool_run
    up = df[df.event == "update"]
    assert len(up) > 0
    fixes = df[df.event == "fix"][["t", "vehicle"]]
    merged = up.merge(fixes, on=["t", "vehicle"])
    assert len(merged) == len(up)  # every update is at one of its vehicle's fixes
    assert not up.duplicated(["vehicle", "t"]).any()
    step = np.sqrt(up.step_x**2 + up.step_y**2 + up.step_z**2)
    assert (step <= sc.search.max_step_m + 1e-9).all()
    first_switch = df[df.event == "phase_switch"].groupby("vehicle").t.min()
    first_update = up.groupby("vehicle").t.min()
    assert (first_update > first_switch[first_update.index]).all()


def test_manoeuvres_are_timed_events(pool_run):
    _, _, df = pool_run
    start = df[df.event == "manoeuvre_start"].reset_index(drop=True)
    end = df[df.event == "manoeuvre_end"]
    assert len(start) > 0
    for _, r in start.head(20).iterrows():
        ends = end[(end.vehicle == r.vehicle) & (end.t >= r.t - 1e-9)].t
        assert ends.min() == pytest.approx(r.t + r.duration_s)
        # a <= 1 m step at 1 m/s, plus the planner's turn on the spot (<= pi rad at 1 rad/s
        # in heading and pitch, straight.py)
        assert 0 < r.duration_s <= 1.0 + 2 * np.pi + 1e-9


def test_same_seed_identical_event_table_and_other_seed_differs():
    mission = {"log_samples": True}
    errors = {"sensor_noise_pct": 5.0, "position_m": 0.5, "heading_deg": 10.0}
    _, s1, a = run(mission, seed=7, errors=errors, stop={"max_time_s": 80.0})
    _, s2, b = run(mission, seed=7, errors=errors, stop={"max_time_s": 80.0})
    _, _, c = run(mission, seed=8, errors=errors, stop={"max_time_s": 80.0})
    assert a.equals(b)
    assert s1 == s2 or str(s1) == str(s2)
    assert not a.equals(c)


def test_dead_reckoning_believed_vs_true_positions():
    _, _, exact = run(stop={"max_time_s": 30.0})
    s = exact[exact.event == "sample"]
    np.testing.assert_allclose(s[["x", "y", "z"]].to_numpy(),
                               s[["true_x", "true_y", "true_z"]].to_numpy(), atol=1e-9)
    _, _, drift = run({"current_mps": (0.2, 0.0, 0.0)}, stop={"max_time_s": 30.0})
    s = drift[(drift.event == "sample") & (drift.t < 9.0)]  # first window, from the fix
    lag = s.true_x.to_numpy() - s.x.to_numpy()
    np.testing.assert_allclose(lag, 0.2 * (s.t.to_numpy() - 2.0), atol=1e-9)


def test_pool_team_converges_and_summary_is_complete():
    _, summary, df = run(stop={"max_time_s": 1500.0})
    assert summary["converged"], summary["reason"]
    assert summary["reason"] == ""
    assert 0 < summary["t_first_detection_s"] <= summary["t_all_cooperative_s"] \
        <= summary["t_converged_s"]
    assert summary["bytes_on_air"] == df[df.event == "broadcast_start"].bytes.sum()
    assert summary["info_age_max_s"] >= summary["info_age_mean_s"] >= 0
    assert (df.event == "convergence").sum() == 1


def test_each_vehicle_broadcasts_every_7n_seconds_under_round_robin(pool_run):
    _, _, df = pool_run
    b = df[df.event == "broadcast_start"]
    assert len(b) > 6
    for v, g in b.groupby("vehicle"):
        gaps = np.diff(g.t.to_numpy())
        assert np.all(np.isclose(gaps % 42.0, 0.0) | np.isclose(gaps % 42.0, 42.0))
        assert np.isclose(g.t.to_numpy() % 42.0, 7.0 * (v + 1) % 42.0).all()


def test_failed_vehicle_goes_silent_and_the_mission_goes_on():
    faults = {"failures": [{"vehicle": 2, "t_s": 30.0}]}
    _, summary, df = run({"faults": faults}, stop={"max_time_s": 140.0})
    assert summary["failed_vehicles"] == [2]
    dead = df[df.vehicle == 2]
    # after the failure only the protocol's record of its silent turns (reason "dead")
    silent = dead[(dead.event == "slot_silent") & (dead.t >= 30.0)]
    assert len(silent) > 0 and (silent.reason == "dead").all()
    assert (dead[~dead.event.isin(["failure", "slot_silent", "energy"])].t < 30.0).all()
    assert dead[dead.event == "energy"].t.tolist() == [30.0]   # its account ends there
    assert dead[dead.event == "failure"].t.tolist() == [30.0]
    assert (df[(df.event == "broadcast_start") & (df.vehicle == 2)].t < 30.0).all()
    assert (df[df.event.isin(["reception", "loss", "collision"])
               & (df.vehicle == 2)].t < 30.0).all()
    others = df[(df.event == "fix") & (df.vehicle != 2)]
    assert others.t.max() > 130.0


def test_positioning_outage_and_burst_loss():
    faults = {"outages": [{"t_start_s": 20.0, "t_end_s": 40.0, "vehicles": [1]}],
              "burst_loss": [{"t_start_s": 40.0, "t_end_s": 70.0, "probability": 1.0}]}
    _, _, df = run({"faults": faults}, stop={"max_time_s": 120.0})
    out = df[(df.event == "outage") & (df.kind == "positioning")]
    assert sorted(out.t.tolist()) == [23.0, 30.0, 37.0] and set(out.vehicle) == {1}
    assert not ((df.event == "fix") & (df.vehicle == 1) & df.t.between(20, 39.9)).any()
    rec = df[df.event.isin(["reception", "loss"])]
    started = rec.t - rec.delay_s  # not exact (airtime), but all in-burst draws are lost
    in_burst = rec[(rec.t >= 45.0) & (rec.t < 70.0)]
    assert len(in_burst) > 0 and (in_burst.event == "loss").all()
    assert (rec[rec.t > 80.0].event == "reception").any() or started.max() < 70.0


def test_a_run_that_cannot_converge_says_so():
    far = {"kind": "pinger", "position_m": (50_000.0, 0.0, -4000.0)}
    corner = {"size": 6, "start": {"kind": "corner"}}  # 50 km from the beacon
    strip = {"low_m": (-60_000.0, -1000.0, -4000.0), "high_m": (60_000.0, 1000.0, 0.0)}
    _, summary, _ = run(source=far, team=corner, pool=strip, stop={"max_time_s": 70.0})
    assert not summary["converged"]
    assert "time limit" in summary["reason"] and "never detected" in summary["reason"]
    faults = {"failures": [{"vehicle": v, "t_s": 10.0 + v} for v in range(6)]}
    _, summary, _ = run({"faults": faults}, stop={"max_time_s": 500.0})
    assert not summary["converged"] and summary["reason"].startswith("all vehicles failed")
    assert summary["t_end_s"] == 15.0


def test_update_limit_is_reported():
    _, summary, _ = run(stop={"max_time_s": 3000.0, "max_updates": 3})
    assert not summary["converged"] and "update limit" in summary["reason"]


def test_scenario_and_summary_pickle_for_worker_pools():
    sc = scenario({}, **POOL, stop={"max_time_s": 40.0})
    again = pickle.loads(pickle.dumps(sc))
    a = simulate_mission(sc, 3, Recorder(3), planner=planner())
    b = simulate_mission(again, 3, Recorder(3), planner=planner())
    assert str(a) == str(b)
    pickle.dumps(a)


def test_pinger_mission_hears_one_sample_in_five():
    pinger = {"kind": "pinger", "position_m": (0.0, 0.0, -6.0)}
    _, _, df = run(source=pinger, stop={"max_time_s": 60.0})
    s = df[df.event == "sample"]
    frac = s.detected.astype(bool).mean()
    assert frac == pytest.approx(0.2, abs=0.01)
