"""The compiled lane kernels of plan_many's QPs against dense references: the band LU's
pivoting and singular cases, the Schur complement's, and the whole active-set solve of
a lane against an independent solve of the bounded QP (scipy's SLSQP)."""

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import minimize

from missionsim.planning import band_stack, banded, lane_qp


def _dense(ab):
    return banded._window(ab, 0, ab.shape[1])


def _band_of(H):
    """Upper band storage of a dense symmetric matrix of bandwidth <= BAND."""
    n = H.shape[0]
    ab = np.zeros((banded.BAND + 1, n))
    for j in range(n):
        for i in range(max(0, j - banded.BAND), j + 1):
            ab[banded.BAND + i - j, j] = H[i, j]
    return ab


def test_the_lu_pivots_past_a_zero_leading_entry():
    """H with zeros on its diagonal (nonsingular, indefinite): the LU must swap rows to
    go on; its solve is the dense one's."""
    rng = np.random.default_rng(1)
    n = 12
    H = np.zeros((n, n))
    for i in range(n - 1):          # a symmetric tridiagonal with a zero diagonal
        H[i, i + 1] = H[i + 1, i] = 1.0 + rng.random()
    H[3, 5] = H[5, 3] = 0.7
    ab = _band_of(H)
    J = rng.normal(size=(4, n))
    g, psi = rng.normal(size=n), rng.normal(size=4)
    kind, chol, lu, piv, YJ, S, S_inv, pd, singular = band_stack._factor_lane(ab, J, True)
    assert not pd and kind == 1 and not singular
    assert piv.tolist() != list(range(n))          # rows were interchanged
    v, nu = band_stack._solve_lane(kind, chol, lu, piv, J, YJ, S_inv, g, psi)
    kkt = np.block([[H, J.T], [J, np.zeros((4, 4))]])
    x = np.linalg.solve(kkt, -np.concatenate([g, psi]))
    assert np.allclose(v, x[:n], rtol=1e-9, atol=1e-10)
    assert np.allclose(nu, x[n:], rtol=1e-9, atol=1e-10)


def test_singular_hessians_and_schur_complements_are_flagged():
    """An exactly singular H (a zero row and column) and a singular Schur complement
    (two equal constraint rows) are flagged singular and the inertia verdict is wrong;
    a regular problem is neither."""
    rng = np.random.default_rng(2)
    M = 5
    n = 3 * M
    layout = banded.Layout(M, 0.2)
    E = rng.normal(size=(3, M, 6, 6))
    E = E @ np.swapaxes(E, -1, -2) + 0.1 * np.eye(6)
    E[:, :, 2, 3:] = E[:, :, 3:, 2] = 0.0
    E += (0.1 + np.maximum(0.0, -np.linalg.eigvalsh(E)[..., :1]))[..., None] * np.eye(6)
    ab = np.array([layout.hessian_band(e) for e in E])
    ab[0, banded.BAND] -= 30.0           # indefinite ...
    ab[0] = band_stack.fix_variables(ab[0], np.arange(n) == 4)
    ab[0, banded.BAND, 4] = 0.0          # ... and singular: row/column 4 zero
    J = rng.normal(size=(3, 4, n))
    J[0, :, 4] = 0.0
    J[1, 3] = J[1, 2]                    # S singular
    flags = []
    for k in range(3):
        kind, _, _, _, YJ, S, _, pd, singular = band_stack._factor_lane(ab[k], J[k], True)
        flags.append((bool(singular), band_stack._inertia_lane(pd, kind, singular, YJ, S,
                                                               ab[k], False)))
    assert flags == [(True, 0), (True, 0), (False, 1)]


def _bounded_qp(seed, M=6, h=0.2):
    """A strictly convex QP of DPIP's shape (stage-pattern band, four rows) with lower
    bounds on the speeds, and controls U at which several bounds bind."""
    rng = np.random.default_rng(seed)
    layout = banded.Layout(M, h)
    E = rng.normal(size=(1, M, 6, 6))
    E = E @ np.swapaxes(E, -1, -2) + 0.5 * np.eye(6)
    E[:, :, 2, 3:] = E[:, :, 3:, 2] = 0.0
    ab = layout.hessian_band(E[0])[None]
    n = 3 * M
    J = rng.normal(size=(1, 4, n))
    g0 = rng.normal(size=(1, n))
    g0[0, 2::3] += 3.0                   # pushes the speeds down onto their bound
    psi = 0.1 * rng.normal(size=(1, 4))
    U = np.zeros((1, n))
    U[0, 2::3] = 0.01 + 0.05 * rng.random(M)
    idx = np.arange(2, n, 3).astype(np.int64)
    return layout, ab, J, g0, psi, U, idx, np.ones(M), np.full(M, 0.01)


