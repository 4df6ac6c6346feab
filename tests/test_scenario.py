"""Scenario loading: every malformed file names file, line and field, exit code 2."""

import json
import textwrap

import pytest
from pydantic import ValidationError

from missionsim import cli
from missionsim.errors import ScenarioError
from missionsim.scenario import Scenario, load, loads, with_overrides

GOOD = """\
name: ok
team:
  size: 10
  start: {kind: corner}
"""

# (YAML text, expected line, expected field path, expected message fragment)
MALFORMED = [
    ("team:\n  size: -3\n", 2, "team.size", "greater than or equal to 1"),
    ("team:\n  size: 10\n  bogus: 1\n", 3, "team.bogus", "unknown key"),
    ("search:\n  max_step_m: 0\n", 2, "search.max_step_m", "greater than 0"),
    ("search:\n  hessian_repair: magic\n", 2, "search.hessian_repair", "'flip'"),
    ("errors:\n  heading_deg: 500\n", 2, "errors.heading_deg", "less than or equal to 180"),
    ("dims: 4\n", 1, "dims", "2 or 3"),
    ("team:\n  start:\n    kind: corner\n    radius_m: abc\n", 4, "team.start.radius_m",
     "valid number"),
    ("team:\n  start:\n    kind: spiral\n", 3, "team.start.kind",
     "unknown kind 'spiral'; one of corner"),
    ("team:\n  start:\n    kind: null\n", 3, "team.start.kind", "unknown kind null"),
    ("source:\n  kind: null\n", 2, "source.kind", "null is not a source kind"),
    ("seed: 010\n", 1, "seed", "YAML 1.1 reads it as octal, 8"),
    ("stop:\n  max_time_s: 1:30\n", 2, "stop.max_time_s", "base 60, 90"),
    ("team:\n  size: 3\n  size: 4\n", 3, "team.size", "duplicate key 'size' (also on line 2)"),
    ("pool:\n  seabed_clearance_m: 8\n", 2, "pool.seabed_clearance_m", "leaves no water"),
    ("model: mission\nmission:\n  water_margin_m: 4.5\n", 3, "mission.water_margin_m",
     "leaves no water along z"),
    ("model: mission\nmission:\n  cycle: {positioning_s: 1, sampling_s: 1}\n", 3,
     "mission.cycle", "round_robin cycle 2.00 s cannot hold"),
    ("model: mission\nmission:\n  comms:\n    protocol: {kind: tdma, slot_s: 3}\n", 4,
     "mission.comms.protocol.slot_s", "tdma slot 3.00 s cannot hold"),
    ("model: mission\nmission:\n  comms:\n    channel:\n      reception: sinr\n"
     "      modem_rate: 5\n      acoustics: {centre_khz: 2.0}\n", 7,
     "mission.comms.channel.acoustics.centre_khz", "the band would reach below 0 Hz"),
    ("model: mission\nmission:\n  comms:\n    channel: {modem_rate: null, bitrate_bps: 80}\n",
     4, "mission.comms.channel.modem_rate", "valid integer"),
    ("seed: 1e30\n", 1, "seed", "1e+30 is too large for a whole number"),
    ("source:\n  kind: light\n  position_m: [0, 0]\n", 3, "source.position_m[2]",
     "too few items"),
    ("team:\n  size: 2\n  start:\n    kind: explicit\n    positions_m: [[0, 0, 0]]\n", 5,
     "team.start.positions_m", "1 positions but team.size is 2"),
    ("model: submarine\n", 1, "model", "'pointmass'"),
    ("team: {start: {kind: corner, center_m: [25, 25, 6]}}\npool: {confine_pointmass: true}\n",
     2, "pool.confine_pointmass", "outside the pool"),
    ("errors:\n  position_axes: z\n", 2, "errors.position_axes", "'xy'"),
    ("stop:\n  radius_m: -5\n", 2, "stop.radius_m", "greater than 0"),
    ("name: [unclosed\n", 2, "<root>", "YAML syntax error"),
    ("- a list\n- not a mapping\n", 1, "<root>", "mapping"),
    ("name: 1e3\n", 1, "name", "got the float 1000.0: quote it to keep it as text"),
]


@pytest.mark.parametrize("text,line,path,fragment", MALFORMED)
def test_malformed_scenarios_report_file_line_field(tmp_path, text, line, path, fragment):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load(f)
    message = str(info.value)
    where = f"{f}:{line}: " if line is not None else f"{f}"
    assert message.startswith(where), message
    assert f" {path}: " in message, message
    assert fragment in message, message


