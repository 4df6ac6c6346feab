"""The water, physically: the seabed clearance (mission and point mass) and near misses."""


from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.pointmass import RunSpec, simulate

# a light 0.3 m above the pool floor, navigation errors in depth too: without a depth
# controller the team's true positions sink through the 8 m floor as it homes in
DEEP = dict(model="mission", seed=5, team={"size": 4, "start": {
    "kind": "surround", "center_m": [0.0, 0.0, -6.5]}},  # starts 5.5-7.5 m deep, in the water
            source={"kind": "light", "position_m": [0.0, 0.0, -7.7]},
            errors={"position_m": 0.5, "position_axes": "xyz", "heading_deg": 5.0},
            stop={"max_time_s": 300.0, "radius_m": 0.5})


def deep_run(**mission):
    pool = mission.pop("pool", {})
    sc = scenarios.validate({**DEEP, "pool": pool,
                             "mission": {"log_buffers": False, **mission}})
    rec = Recorder(0)
    summary = simulate_mission(sc, 0, rec)
    return summary, rec.frame()


def test_depth_control_keeps_every_true_position_above_the_clearance():
    _, free = deep_run()
    floor = -8.0
    assert free.true_z.min() < floor + 0.5  # the failure: below the clearance
    summary, held = deep_run(depth_control=True, pool={"seabed_clearance_m": 0.5})
    z = held.loc[held.event.isin(["fix", "sample", "manoeuvre_end"]), "true_z"]
    assert len(z) > 100 and z.min() >= floor + 0.5 - 1e-12 and z.max() <= 0.0
    clipped = held[held.event == "manoeuvre_start"]
    assert (clipped.target_z >= floor + 0.5 - 1e-12).all()  # targets above the clearance


def test_near_misses_are_logged_and_counted():
    summary, ev = deep_run(min_separation_m=1.5)
    rows = ev[ev.event == "near_miss"]
    assert summary["near_misses"] == len(rows) > 0
    assert (rows.distance_m < 1.5).all() and (rows.vehicle < rows.other).all()
    assert summary["min_separation_m"] == rows.distance_m.min()
    # the same run without the limit: no rows, the same smallest separation
    quiet, ev0 = deep_run()
    assert quiet["near_misses"] == 0 and not (ev0.event == "near_miss").any()
    assert quiet["min_separation_m"] == summary["min_separation_m"]


def test_confined_point_masses_keep_the_seabed_clearance():
    text = ("model: pointmass\nteam: {size: 6, start: {kind: corner}}\n"
            "source: {kind: light, position_m: [0.0, 0.0, -6.0]}\n"
            "errors: {position_m: 1.0, sensor_noise_pct: 10}\nstop: {max_updates: 60}\n"
            "pool: {confine_pointmass: true, seabed_clearance_m: 1.5}\n")
    s = scenarios.loads(text)
    trace = simulate(s, [RunSpec(i, 6, 10.0, 20) for i in range(3)], trace=True).trace
    assert trace["z_m"].min() >= -8.0 + 1.5 - 1e-12


def test_the_documented_ocean_run_reproduces_and_stays_physical():
    """Run 0 of the ocean search from its YAML: the header's time and updates exactly, no
    fix outside [seabed + clearance, surface], no step target below the clearance, and the
    continuous passages below the separation limit at least as close as any cycle end."""
    import re
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scenarios/ocean/pinger_search.yaml"
    head = re.search(r"converged\s*\n#\s*at ([\d,]+) s simulated \((\d+) team updates\)",
                     path.read_text())
    s = scenarios.load(path)
    rec = Recorder(0)
    summary = simulate_mission(s, 0, rec)
    assert summary["t_converged_s"] == float(head[1].replace(",", ""))
    assert summary["updates"] == int(head[2])
    ev = rec.frame()
    floor, surface = s.pool.low_m[2], s.pool.high_m[2]
    z = ev.loc[ev.event == "fix", "true_z"]
    assert len(z) > 3000 and z.min() >= floor + s.pool.seabed_clearance_m - 1e-9
    assert z.max() <= surface
    assert (ev.loc[ev.event == "manoeuvre_start", "target_z"]
            >= floor + s.pool.seabed_clearance_m - 1e-9).all()
    passages = ev[ev.event == "close_approach"]
    assert summary["close_approaches"] == len(passages) > 0
    assert summary["min_approach_m"] <= summary["min_separation_m"] < 10.0
    near = ev[ev.event == "near_miss"]  # every cycle-end near miss lies in a passage
    for r in near.itertuples(index=False):
        mine = passages[(passages.vehicle == r.vehicle) & (passages.other == r.other)
                        & (passages.t_in_s <= r.t) & (passages.t_out_s >= r.t)]
        assert len(mine) == 1 and mine.distance_m.iloc[0] <= r.distance_m + 1e-9
