"""Joining the team on received readings (``mission.exhaustive.join_received``)."""

import numpy as np
import pytest

from missionsim import scenario as sc
from missionsim.log import Recorder
from missionsim.mission import simulate_mission


def _two(join: bool, max_time_s: float = 120.0) -> tuple[dict, object]:
    """Vehicle 0 starts 2 m from the light and detects it at once; vehicle 1 starts at
    the far corner on lanes (y = -10 and 10 m) that never pass within the light's 8 m
    range, and hears vehicle 0 on the ideal channel."""
    doc = {"model": "mission", "seed": 3,
           "team": {"size": 2, "start": {"kind": "explicit", "positions_m": [
               [18.0, 20.0, -4.0], [-20.0, -20.0, -4.0]]}},
           "source": {"kind": "light", "position_m": [20.0, 20.0, -4.0],
                      "threshold": 1.0 / 64.0},
           "errors": {"position_m": 0.0, "heading_deg": 0.0, "sensor_noise_pct": 1.0},
           "stop": {"max_time_s": max_time_s},
           "mission": {"exhaustive": {"spacing_m": 10.0, "speed_mps": 1.0, "lane_axis": "x",
                                      "join_received": join},
                       "comms": {"protocol": {"kind": "ideal"}},
                       "log_samples": False, "log_buffers": False}}
    s = sc.validate(doc)
    rec = Recorder(0)
    return simulate_mission(s, 0, rec), rec.frame()


def test_a_vehicle_holding_only_received_readings_heads_for_the_best_of_them():
    _, off = _two(False)
    assert "join" not in set(off.event)  # off: the lanes (the thesis)
    _, on = _two(True)
    joins = on[on.event == "join"]
    assert set(joins.vehicle) == {1}  # vehicle 0 holds its own readings: its lanes
    first = joins.iloc[0]
    assert first.z == pytest.approx(-4.0)  # at its own depth
    assert np.hypot(first.x - 20.0, first.y - 20.0) < 8.0  # a reading within range
    # its next legs head there: the fixes close in on the reading's place (7 m a cycle),
    # and it reaches the light's range, which its lanes never do
    fix = on[(on.event == "fix") & (on.vehicle == 1) & (on.t > first.t)]
    d = np.hypot(fix.x - first.x, fix.y - first.y).to_numpy()
    assert d[3] < d[0] - 20.0
    nearest = {name: np.hypot(f.true_x - 20.0, f.true_y - 20.0)[
        (f.event == "fix") & (f.vehicle == 1)].min() for name, f in (("off", off), ("on", on))}
    assert nearest["off"] > 8.0 and nearest["on"] < 3.0


def test_join_off_leaves_the_scenario_digest_unchanged():
    """Off (the default) is left out of the dump, so no bundled scenario's digest moves."""
    base = sc.load("scenarios/protocols/pool_ideal.yaml")
    assert "join_received" not in base.model_dump()["mission"]["exhaustive"]
    on = sc.load("scenarios/protocols/pool_ideal.yaml",
                 {"mission.exhaustive.join_received": True})
    assert on.digest() != base.digest() and on.mission.exhaustive.join_received


@pytest.mark.slow
def test_a_teammate_out_of_range_of_the_team_joins_it():
    """Mission fuzz seed 3, case 272 (``drop/ocean_drop_far``, 11 AUVs, event-triggered
    at 80 bps, 28 % loss): ten vehicles gathered within 20-26 m of the beacon by about
    8,000 s, while vehicle 0 kept its lanes 4.5-7.7 km away, out of acoustic range; it
    heard three packets at 5,244-6,402 s (too few rows for a well-posed fit) and switched
    only at 14,054 s. Joining the best received reading, it reaches the team and the run
    converges (10,960 s)."""
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "benchmarks"))
    import mission_fuzz

    from missionsim.batch import fuzz

    case = fuzz.draw(3, 272)
    out = {}
    for join in (False, True):
        s = mission_fuzz.scenario_of(case, {"mission.exhaustive.join_received": join})
        rec = Recorder(0)
        out[join] = (simulate_mission(s, 0, rec), rec.frame())
    before, events = out[False]
    assert not before["converged"] and "join" not in set(events.event)
    after, events = out[True]
    assert after["converged"] and after["t_converged_s"] <= 12000.0
    assert 0 in set(events[events.event == "join"].vehicle)
