"""The Hamiltonian system of V.D (eqs. 5.33-5.36) against finite differences and closed forms."""

from functools import partial

import numpy as np
import pytest

from missionsim.planning import costate
from missionsim.vehicle.kinematics import state_derivative


def _points(n=6, seed=3):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.5, 1.5, (n, 5)), rng.uniform(-2, 2, (n, 5)), rng.uniform(-2, 2, (n, 3))


def _grad(fun, x, h=1e-6):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (fun(x + e) - fun(x - e)) / (2 * h)
    return g


@pytest.mark.parametrize("R", [None, np.diag([1.0, 2.0, 0.5])])
def test_costate_equation_is_minus_dH_dq(R):
    for q, p, u in zip(*_points(), strict=True):
        fd = -_grad(partial(costate.hamiltonian, u=u, p=p, R=R), q)
        np.testing.assert_allclose(costate.costate_derivative(q, u, p), fd, atol=1e-8)


def test_state_equation_is_dH_dp():
    for q, p, u in zip(*_points(), strict=True):
        fd = _grad(partial(costate.hamiltonian, q, u), p)
        np.testing.assert_allclose(state_derivative(q, u), fd, atol=1e-8)


@pytest.mark.parametrize("R", [None, np.diag([1.0, 2.0, 0.5])])
def test_stationarity_in_both_sign_conventions(R):
    Rm = costate.weight_matrix(R)
    for q, p, _ in zip(*_points(), strict=True):
        u_star = costate.optimal_control(q, p, np.linalg.inv(Rm))
        g_thesis = _grad(partial(costate.hamiltonian, q, p=p, R=R), u_star)
        lam = costate.thesis_to_minimum(p)
        g_min = _grad(partial(costate.hamiltonian_minimum, q, lam=lam, R=R), u_star)
        np.testing.assert_allclose(g_thesis, 0.0, atol=1e-7)
        np.testing.assert_allclose(g_min, 0.0, atol=1e-7)
        # and the minimum-principle costate equation gives the same flow: dlam = -2 dp
        dlam = -_grad(partial(costate.hamiltonian_minimum, u=u_star, lam=lam, R=R), q)
        expected = -2 * costate.costate_derivative(q, u_star, p)
        np.testing.assert_allclose(dlam, expected, atol=1e-7)


def test_stationarity_point_is_a_maximum_of_H_p():
    q, p, _ = _points(1)
    u_star = costate.optimal_control(q[0], p[0])
    h_star = costate.hamiltonian(q[0], u_star, p[0])
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert costate.hamiltonian(q[0], u_star + rng.normal(0, 0.3, 3), p[0]) < h_star


def test_vectorised_rhs_matches_the_generic_functions_and_the_scalar_path():
    q, p, _ = _points()
    y = np.concatenate([q, p, np.zeros((len(q), 1))], axis=1)
    R = np.diag([1.0, 2.0, 0.5])
    out = costate.hamiltonian_rhs(y, R, np.linalg.inv(R))
    u = costate.optimal_control(q, p, np.linalg.inv(R))
    np.testing.assert_allclose(out[:, :5], state_derivative(q, u))
    np.testing.assert_allclose(out[:, 5:10], costate.costate_derivative(q, u, p))
    np.testing.assert_allclose(out[:, 10], np.einsum("ni,ij,nj->n", u, R, u))
    single = costate._single_rhs(np.diag(R))
    for row_y, row_out in zip(y, out, strict=True):
        np.testing.assert_allclose(single(0.0, row_y), row_out, atol=1e-12)


def test_straight_line_extremal_is_closed_form():
    # p = [0, 0, L/tf, 0, 0] from rest: u = (0, 0, L/tf) constant, cost L^2/tf.
    L, tf = 1.7, 2.0
    ext = costate.integrate(np.zeros(5), [0, 0, L / tf, 0, 0], tf)
    np.testing.assert_allclose(ext.final_states[0], [0, 0, L, 0, 0], atol=1e-9)
    np.testing.assert_allclose(ext.final_costates[0], [0, 0, L / tf, 0, 0], atol=1e-12)
    assert ext.costs[0] == pytest.approx(L**2 / tf, rel=1e-9)


def test_hamiltonian_is_constant_along_an_extremal():
    p0 = np.array([2.0, 1.2, -0.1, 2.1, 0.4])
    t = np.linspace(0, 1, 11)
    ext = costate.integrate(np.zeros(5), p0, 1.0, t_eval=t)
    y = ext.nodes[0]
    q, p = y[:, :5], y[:, 5:10]
    H = costate.hamiltonian(q, costate.optimal_control(q, p), p)
    np.testing.assert_allclose(H, H[0], atol=1e-7)


def test_batch_integration_equals_one_by_one():
    rng = np.random.default_rng(1)
    p0 = rng.uniform(-2, 2, (4, 5))
    batch = costate.integrate(np.zeros(5), p0, 1.0)
    for i in range(4):
        one = costate.integrate(np.zeros(5), p0[i], 1.0)
        np.testing.assert_allclose(batch.final[i], one.final[0], rtol=1e-6, atol=1e-7)


def test_final_residual_fixed_and_free_heading():
    final = np.arange(11.0)
    target = np.array([1.0, 1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(costate.final_residual(final, target), [-1, 0, 1, 2, 3])
    free = costate.final_residual(final, target, free_heading=True)
    np.testing.assert_allclose(free, [5.0, 0, 1, 2, 3])  # p_alpha(tf) replaces alpha


def test_weight_matrix_rejects_bad_R():
    with pytest.raises(ValueError):
        costate.weight_matrix(np.ones(2))
    with pytest.raises(np.linalg.LinAlgError):
        costate.weight_matrix(-np.eye(3))
