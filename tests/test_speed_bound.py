"""The vehicle's top speed on the planners that cannot constrain it (shooting, GA)."""

import numpy as np
import pytest

from missionsim.planning import speed
from missionsim.planning.genetic import GeneticPlanner
from missionsim.planning.shooting import ShootingPlanner
from missionsim.vehicle.params import RANGER

TURN = np.array([np.pi / 2, np.pi / 2, 0.3, 0.3, -0.3])  # Table XXIV's first row


def test_distance_beyond_top_speed_times_tf_is_unreachable():
    assert speed.unreachable(np.zeros(5), [0, 0, 3, 4, 0], 2.0, 2.5) == ""  # 5 m <= 5 m
    why = speed.unreachable(np.zeros(5), [0, 0, 3, 4, 0], 1.9, 2.5)
    assert why.startswith("unreachable: distance 5 m exceeds max speed 2.5 m/s")
    assert speed.unreachable(np.zeros(5), [0, 0, 50, 0, 0], 1.0, None) == ""


def test_over_speed_names_the_peak():
    assert speed.over_speed(np.array([0.1, 2.5]), 2.5) == ""
    assert "max u3 = 2.600 > 2.5 m/s" in speed.over_speed(np.array([0.1, 2.6]), 2.5)
    assert speed.over_speed(np.array([9.0]), None) == ""


@pytest.mark.parametrize("value", [0.0, -1.0, float("inf"), float("nan"), True, "2"])
def test_bad_top_speed_is_rejected(value):
    with pytest.raises(ValueError, match="u3_max"):
        ShootingPlanner(u3_max=value)
    with pytest.raises(ValueError, match="u3_max"):
        GeneticPlanner(u3_max=value)


def test_planners_default_to_the_vehicle_top_speed():
    assert ShootingPlanner().u3_max == RANGER.max_speed_mps
    assert GeneticPlanner().u3_max == RANGER.max_speed_mps


@pytest.mark.parametrize("make", [lambda **kw: ShootingPlanner(**kw),
                                  lambda **kw: GeneticPlanner(population=4, **kw)])
def test_fifty_metres_in_one_second_is_reported_infeasible_without_search(make):
    m = make().plan(np.zeros(5), [0, 0, 50, 0, 0], 1.0)
    assert not m.converged and m.iterations == 0
    assert m.reason.startswith("unreachable: distance 50 m exceeds max speed 2.5 m/s")
    assert m.info["infeasible"]


def test_shooting_straight_line_at_the_edge_of_the_bound():
    # 2.4 m in 1 s: the optimum is u3 = 2.4 m/s throughout (closed form), within 2.5
    m = ShootingPlanner().plan(np.zeros(5), [0, 0, 2.4, 0, 0], 1.0)
    assert m.converged and m.info["max_u3"] == pytest.approx(2.4, abs=1e-6)


def test_shooting_solution_faster_than_the_bound_is_not_converged():
    # Table XXIV's turn is solved with a peak speed of about 1.04 m/s; under a top speed
    # of 0.9 m/s (the straight distance 0.52 m is reachable in 1 s) the same solution
    # violates the bound and must not count as converged; without a bound it does.
    free = ShootingPlanner(u3_max=None).plan(np.zeros(5), TURN, 1.0)
    assert free.converged and free.info["max_u3"] > 1.0
    slow = ShootingPlanner(u3_max=0.9).plan(np.zeros(5), TURN, 1.0)
    assert not slow.converged
    assert "exceeds the speed bound (max u3 = 1.04" in slow.reason


def test_genetic_solution_faster_than_the_bound_is_not_solved():
    # any best individual "solves" a target_error of 1e6; at a top speed of 1e-3 m/s the
    # unconstrained Hamiltonian flow of a random costate is faster somewhere
    opts = dict(population=4, target_error=1e6, seed=3)
    free = GeneticPlanner(u3_max=None, **opts).plan(np.zeros(5), [0, 0, 1e-4, 0, 0], 1.0)
    assert free.converged
    slow = GeneticPlanner(u3_max=1e-3, **opts).plan(np.zeros(5), [0, 0, 1e-4, 0, 0], 1.0)
    assert slow.info["max_u3"] > 1e-3
    assert not slow.converged and "exceeds the speed bound" in slow.reason