def test_every_problem_is_reported_at_once(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("team:\n  size: 0\nsearch:\n  max_step_m: -1\nerrors:\n  nope: 1\n")
    with pytest.raises(ScenarioError) as info:
        load(f)
    lines = str(info.value).splitlines()
    assert len(lines) == 3
    assert [int(x.split(":")[1]) for x in lines] == [2, 4, 6]


def test_validate_command_exits_2_and_names_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("team:\n  size: -1\n")
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    assert cli.main(["validate", str(good), str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2: team.size:" in err


def test_run_with_a_bad_scenario_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("search:\n  max_step_m: 0\n")
    out = tmp_path / "out"
    assert cli.main(["run", str(bad), "--out", str(out)]) == 2
    assert not out.exists()
    assert "search.max_step_m" in capsys.readouterr().err


def test_defaults_are_the_thesis_set_up():
    s = Scenario()
    assert s.team.size == 10 and s.dims == 3
    assert s.search.max_step_m == 1.0 and s.search.repair_tol == 0.01
    assert s.search.hessian_repair == "flip"
    assert s.stop.radius_m == 5.0
    assert s.source.position_m == (0.0, 0.0, -6.0)
    assert s.mission.cycle.cycle_s == 7.0 and s.mission.cycle.n_samples == 25


def test_scenarios_are_frozen_and_hash_by_value():
    a, b = loads(GOOD), loads(GOOD)
    assert a.digest() == b.digest()
    assert loads(GOOD.replace("size: 10", "size: 11")).digest() != a.digest()
    with pytest.raises(ValidationError):
        a.seed = 3


def test_overrides_apply_dotted_paths_and_fail_clearly():
    data = with_overrides({"team": {"size": 10}}, {"team.size": 12, "search.max_step_m": 0.5})
    assert data == {"team": {"size": 12}, "search": {"max_step_m": 0.5}}
    with pytest.raises(ScenarioError, match="not a section"):
        with_overrides({"team": {"size": 10}}, {"team.size.x": 1})


def test_schema_command_prints_a_json_schema(capsys):
    assert cli.main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "Scenario"
    assert "team" in schema["properties"] and "mission" in schema["properties"]


def test_bundled_thesis_scenarios_validate():
    for name in ("corner", "surround"):
        s = load(f"scenarios/thesis/{name}.yaml")
        assert s.team.start.kind == name


def test_error_line_of_a_nested_flow_mapping(tmp_path):
    f = tmp_path / "flow.yaml"
    f.write_text(textwrap.dedent("""\
        name: x
        errors: {sensor_noise_pct: 1, heading_deg: -2}
        """))
    with pytest.raises(ScenarioError, match=r"flow.yaml:2: errors.heading_deg:"):
        load(f)


@pytest.mark.parametrize("text,line,path,fragment", [
    ("model: mission\npool: {seabed_clearance_m: 3}\nteam:\n  size: 1\n  start:\n"
     "    kind: explicit\n    positions_m: [[0, 0, -6]]\n", 7, "team.start.positions_m[0]",
     "(0.0, 0.0, -6.0) is outside the water along z"),
    ("model: mission\nteam:\n  start:\n    kind: random\n    low_m: [-24, -24, -9]\n"
     "    high_m: [-14, -14, -2]\n", 5, "team.start.low_m", "reaches outside the water along z"),
    ("model: mission\nteam:\n  start: {kind: corner, center_m: [30, 25, -6]}\n", 3,
     "team.start.center_m", "centre (30.0, 25.0, -6.0) is outside the water along x"),
    ("model: mission\nteam:\n  start: {kind: surround, radius_m: 30}\n", 3,
     "team.start.radius_m", "reaches -30..30 m along x, outside the water"),
    ("model: mission\nsource: {kind: light, position_m: [0, 0, -9]}\n", 2,
     "source.position_m", "(0.0, 0.0, -9.0) is outside the pool along z"),
])
def test_a_mission_start_or_source_outside_the_water_is_rejected(tmp_path, text, line, path,
                                                                   fragment):
    """The mission model keeps its vehicles in the water: a start the file gives outside
    it (or below the seabed clearance) would be moved silently, and a source outside the
    pool could never be found; both are errors at the field, before anything runs."""
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        load(f)
    problem = next(p for p in exc.value.problems if p.path == path)
    assert problem.line == line and fragment in problem.message


def test_the_thesis_corner_ball_may_cross_the_walls_for_the_mission():
    s = loads("model: mission\n")                  # centre (25, 25, -6): the pool's corner
    assert s.team.start.kind == "corner" and s.team.start.center_m[0] == s.pool.high_m[0]