def _reference(layout, ab, J, g0, psi, U, idx, cb):
    """The bounded QP's minimiser by SLSQP on the dense matrices (node-angle v)."""
    H = _dense(ab[0])
    n = H.shape[0]
    cons = [{"type": "eq", "fun": lambda v: J[0] @ v + psi[0], "jac": lambda v: J[0]},
            {"type": "ineq", "fun": lambda v: U[0, idx] + v[idx] - cb,
             "jac": lambda v: np.eye(n)[idx]}]
    res = minimize(lambda v: 0.5 * v @ H @ v + g0[0] @ v, np.zeros(n),
                   jac=lambda v: H @ v + g0[0], constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})
    assert res.success
    return res.x


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("local", [False, True])
def test_a_lanes_active_set_solve_is_the_bounded_qps_minimiser(seed, local):
    """The whole active-set solve of one lane (from an empty working set): its step is
    the bounded QP's minimiser (held bounds at the central-path slack, at most 1e-6),
    its working set the bounds active there, its multipliers positive, and the same
    solve run again gets the same bits."""
    layout, ab, J, g0, psi, U, idx, sgn, cb = _bounded_qp(seed)
    nb = idx.size
    v_ref = _reference(layout, ab, J, g0, psi, U, idx, cb)
    d_ref = layout.controls(v_ref)

    def run():
        return lane_qp.active_set_lane(ab[0], J[0], g0[0], psi[0], U[0], idx, sgn, cb,
                                       np.zeros(nb), 1e-9, 1 / layout.h, np.zeros(nb, bool),
                                       lane_qp.LOCAL if local else lane_qp.CONVEX, 8)

    convex, settled, d, nu, z, active, YJ, S_inv = run()
    assert convex == (not local)
    assert settled
    assert np.allclose(d, d_ref, atol=1e-5)
    binding = U[0, idx] + d_ref.ravel()[idx] - cb < 1e-6
    assert binding.any() and active.tolist() == binding.tolist()
    assert (z[active] > 0.0).all()
    assert (U[0, idx] + d.ravel()[idx] - cb > 0.0).all()       # strictly inside
    again = run()
    assert all(np.array_equal(a, b) for a, b in zip(again[2:], (d, nu, z, active, YJ, S_inv),
                                                    strict=True))
    # both stages in one call: the convex stage's, bit for bit (H is positive definite)
    both = lane_qp.active_set_lane(ab[0], J[0], g0[0], psi[0], U[0], idx, sgn, cb,
                                   np.zeros(nb), 1e-9, 1 / layout.h, np.zeros(nb, bool),
                                   lane_qp.BOTH, 8)
    if not local:
        assert both[0] and all(np.array_equal(a, b) for a, b in zip(both[1:], again[1:],
                                                                     strict=True))


def test_a_lane_not_convex_is_left_for_the_later_stages():
    """A lane whose H is not positive definite is not convex (the convex stage) and is
    left unsettled; the local stage settles it only where its held QP's inertia is
    right, and both stages in one call give the local stage's result."""
    layout, ab, J, g0, psi, U, idx, sgn, cb = _bounded_qp(0)
    nb = idx.size
    ab = ab.copy()
    ab[0, banded.BAND, 0] = -5.0
    args = (ab[0], J[0], g0[0], psi[0], U[0], idx, sgn, cb, np.zeros(nb), 1e-9,
            1 / layout.h, np.zeros(nb, bool))
    convex, settled = lane_qp.active_set_lane(*args, lane_qp.CONVEX, 8)[:2]
    assert not convex and not settled
    out = lane_qp.active_set_lane(*args, lane_qp.LOCAL, 8)
    assert not out[0]
    both = lane_qp.active_set_lane(*args, lane_qp.BOTH, 8)     # the local stage's, bits
    assert all(np.array_equal(a, b) for a, b in zip(both, out, strict=True))
    if out[1]:      # settled: its held QP is convex on its constraints' null space
        held = np.eye(ab.shape[2])[idx[out[5]]]
        Z = scipy.linalg.null_space(np.vstack([J[0], held]))
        assert np.linalg.eigvalsh(Z.T @ _dense(ab[0]) @ Z).min() > 0.0
