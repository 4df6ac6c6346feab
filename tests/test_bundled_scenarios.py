"""Every bundled scenario validates, and every mission among them runs.

The missions are smoke-run with ``stop.max_time_s`` capped so the file stays fast; the
thesis pool (Figs. 12-14) is run to its end because its story *is* the convergence.
"""

import re
from pathlib import Path

import numpy as np
import pytest

from missionsim import scenario as sc
from missionsim.batch.runner import run_one
from missionsim.mission.recovery import IMPROVED_RULES

ROOT = Path(__file__).resolve().parents[1] / "scenarios"
ALL = sorted(ROOT.glob("**/*.yaml"))
MISSIONS = [p for p in ALL if sc.load(p).model == "mission"]
SUMMARY_KEYS = {"converged", "reason", "t_first_detection_s", "t_all_cooperative_s",
                "t_converged_s", "bytes_on_air", "broadcasts", "collisions",
                "info_age_mean_s", "team_size", "run", "seed", "wall_time_s"}
PROTOCOLS = ("round_robin", "tdma", "aloha", "event_triggered", "ideal")


def _id(path: Path) -> str:
    return str(path.relative_to(ROOT))


def test_the_bundle_holds_the_required_scenarios():
    names = {_id(p) for p in ALL}
    assert "thesis/pool_light_round_robin.yaml" in names
    assert "ocean/pinger_search.yaml" in names
    for kind in PROTOCOLS[1:]:
        assert f"protocols/pool_{kind}.yaml" in names


@pytest.mark.parametrize("path", ALL, ids=_id)
def test_bundled_scenario_validates(path):
    scenario = sc.load(path)
    assert scenario.name != "unnamed" and scenario.description


def test_protocol_scenarios_differ_from_the_thesis_pool_only_in_the_protocol():
    """... and in the re-acquisition rules, which the thesis pool leaves off."""
    for kind in PROTOCOLS[1:]:
        base = sc.load(ROOT / "thesis/pool_light_round_robin.yaml",
                       IMPROVED_RULES).model_dump()
        assert base["mission"]["comms"]["protocol"]["kind"] == "round_robin"
        other = sc.load(ROOT / f"protocols/pool_{kind}.yaml").model_dump()
        assert other["mission"]["comms"]["protocol"]["kind"] == kind
        for d in (base, other):
            d["mission"]["comms"].pop("protocol")
            d.pop("name"), d.pop("description")
        assert other == base


@pytest.mark.parametrize("path", [p for p in MISSIONS if "thesis/pool" not in str(p)],
                         ids=_id)
def test_bundled_mission_smoke_runs(path):
    scenario = sc.load(path)
    cycle_s = scenario.mission.cycle.cycle_s
    cap = 15 * cycle_s
    row, events = run_one(sc.load(path, {"stop.max_time_s": cap}), 0, events=True)
    assert SUMMARY_KEYS <= set(row) and row["team_size"] == scenario.team.size
    if row["converged"]:                          # a short mission may finish inside the cap
        assert row["t_converged_s"] <= cap and row["t_end_s"] == row["t_converged_s"]
    else:
        assert row["t_end_s"] == pytest.approx(cap)
        assert "time limit" in row["reason"]
    cycles = int(round(row["t_end_s"] / cycle_s))
    fixes = events[events.event == "fix"]
    assert len(fixes) == scenario.team.size * cycles   # one fix per vehicle per cycle
    np.testing.assert_allclose(np.diff(np.sort(fixes[fixes.vehicle == 0].t)), cycle_s)
    if scenario.source.kind == "pinger" and np.isnan(row["t_first_detection_s"]):
        assert "never detected" in row["reason"]  # dropped kilometres away: out of range
    elif scenario.source.kind == "pinger":        # dropped within range of the beacon
        assert row["t_first_detection_s"] < cap
    else:                                         # the pool: near lanes detect at once
        assert row["t_first_detection_s"] < cap
        # once the first vehicle to detect has had its turn (a whole round of a turn-based
        # protocol, else the next cycle), its readings are on the air and heard
        turn_based = scenario.mission.comms.protocol.kind in ("round_robin", "tdma")
        wait_s = (scenario.team.size if turn_based else 1) * cycle_s + cycle_s
        if row["t_first_detection_s"] + wait_s > cap:   # run on until that turn has come
            row, events = run_one(sc.load(path, {
                "stop.max_time_s": row["t_first_detection_s"] + wait_s}), 0, events=True)
        assert row["broadcasts"] > 0 and (events.event == "reception").any()


def test_thesis_pool_tells_the_story_of_figs_12_to_14():
    """Exhaustive search; a few vehicles detect first; the rest switch on what they hear;
    everyone converges within 5 m."""
    row, events = run_one(sc.load(ROOT / "thesis/pool_light_round_robin.yaml"), 0,
                          events=True)
    assert row["converged"] and row["cooperative_vehicles"] == 10
    t1, t_coop, t_conv = (row[k] for k in ("t_first_detection_s", "t_all_cooperative_s",
                                           "t_converged_s"))
    assert 0 < t1 < t_coop < t_conv
    positive = events[(events.event == "sample") & (events.detected == True)]  # noqa: E712
    first_movers = positive[positive.t < t1 + 14.0].vehicle.unique()
    assert 0 < len(first_movers) < 10                     # Fig. 13: only some detect
    switches = events[events.event == "phase_switch"].set_index("vehicle").t
    own = positive.groupby("vehicle").t.min()
    late = [v for v in switches.index if v not in own.index or own[v] > switches[v]]
    assert late, "some vehicle should switch on received readings alone (Fig. 14)"
    assert events[events.event == "reception"].vehicle.nunique() == 10


DOCUMENTED_RUN = re.compile(r"#\s*Run 0 \(`missionsim run (?P<file>\S+) --run 0[^`]*`\): "
                            r"converged\s*\n#\s*at (?P<t>[\d,]+) s simulated \((?P<n>\d+) "
                            r"team updates\)")


@pytest.mark.slow
@pytest.mark.parametrize("path", [p for p in ALL if DOCUMENTED_RUN.search(p.read_text())],
                         ids=_id)
def test_a_documented_run_in_a_header_is_what_the_file_gives(path):
    match = DOCUMENTED_RUN.search(path.read_text())
    row, _ = run_one(sc.load(path), 0)
    assert row["converged"]
    assert row["t_converged_s"] == float(match["t"].replace(",", ""))
    assert row["updates"] == int(match["n"])
