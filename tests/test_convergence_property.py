"""Property: wherever a small team is dropped in a small pool, and whatever the seed, it
finds the light (the bundled scenarios' improved rules selected)."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.mission.recovery import IMPROVED_RULES

POOL = {"low_m": [-10.0, -10.0, -6.0], "high_m": [10.0, 10.0, 0.0]}
#: the bundled scenarios' improved rules (re-acquisition, wall rule, subspace fit)
RULES = {k.rsplit(".", 1)[1]: v for k, v in IMPROVED_RULES.items()}
T_MAX_S = 1200.0


def small_pool(seed: int, corner: tuple[float, float], protocol: str,
               exact: bool = False) -> dict:
    """4 AUVs dropped into a 4 x 4 m zone with its south-west corner at ``corner``;
    ``exact``: exact navigation (no position or heading error), the case in which every
    vehicle's readings lie on straight lanes at its own depth (a degenerate geometry for
    the fit)."""
    x, y = corner
    return {
        "model": "mission", "seed": seed, "pool": POOL,
        "team": {"size": 4, "start": {"kind": "random", "low_m": [x, y, -5.0],
                                      "high_m": [x + 4.0, y + 4.0, -1.0]}},
        "source": {"kind": "light", "position_m": [2.0, -1.0, -3.0],
                   "threshold": 1.0 / 36.0},  # seen within 6 m
        "errors": {"sensor_noise_pct": 1.0, "position_m": 0.0 if exact else 0.1,
                   "position_axes": "xyz", "heading_deg": 0.0 if exact else 2.0},
        "stop": {"radius_m": 3.0, "max_updates": 1000, "max_time_s": T_MAX_S},
        "mission": {"recovery": RULES, "log_samples": False,
                    "log_buffers": False,
                    "exhaustive": {"spacing_m": 2.0, "speed_mps": 1.0},
                    "comms": {"protocol": {"kind": protocol}}},
    }


drops = st.tuples(st.floats(-10.0, 6.0), st.floats(-10.0, 6.0))


def converges(seed, corner, protocol, run, exact=False):
    sc = scenarios.validate(small_pool(seed, corner, protocol, exact))
    summary = simulate_mission(sc, run, Recorder(run))
    assert summary["converged"], (seed, corner, protocol, run, exact, summary["reason"])
    assert summary["t_converged_s"] <= T_MAX_S


@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31), corner=drops, run=st.integers(0, 50),
       exact=st.booleans())
def test_a_small_team_dropped_anywhere_finds_the_light(seed, corner, run, exact):
    converges(seed, corner, "round_robin", run, exact)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31), corner=drops, run=st.integers(0, 1000),
       protocol=st.sampled_from(["round_robin", "tdma", "aloha", "event_triggered", "ideal"]),
       exact=st.booleans())
def test_a_small_team_dropped_anywhere_finds_the_light_slow(seed, corner, run, protocol, exact):
    converges(seed, corner, protocol, run, exact)
