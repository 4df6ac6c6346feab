"""The default turn-then-straight planner."""

import numpy as np
import pytest

from missionsim.planning import Planner, get_planner
from missionsim.planning.straight import StraightPlanner
from missionsim.vehicle.kinematics import state_derivative


@pytest.mark.parametrize("target", [[0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, -1, 0, 0],
                                    [0, 0, 0, 0, 1], [0, 0.2, 0.5, -0.5, 0.3], [0, 0, 0, 0, 0]])
def test_reaches_the_target_consistently_with_the_kinematics(target):
    planner = StraightPlanner(speed_m_s=0.5)
    assert isinstance(planner, Planner)
    start = np.array([0.3, 0.0, 1.0, 2.0, -1.0])
    goal = start + np.array(target, float)
    m = planner.plan(start, goal, 1.0)
    assert m.converged and m.constraint_error < 1e-12
    assert len(m.times) == len(m.states) == len(m.controls) + 1
    # piecewise-constant controls: integrating eq. 5.23 interval by interval gives the states
    for k, u in enumerate(m.controls):
        q, dt = m.states[k].copy(), (m.times[k + 1] - m.times[k]) / 200
        for _ in range(200):
            q = q + dt * state_derivative(q, u)
        np.testing.assert_allclose(q, m.states[k + 1], atol=1e-9)


def test_duration_is_turn_plus_distance_over_speed():
    m = StraightPlanner(speed_m_s=2.0, turn_rate_rad_s=0.5).plan(
        np.zeros(5), np.array([0, 0, 0, 3.0, 0]), 1.0)
    assert m.duration_s == pytest.approx(np.pi / 2 / 0.5 + 3.0 / 2.0)
    assert np.all(m.controls[:, 2] >= 0)


def test_registry_builds_it_and_reports_missing_planners():
    assert get_planner("straight", speed_m_s=1.5).speed_m_s == 1.5
    with pytest.raises(KeyError):
        get_planner("warp")


def test_bad_parameters_and_inputs():
    with pytest.raises(ValueError):
        StraightPlanner(speed_m_s=0.0)
    with pytest.raises(ValueError):
        StraightPlanner().plan(np.array([0, 0, np.nan, 0, 0]), np.zeros(5))


@pytest.mark.parametrize("nodes", [2, 3, 7])
def test_nodes_split_each_phase_evenly_and_cost_is_the_control_energy(nodes):
    start = np.array([0.3, 0.1, 1.0, 2.0, -1.0])
    m = StraightPlanner(nodes_per_phase=nodes).plan(start, start + [0, -0.1, 2.0, -1.0, 0.5])
    assert len(m.times) == 1 + 3 * (nodes - 1)  # turn, swim, pitch back to level
    phases = [m.info["turn_s"], m.info["swim_s"], m.info["pitch_s"]]
    for k, duration in enumerate(phases):
        seg = m.times[k * (nodes - 1): (k + 1) * (nodes - 1) + 1]
        np.testing.assert_allclose(np.diff(seg), duration / (nodes - 1), rtol=1e-12)
    dt = np.diff(m.times)
    assert m.cost == pytest.approx(float(np.sum(dt * np.sum(m.controls**2, axis=1))), rel=1e-12)
    assert m.states[-1, 1] == pytest.approx(0.0, abs=1e-15)


def test_already_at_the_target_is_a_zero_length_manoeuvre():
    start = np.array([0.3, 0.0, 1.0, 2.0, -1.0])
    m = StraightPlanner().plan(start, start.copy())
    assert m.duration_s == 0.0 and m.cost == 0.0
    np.testing.assert_array_equal(m.states, [start, start])
    np.testing.assert_array_equal(m.controls, np.zeros((1, 3)))
