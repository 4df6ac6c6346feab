"""The Hamiltonian system of the variational path-planning problem (thesis V.C-V.D).

Problem: kinematics ``dq/dt = f(q, u)`` of eq. 5.23, cost ``J = int u'Ru dt`` (eq. 5.24),
fixed final time, fixed start, final state fixed (or final heading free).

Sign convention (a decision; see ``docs/variational.md``). With the minimum-principle
Hamiltonian of eq. 5.25, ``H = u'Ru + lam'f``, stationarity gives
``u* = -1/2 R^-1 (df/du)' lam`` and the costates obey ``dlam/dt = -(df/dq)' lam``.
The thesis prints ``u* = R^-1 (df/du)' lam`` (eq. 5.33b-d, sign and factor 1/2 dropped)
together with ``dlam/dt = -(df/dq)' lam`` (eq. 5.36). Because the costate equation is
linear in ``lam``, the thesis's pair is exactly the true extremal system written for the
multipliers ``p = -lam / 2`` -- the maximum-principle costates of ``H_p = p'f - 1/2 u'Ru``.
Every function here works with the thesis's ``p`` (so that Table XXIV and the GA's gene
range [-4, 4] compare directly); :func:`thesis_to_minimum` converts.

State of the Hamiltonian system: ``y = [alpha, beta, x, y, z, p_alpha, p_beta, p_x, p_y,
p_z, cost]`` (11 numbers; the last integrates ``u'Ru``). Functions accept a batch of
systems: arrays of shape (..., 5) for states and costates.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

import numpy as np
from scipy.integrate import solve_ivp

from missionsim.vehicle.kinematics import state_derivative

N_STATE = 5
N_CONTROL = 3
N_AUG = 2 * N_STATE + 1


def weight_matrix(R: np.ndarray | None = None) -> np.ndarray:
    """The control weighting ``R`` of eq. 5.24 as a (3, 3) SPD matrix (identity by default)."""
    if R is None:
        return np.eye(N_CONTROL)
    R = np.asarray(R, dtype=float)
    if R.shape == (N_CONTROL,):
        R = np.diag(R)
    if R.shape != (N_CONTROL, N_CONTROL):
        raise ValueError(f"R must be (3,) or (3, 3), got {R.shape}")
    np.linalg.cholesky(R)  # raises LinAlgError unless positive definite
    return R


def thesis_to_minimum(p: np.ndarray) -> np.ndarray:
    """Minimum-principle costates ``lam = -2 p`` of ``H = u'Ru + lam'f`` (eq. 5.25)."""
    return -2.0 * np.asarray(p, dtype=float)


def control_gradient_term(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``(df/du)' p`` for eq. 5.23 (the bracket of eq. 5.33c); shapes (..., 5) -> (..., 3)."""
    alpha, beta = q[..., 0], q[..., 1]
    cb = np.cos(beta)
    along = (p[..., 2] * np.cos(alpha) + p[..., 3] * np.sin(alpha)) * cb - p[..., 4] * np.sin(beta)
    return np.stack([p[..., 0], p[..., 1], along], axis=-1)


def optimal_control(q: np.ndarray, p: np.ndarray, R_inv: np.ndarray | None = None) -> np.ndarray:
    """Stationarity, eq. 5.33b-d in the thesis's multipliers: ``u* = R^-1 (df/du)' p``."""
    g = control_gradient_term(q, p)
    return g if R_inv is None else g @ np.asarray(R_inv).T


