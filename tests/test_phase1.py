"""Phase 1: the least final-constraint violation under the control bounds."""

import numpy as np
import pytest

from missionsim.planning import phase1
from missionsim.planning.discretise import Discretisation
from missionsim.planning.dpip import DPIPPlanner

LO = np.array([-np.inf, -np.inf, 0.01])
HI = np.array([np.inf, np.inf, 2.5])


def test_residual_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    disc = Discretisation(8, 1.5)
    start = np.array([0.3, -0.2, 1.0, 2.0, 3.0])
    goal = np.array([0.1, 1.5, 2.5, 2.5])
    U = rng.normal(size=(7, 3))
    psi, J = phase1._residual_jacobian(disc, start, goal, U)
    assert np.allclose(psi, disc.rollout(start, U)[-1, 1:] - goal)
    eps = 1e-6
    for k in range(U.size):
        dU = np.zeros(U.size)
        dU[k] = eps
        up = phase1._residual_jacobian(disc, start, goal, U + dU.reshape(U.shape))[0]
        down = phase1._residual_jacobian(disc, start, goal, U - dU.reshape(U.shape))[0]
        np.testing.assert_allclose(J[:, k], (up - down) / (2 * eps), atol=1e-7)


def test_a_reachable_target_is_reached_from_a_distant_start():
    rng = np.random.default_rng(1)
    disc = Discretisation(12, 1.0)
    U = np.column_stack([rng.normal(size=11), rng.normal(size=11), rng.uniform(0.1, 2, 11)])
    target = disc.rollout(np.zeros(5), U)[-1]
    out = phase1.min_violation(disc, np.zeros(5), target, [np.tile([0, 0, 1.0], (11, 1))],
                               LO, HI)
    assert out["violation"] <= phase1.FEASIBLE
    assert np.all(out["controls"][:, 2] >= 0.01) and np.all(out["controls"][:, 2] <= 2.5)


def test_target_beyond_reach_but_inside_the_support_bound_is_locally_infeasible():
    # 2.3 m behind in 1 s at N = 10: the support bound allows 2.315 m, no CasADi + IPOPT
    # start solves it (tests/test_reach.py's grid), and phase 1 stays 5 cm short in x
    m = DPIPPlanner(nodes=10).plan(np.zeros(5), [0, 0, -2.3, 0, 0], 1.0)
    assert not m.converged and m.info["locally_infeasible"]
    assert m.reason.startswith("locally infeasible (not proved)")
    assert "(in x;" in m.reason and m.info["phase1_violation"] == pytest.approx(0.05, abs=0.01)
    assert m.iterations <= 50


def test_a_feasible_point_from_phase_1_gets_one_more_sqp_run():
    # one SQP iteration is too few for any start: phase 1 finds a feasible point, and the
    # SQP from it (within the same limit) is reported with its own reason
    m = DPIPPlanner(max_iterations=1).plan(np.zeros(5), [0, 0, 0.7, 0.7, 0.3], 1.0)
    assert not m.converged and m.iterations <= 1
    assert m.info["phase1_violation"] <= phase1.FEASIBLE
    assert "nor the SQP from the feasible point phase 1 found" in m.reason
    assert "locally_infeasible" not in m.info


def test_second_order_model_is_the_hessian_of_the_violation():
    """H_psi + J'J of the phase-1 model against finite differences of the exact
    gradient of 1/2 |psi|^2 in the node-angle variables v (dU = controls(v))."""
    from missionsim.planning import banded

    rng = np.random.default_rng(3)
    disc = Discretisation(7, 1.2)
    M = disc.intervals
    start = np.array([0.4, 0.1, 0.0, 0.0, 0.0])
    goal = np.array([0.2, -1.0, 0.5, 0.3])
    U = np.column_stack([rng.normal(size=M), rng.normal(size=M), rng.uniform(0.2, 2, M)])
    psi, _ = phase1._residual_jacobian(disc, start, goal, U)
    layout, ab, J = phase1._second_order_model(disc, start, U, psi)
    n = 3 * M
    C = np.array([layout.controls(e).ravel() for e in np.eye(n)]).T     # dU = C v

    def grad_v(v):
        p, Jm = phase1._residual_jacobian(disc, start, goal, U + (C @ v).reshape(M, 3))
        return C.T @ (Jm.T @ p)

    np.testing.assert_allclose(grad_v(np.zeros(n)), J.T @ psi, atol=1e-10)
    eps = 1e-6
    fd = np.array([(grad_v(eps * e) - grad_v(-eps * e)) / (2 * eps) for e in np.eye(n)])
    H = np.zeros((n, n))
    for off in range(banded.BAND + 1):
        H[np.arange(n - off), np.arange(off, n)] = ab[banded.BAND - off, off:]
        H[np.arange(off, n), np.arange(n - off)] = ab[banded.BAND - off, off:]
    np.testing.assert_allclose(H + J.T @ J, 0.5 * (fd + fd.T), atol=2e-6 * np.abs(fd).max())


@pytest.mark.parametrize("nodes,behind,violation", [(10, 2.3, 0.0515), (25, 2.42, 0.0140)])
def test_phase_1_ends_at_a_stationary_point_at_the_edge_of_reach(nodes, behind, violation):
    """The exact-Hessian descent ends at a stationary point of the violation (measure <=
    1e-6) where the Gauss-Newton one stalled at 3e-5 (N 10) and 4e-3 (N 25) after its 60
    iterations, 18 % above the least violation at N 25 (0.0185 against 0.0140)."""
    p = DPIPPlanner(nodes=nodes)
    disc = p._discretisation(1.0)
    lo, hi = p._bounds()
    target = np.array([0, 0, -behind, 0, 0.0])
    tiers = p._first_guesses(np.zeros(5), target, disc.intervals, 1.0, lo, hi)
    starts = [np.clip(g, lo + 1e-9, hi - 1e-9) for tier, _ in tiers for _, g, _ in tier]
    out = phase1.min_violation(disc, np.zeros(5), target, starts, lo, hi)
    assert out["measure"] <= phase1.STATIONARY
    assert out["violation"] == pytest.approx(violation, rel=0.02)
