"""Every float finite and physically bounded, every cross-field rule at its field's line."""

import numpy as np
import pytest

from missionsim import cli
from missionsim.errors import ScenarioError
from missionsim.scenario import load, loads
from missionsim.search.exhaustive import ExhaustiveSpec, lawnmower_lanes, lawnmower_waypoints


def nested(path: str, value: str, extra: str = "") -> str:
    """YAML text setting the dotted ``path`` to ``value`` (one key per line)."""
    keys = path.split(".")
    lines = [("  " * i) + f"{k}:" for i, k in enumerate(keys[:-1])]
    lines.append("  " * (len(keys) - 1) + f"{keys[-1]}: {value}")
    return extra + "\n".join(lines) + "\n"


MISSION = "model: mission\n"
# (dotted path, prefix of the document, shape of the value: scalar or a 3-vector)
FIELDS = [
    ("team.start.center_m", "team:\n  start: {kind: corner}\n", "vec"),
    ("source.position_m", "", "vec"),
    ("source.power", "", "scalar"),
    ("source.threshold", "", "scalar"),
    ("pool.low_m", "", "vec"),
    ("pool.high_m", "", "vec"),
    ("stop.radius_m", "", "scalar"),
    ("stop.max_time_s", "", "scalar"),
    ("search.max_step_m", "", "scalar"),
    ("mission.current_mps", MISSION, "vec"),
    ("mission.comms.channel.sound_speed_mps", MISSION, "scalar"),
    ("mission.comms.channel.bitrate_bps", MISSION, "scalar"),
    ("mission.comms.channel.max_range_m", MISSION, "scalar"),
    ("mission.exhaustive.speed_mps", MISSION, "scalar"),
    ("mission.cycle.sample_hz", MISSION, "scalar"),
    ("errors.position_m", "", "scalar"),
]


def _doc(path, prefix, shape, bad):
    value = f"[{bad}, 0.0, -6.0]" if shape == "vec" else bad
    if prefix.startswith("team:"):
        return "team:\n  start: {kind: corner, center_m: " + value + "}\n"
    return nested(path, value, prefix)


@pytest.mark.parametrize("bad", [".nan", ".inf", "-.inf", "1.0e308", "1.0e400"])
@pytest.mark.parametrize("path,prefix,shape", FIELDS)
def test_non_finite_and_absurd_values_are_rejected_at_their_line(path, prefix, shape, bad):
    text = _doc(path, prefix, shape, bad)
    with pytest.raises(ScenarioError) as info:
        loads(text, "s.yaml")
    problem = info.value.problems[0]
    assert problem.line == text.count("\n"), str(info.value)
    assert problem.path.startswith(path), str(info.value)


def test_tdma_clock_skew_infinity_is_a_scenario_error():
    text = MISSION + "mission:\n  comms:\n    protocol:\n      kind: tdma\n" \
        "      clock_skew_s: .inf\n"
    with pytest.raises(ScenarioError, match=r"s.yaml:6: mission.comms.protocol.clock_skew_s"):
        loads(text, "s.yaml")


def test_the_bounds_leave_room_for_real_values():
    s = loads("source: {kind: pinger, position_m: [3000.0, -2000.0, -4000.0]}\n"
              "pool: {low_m: [-4000, -4000, -4000], high_m: [4000, 4000, 0]}\n"
              "model: mission\nmission: {current_mps: [1.5, -0.5, 0.0]}\n"
              "stop: {max_time_s: 86400}\n")
    assert s.source.position_m[2] == -4000.0
    assert s.mission.current_mps == (1.5, -0.5, 0.0)