def costate_derivative(q: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Costate equation eq. 5.36: ``dp/dt = -(df/dq)' p``; shapes (..., 5), (..., 3), (..., 5)."""
    alpha, beta, u3 = q[..., 0], q[..., 1], u[..., 2]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    px, py, pz = p[..., 2], p[..., 3], p[..., 4]
    d_alpha = u3 * cb * (px * sa - py * ca)
    d_beta = u3 * (px * sb * ca + py * sb * sa + pz * cb)
    zero = np.zeros_like(d_alpha)
    return np.stack([d_alpha, d_beta, zero, zero, zero], axis=-1)


def hamiltonian(q: np.ndarray, u: np.ndarray, p: np.ndarray, R: np.ndarray | None = None):
    """``H_p = p'f(q, u) - 1/2 u'Ru``: the Hamiltonian whose gradients give eqs. 5.33-5.36.

    ``dq/dt = dH_p/dp``, ``dp/dt = -dH_p/dq``, ``dH_p/du = 0`` at ``u*``; it equals
    ``-1/2`` times eq. 5.25's ``H = u'Ru + lam'f`` evaluated at ``lam = -2p``.
    """
    R = weight_matrix(R)
    f = state_derivative(q, u)
    return np.sum(p * f, axis=-1) - 0.5 * np.einsum("...i,ij,...j->...", u, R, u)


def hamiltonian_minimum(q: np.ndarray, u: np.ndarray, lam: np.ndarray, R: np.ndarray | None = None):
    """Eq. 5.25 as printed: ``H = u'Ru + lam'f(q, u)`` (minimum-principle form)."""
    R = weight_matrix(R)
    f = state_derivative(q, u)
    return np.einsum("...i,ij,...j->...", u, R, u) + np.sum(lam * f, axis=-1)


def hamiltonian_rhs(y: np.ndarray, R: np.ndarray, R_inv: np.ndarray) -> np.ndarray:
    """Right-hand side of the coupled state/costate system, eqs. 5.34 and 5.36, plus cost.

    ``y`` has shape (n, 11); returns the same shape. Same maths as
    :func:`optimal_control`, ``state_derivative`` and :func:`costate_derivative`.
    """
    # NOTE: written out column by column (trig once, no stacking): solve_ivp calls this
    # thousands of times a solve and the generic versions cost ~5x more.
    alpha, beta = y[:, 0], y[:, 1]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    px, py, pz = y[:, 7], y[:, 8], y[:, 9]
    g = np.empty((y.shape[0], N_CONTROL))
    g[:, 0], g[:, 1] = y[:, 5], y[:, 6]
    g[:, 2] = (px * ca + py * sa) * cb - pz * sb
    u = g @ R_inv.T
    u3 = u[:, 2]
    out = np.zeros_like(y)
    out[:, 0], out[:, 1] = u[:, 0], u[:, 1]
    out[:, 2], out[:, 3], out[:, 4] = u3 * ca * cb, u3 * sa * cb, -u3 * sb
    out[:, 5] = u3 * cb * (px * sa - py * ca)
    out[:, 6] = u3 * ((px * ca + py * sa) * sb + pz * cb)
    out[:, 10] = np.sum(u * (u @ R.T), axis=1)
    return out


def _single_rhs(r_diag: np.ndarray):
    """Scalar-math version of :func:`hamiltonian_rhs` for one system and diagonal ``R``."""
    # NOTE: plain floats are ~10x faster than numpy on an 11-vector; shooting spends
    # nearly all its time here.
    r1, r2, r3 = (float(v) for v in r_diag)

    def rhs(_t, y):
        ca, sa, cb, sb = cos(y[0]), sin(y[0]), cos(y[1]), sin(y[1])
        pa, pb, px, py, pz = y[5], y[6], y[7], y[8], y[9]
        u1, u2 = pa / r1, pb / r2
        u3 = ((px * ca + py * sa) * cb - pz * sb) / r3
        return np.array([
            u1, u2, u3 * ca * cb, u3 * sa * cb, -u3 * sb,
            u3 * cb * (px * sa - py * ca), u3 * ((px * ca + py * sa) * sb + pz * cb),
            0.0, 0.0, 0.0, r1 * u1 * u1 + r2 * u2 * u2 + r3 * u3 * u3,
        ])

    return rhs


@dataclass(frozen=True)
class Extremal:
    """Solutions of the Hamiltonian system for a batch of initial costates.

    ``final`` has shape (n, 11): final states, final costates, cost. ``times``/``nodes``
    (n, N, 11) are filled only when node times were asked for.
    """

    final: np.ndarray
    times: np.ndarray | None
    nodes: np.ndarray | None
    success: bool
    message: str

    @property
    def final_states(self) -> np.ndarray:
        return self.final[:, :N_STATE]

    @property
    def final_costates(self) -> np.ndarray:
        return self.final[:, N_STATE : 2 * N_STATE]

    @property
    def costs(self) -> np.ndarray:
        return self.final[:, -1]


def integrate(
    start: np.ndarray,
    p0: np.ndarray,
    tf: float,
    *,
    R: np.ndarray | None = None,
    t_eval: np.ndarray | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    method: str = "DOP853",
) -> Extremal:
    """Integrate eqs. 5.34/5.36 with ``solve_ivp`` from ``start`` for each row of ``p0``.

    ``start`` (5,) is shared; ``p0`` (5,) or (n, 5) are the initial costates (thesis sign).
    All systems of the batch go through one ``solve_ivp`` call (one shared step size).
    """
    R = weight_matrix(R)
    R_inv = np.linalg.inv(R)
    p0 = np.atleast_2d(np.asarray(p0, dtype=float))
    n = p0.shape[0]
    y0 = np.zeros((n, N_AUG))
    y0[:, :N_STATE] = np.asarray(start, dtype=float)
    y0[:, N_STATE : 2 * N_STATE] = p0

    if n == 1 and np.allclose(R, np.diag(np.diag(R))):
        rhs = _single_rhs(np.diag(R).copy())
    else:
        def rhs(_t, flat):
            return hamiltonian_rhs(flat.reshape(n, N_AUG), R, R_inv).ravel()

    sol = solve_ivp(rhs, (0.0, float(tf)), y0.ravel(), method=method, rtol=rtol, atol=atol,
                    t_eval=t_eval)
    final = sol.y[:, -1].reshape(n, N_AUG)
    nodes = None
    if t_eval is not None:
        nodes = sol.y.reshape(n, N_AUG, -1).transpose(0, 2, 1)
    return Extremal(final=final, times=None if t_eval is None else sol.t, nodes=nodes,
                    success=bool(sol.success), message=str(sol.message))


def check_problem(start, target, tf) -> tuple[np.ndarray, np.ndarray, float]:
    """Validate a planning problem: finite 5-vectors and a positive finite ``tf`` (s)."""
    start = np.asarray(start, dtype=float).reshape(-1)
    target = np.asarray(target, dtype=float).reshape(-1)
    if start.shape != (N_STATE,) or target.shape != (N_STATE,):
        raise ValueError("start and target must be 5-vectors [alpha, beta, x, y, z]")
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(target))):
        raise ValueError("start and target must be finite")
    tf = float(tf)
    if not np.isfinite(tf) or tf <= 0.0:
        raise ValueError(f"tf must be a positive finite time in s, got {tf}")
    return start, target, tf


def final_residual(
    final: np.ndarray, target: np.ndarray, *, free_heading: bool = False
) -> np.ndarray:
    """Final conditions of the shooting problem, (..., 11) -> (..., 5).

    Fixed final state (the thesis's fsolve, V.D): ``q(tf) - target``. With the final
    heading free (the DPIP problem of VII.E), the heading condition is replaced by the
    transversality condition of eq. 5.22 with ``d alpha(tf)`` arbitrary: ``p_alpha(tf) = 0``.
    Angles are compared without wrapping, as the thesis did.
    """
    res = final[..., :N_STATE] - np.asarray(target, dtype=float)
    if free_heading:
        res = res.copy()
        res[..., 0] = final[..., N_STATE]
    return res
