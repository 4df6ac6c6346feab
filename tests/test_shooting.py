"""Costate shooting (V.D): closed-form straight lines, Table XXIV, seeds, budgets, bad input."""

import numpy as np
import pytest

from missionsim.planning.base import Manoeuvre
from missionsim.planning.shooting import (
    ShootingPlanner,
    difference_guess,
    random_guess,
    sign_guess,
)

TURN = np.array([np.pi / 2, np.pi / 2, 0.3, 0.3, -0.3])  # first row of Table XXIV
THESIS_TURN_COSTATES = np.array([2.0, 1.2, -0.1, 2.1, 0.4])


def test_guess_rules():
    start = np.array([0.1, 0, 1, 2, 3])
    target = np.array([0.1, 0.5, 0, 2, 4])
    np.testing.assert_allclose(difference_guess(start, target), [0, 0.5, -1, 0, 1])
    np.testing.assert_allclose(sign_guess(start, target), [0, 1, -1, 0, 1])
    g = random_guess(np.random.default_rng(0), 0.0, 1.0)
    assert g.shape == (5,) and np.all((g >= 0) & (g < 1))


@pytest.mark.parametrize("guess", ["difference", "sign"])
@pytest.mark.parametrize("length_m, tf", [(1.0, 1.0), (0.6, 2.0)])
def test_straight_line_reaches_the_closed_form_optimum(guess, length_m, tf):
    # Forward move of L in tf from rest: optimal u = (0, 0, L/tf), cost L^2/tf (Cauchy-Schwarz).
    m = ShootingPlanner(guess=guess, seed=4).plan(np.zeros(5), [0, 0, length_m, 0, 0], tf)
    assert isinstance(m, Manoeuvre) and m.converged, m.reason
    np.testing.assert_allclose(m.info["costates_initial"], [0, 0, length_m / tf, 0, 0], atol=1e-6)
    np.testing.assert_allclose(m.controls[:, 2], length_m / tf, atol=1e-6)
    np.testing.assert_allclose(m.controls[:, :2], 0.0, atol=1e-6)
    assert m.cost == pytest.approx(length_m**2 / tf, rel=1e-6)
    assert not m.info["backward"]
    np.testing.assert_allclose(m.final_state, [0, 0, length_m, 0, 0], atol=1e-6)


def test_random_guesses_that_converge_find_an_extremal_reaching_the_target():
    # Random first guesses may fail or land on another extremal (V.D); whatever converges
    # must hit the target, and none may cost less than the closed-form optimum L^2/tf.
    converged = 0
    for seed in range(4):
        m = ShootingPlanner(guess="random", seed=seed, max_evaluations=150).plan(
            np.zeros(5), [0, 0, 0.6, 0, 0], 2.0)
        if m.converged:
            converged += 1
            np.testing.assert_allclose(m.final_state, [0, 0, 0.6, 0, 0], atol=1e-6)
            assert m.cost >= 0.6**2 / 2.0 - 1e-9
    assert converged >= 1


def test_difference_rule_is_exact_for_a_unit_straight_line():
    m = ShootingPlanner(guess="difference").plan(np.zeros(5), [0, 0, 1, 0, 0], 1.0)
    np.testing.assert_allclose(m.info["first_guess"], m.info["costates_initial"], atol=1e-9)
    assert m.info["history"][0] < 1e-9  # the first evaluation already meets the target


def test_table_xxiv_first_row_and_backward_motion():
    m = ShootingPlanner(guess="difference").plan(np.zeros(5), TURN, 1.0)
    assert m.converged, m.reason
    np.testing.assert_allclose(m.info["costates_initial"], THESIS_TURN_COSTATES, atol=0.2)
    np.testing.assert_allclose(m.final_state, TURN, atol=1e-6)
    assert m.info["backward"] and m.info["min_u3"] < 0
    assert "backward" in m.reason


def test_random_guesses_are_reproducible_from_a_seed():
    opts = dict(guess="random", max_evaluations=40)
    target = [0, 0.2, 0.6, 0.3, 0]
    a = ShootingPlanner(seed=11, **opts).plan(np.zeros(5), target, 1.0)
    b = ShootingPlanner(seed=11, **opts).plan(np.zeros(5), target, 1.0)
    c = ShootingPlanner(seed=12, **opts).plan(np.zeros(5), target, 1.0)
    assert a.info["first_guess"] == b.info["first_guess"]
    assert a.iterations == b.iterations and a.info["history"] == b.info["history"]
    np.testing.assert_array_equal(a.states, b.states)
    assert a.info["first_guess"] != c.info["first_guess"]


def test_evaluation_budget_is_respected():
    m = ShootingPlanner(guess=[0, 0, 0, 0, 0.0], max_evaluations=4).plan(np.zeros(5), TURN, 1.0)
    assert m.iterations <= 4 and len(m.info["history"]) <= 4
    assert not m.converged and "not converged" in m.reason


def test_free_heading_uses_transversality():
    target = np.array([0.0, 0.0, 0.7, 0.7, 0.0])
    m = ShootingPlanner(free_heading=True, guess=[1.0, 0, 1, 1, 0]).plan(np.zeros(5), target, 1.0)
    assert m.converged, m.reason
    assert abs(m.info["costates_final"][0]) < 1e-6
    np.testing.assert_allclose(m.final_state[1:], target[1:], atol=1e-6)
    fixed = ShootingPlanner(guess=[1.0, 0, 1, 1, 0]).plan(
        np.zeros(5), [m.final_state[0] + 0.3, 0, 0.7, 0.7, 0], 1.0)
    assert fixed.converged and fixed.cost > m.cost  # freeing the heading cannot cost more


@pytest.mark.parametrize("bad", [dict(target=[np.nan, 0, 1, 0, 0]), dict(tf=0.0),
                                 dict(tf=np.inf), dict(target=[0, 0, 1])])
def test_bad_inputs_raise_clear_errors(bad):
    args = dict(start=np.zeros(5), target=[0, 0, 1, 0, 0], tf=1.0) | bad
    with pytest.raises(ValueError):
        ShootingPlanner().plan(**args)


def test_bad_options_raise():
    with pytest.raises(ValueError):
        ShootingPlanner(guess="psychic")
    with pytest.raises(ValueError):
        ShootingPlanner(method="newton")


def test_max_iterations_is_an_alias_of_the_evaluation_budget():
    m = ShootingPlanner(guess=[0, 0, 0, 0, 0.0], max_iterations=3).plan(np.zeros(5), TURN, 1.0)
    assert m.iterations <= 3 and not m.converged