# (document, expected line, expected path, message fragment)
CROSS = [
    ("pool:\n  low_m: [-25, -25, -8]\n  high_m: [25, -30, 0]\n", 3, "pool.high_m",
     "high_m y = -30 is not above low_m y = -25"),
    ("team:\n  start:\n    kind: random\n    low_m: [0, 0, 0]\n    high_m: [1, 1, -1]\n", 5,
     "team.start.high_m", "is not above"),
    ("model: mission\nsource:\n  kind: pinger\n  period_s: 1.0\n  pulse_s: 2.0\n", 5,
     "source.pulse_s", "does not fit"),
    ("model: mission\nsource:\n  kind: pinger\n  window_s: 3.0\n", 4, "source.window_s",
     "longer than"),
    ("source:\n  kind: pinger\n", 2, "source.kind", "needs model: mission"),
    ("model: mission\nteam: {size: 3}\nmission:\n  faults:\n    failures:\n"
     "      - {vehicle: 1, t_s: 10}\n      - {vehicle: 3, t_s: 20}\n", 7,
     "mission.faults.failures[1].vehicle", "no such vehicle in a team of 3"),
    ("model: mission\nteam: {size: 4}\nmission:\n  faults:\n    outages:\n"
     "      - t_start_s: 0\n        t_end_s: 10\n        vehicles: [0, 42]\n", 8,
     "mission.faults.outages[0].vehicles[1]", "vehicle 42"),
    ("model: mission\nteam: {size: 2}\nmission:\n  planner_vehicles: [0, 2]\n", 4,
     "mission.planner_vehicles[1]", "vehicle 2"),
    ("model: mission\nmission:\n  comms:\n    protocol:\n      kind: tdma\n"
     "      slots_per_cycle: 3\n", 6, "mission.comms.protocol.slots_per_cycle",
     "3 slots per cycle leave some of the 10 vehicles"),
    ("model: mission\nmission:\n  faults:\n    outages:\n      - t_start_s: 50\n"
     "        t_end_s: 20\n", 6, "mission.faults.outages[0].t_end_s", "not after"),
    ("team:\n  size: 2\n  start:\n    kind: explicit\n    positions_m: [[0, 0, 0], [1, 1]]\n",
     5, "team.start.positions_m[1]", "2 coordinates; dims is 3"),
    ("model: mission\nmission:\n  exhaustive: {low_m: [10, 0], high_m: [0, 5]}\n", 3,
     "mission.exhaustive.high_m", "is not above"),
    ("team: {size: 1001}\n", 1, "team.size", "less than or equal to 1000"),
    ("model: mission\npool: {low_m: [-1.0e5, -1.0e5, -8], high_m: [1.0e5, 1.0e5, 0]}\n"
     "mission:\n  exhaustive:\n    spacing_m: 0.5\n", 5, "mission.exhaustive.spacing_m",
     "400,000 lanes 0.5 m apart"),
    ("model: mission\nmission:\n  exhaustive: {spacing_m: 1.0e-320}\n", 3,
     "mission.exhaustive.spacing_m", "greater than or equal to 0.01"),
    ("search: {method: history, history_updates: 1000000}\n", 1, "search.history_updates",
     "less than or equal to 1000"),
]


@pytest.mark.parametrize("text,line,path,fragment", CROSS)
def test_cross_field_rules_are_reported_at_the_field_concerned(text, line, path, fragment):
    with pytest.raises(ScenarioError) as info:
        loads(text, "s.yaml")
    assert str(info.value).startswith(f"s.yaml:{line}: {path}: "), str(info.value)
    assert fragment in str(info.value)


def test_tdma_with_enough_slots_and_a_pointmass_with_vehicle_ids_are_fine():
    loads("model: mission\nteam: {size: 3}\n"
          "mission: {comms: {protocol: {kind: tdma, slots_per_cycle: 6}}}\n")
    # the mission section is not used by the point-mass model: its ids are not checked
    loads("team: {size: 3}\nmission: {planner_vehicles: [5]}\n")


def test_the_lawnmower_is_made_lazily_and_matches_the_eager_track():
    spec = ExhaustiveSpec(spacing_m=5.0)
    start = np.array([-20.0, -20.0, -3.0])
    eager = lawnmower_waypoints(start, 1, 3, spec, (-25, -25), (25, 25), 5000.0)
    lanes = lawnmower_lanes(start, 1, 3, spec, (-25, -25), (25, 25))
    lazy = np.vstack([next(lanes) for _ in range(len(eager))])[:len(eager)]
    np.testing.assert_array_equal(lazy, eager)


def test_a_huge_time_limit_builds_no_track_in_advance():
    from missionsim.batch.runner import run_one

    s = load("scenarios/thesis/pool_light_round_robin.yaml",
             {"stop.max_time_s": 1e8, "stop.radius_m": 1e5})  # converged at once
    row = run_one(s, 0)[0]
    assert row["converged"]


def test_nan_override_exits_2(tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["run", "scenarios/thesis/corner.yaml", "--out", str(out),
                     "--set", "team.start.center_m=[.nan,25,-6]"])
    assert code == 2
    err = capsys.readouterr().err
    assert "team.start.center_m[0]" in err and "finite" in err
    assert not out.exists()
