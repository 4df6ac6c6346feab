"""Phase 1: the least violation of the final conditions that the control bounds allow.

When no start of the SQP converges and no certificate (:mod:`missionsim.planning.reach`)
proves the problem infeasible, the planner solves

    min_U  1/2 |psi(U)|^2    s.t.  lo <= U <= hi,

psi(U) = (beta_N, x_N, y_N, z_N)(U) - target (the final-constraint residual of the
rolled-out controls), from each start. Its Jacobian is exact and costs one adjoint pass per
terminal row: d psi_i / d u_k = B_k' lam_{k+1} with lam_N = e_i and lam_k = A_k' lam_{k+1}
(the interval maps' Jacobians of :mod:`missionsim.planning.discretise`), by a
projected descent whose steps minimise the exact second-order model of 1/2 |psi|^2 with
a Levenberg term (:func:`_newton_step`; the variables held at a bound fixed, the step
clipped to the box).

Two outcomes matter (as in IPOPT's restoration phase, Waechter & Biegler 2006, sec. 3.3):

* the violation reaches zero (within the constraint tolerance): a feasible point exists,
  and the SQP is run once more from it;
* the violation stays positive from every start (each descent ends at a stationary
  point, the projected gradient of 1/2 |psi|^2 small against |psi| |d psi / d U|, or
  after its iterations): the problem is reported *locally infeasible*. That is a
  verdict, not a proof (another start could still find a feasible point, and a slow
  descent may not have finished); the reason says so and gives the least violation
  found and the stationarity measure.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg import lapack

from missionsim.planning import band_stack, banded
from missionsim.planning.discretise import TERMINAL_INDEX

#: A violation at most this (m, rad) counts as a feasible point.
FEASIBLE = 1e-8
#: The projected gradient of 1/2 |psi|^2 at most this times |psi| |d psi / d U| ends a
#: descent (a stationary point).
STATIONARY = 1e-6


def _residual_jacobian(disc, start, goal, U):
    """psi (4,) and d psi / d U (4, 3M) by one adjoint pass per terminal row."""
    X, A, B = disc.jacobians(start, U)
    psi = X[-1, list(TERMINAL_INDEX)] - goal
    rows = []
    for i in TERMINAL_INDEX:
        lam = np.zeros((len(A) + 1, 5))
        lam[-1, i] = 1.0
        # A_k = I except the (x, y, z) x (alpha, beta) block: position costates constant
        incr = np.einsum("kpa,p->ka", A[:, 2:5, 0:2], lam[-1, 2:5])
        lam[:, 2:5] = lam[-1, 2:5]
        lam[:-1, 0:2] = lam[-1, 0:2] + np.cumsum(incr[::-1], axis=0)[::-1]
        rows.append(np.einsum("kia,ki->ka", B, lam[1:]).ravel())
    return psi, np.array(rows)


def _projected_gradient(x, g, lo, hi):
    """g with the entries zeroed whose bound is active and g pushes against it."""
    at_lo = (x <= lo) & (g > 0.0)
    at_hi = (x >= hi) & (g < 0.0)
    return np.where(at_lo | at_hi, 0.0, g), ~(at_lo | at_hi)


def _newton_step(disc, start, x, psi, free, damping, scale):
    """The step of the free variables minimising the exact second-order model of
    1/2 |psi|^2 with a Levenberg term: (H_psi + delta I + J'J) d = -J' psi, H_psi =
    sum_i psi_i d^2 psi_i / dU^2 (the Hessian of the terminal "Lagrangian" with
    multipliers psi: on the node angles and speeds it is block tridiagonal, as DPIP's QP
    Hessian, :mod:`banded`), delta = damping x scale raised until H_psi + delta I is
    positive definite; solved by the banded Cholesky and Woodbury on the rank-4 J'J:
    d = -H^-1 J' (I + J H^-1 J')^-1 psi. Only speeds are held (``free`` False on a u3 at
    its bound), whose node variable is the speed itself; None if none is positive
    definite."""
    M = disc.intervals
    layout, ab, J = _second_order_model(disc, start, x.reshape(M, 3), psi)
    held = np.flatnonzero(~free.reshape(M, 3)[:, 2]) * 3 + 2
    J[:, held] = 0.0
    while damping < 1e12:
        shifted = band_stack.fix_variables(
            layout.add_control_diagonal(ab, np.full((M, 3), damping * scale)),
            np.isin(np.arange(3 * M), held))
        chol, info = lapack.dpbtrf(shifted, lower=0)
        if info == 0:
            YJ = lapack.dpbtrs(chol, J.T, lower=0)[0]
            v = -YJ @ np.linalg.solve(np.eye(4) + J @ YJ, psi)
            return layout.controls(v).ravel(), damping
        damping *= 10.0
    return None, damping


def _second_order_model(disc, start, U, psi):
    """(layout, band of H_psi, J) in the node-angle variables v of :mod:`banded`: the
    Hessian of sum_i psi_i psi_i(U) (multipliers psi fixed) and d psi / d v, so that
    1/2 |psi(U + dU(v))|^2 = 1/2 |psi|^2 + psi'J v + 1/2 v'(H_psi + J'J)v + O(|v|^3)."""
    M = disc.intervals
    X, A, B = disc.jacobians(start, U)
    layout = _layout(M, disc.h)
    lam = np.zeros((M, 5))
    lam[:, 2:5] = psi[1:]                  # position costates are constant, = psi
    H = disc.lagrangian_hessians(X, U, lam)[:, list(banded.REDUCED)][:, :, list(banded.REDUCED)]
    return layout, layout.hessian_band(layout.stage_blocks(H)), layout.constraint_rows(A, B)


@functools.lru_cache(maxsize=16)
def _layout(M: int, h: float) -> banded.Layout:
    return banded.Layout(M, h)


def _descend(disc, start, goal, x, lo, hi, iterations):
    """Projected descent on 1/2 |psi|^2 over the box: each step the exact-Hessian
    Levenberg step of the free variables (:func:`_newton_step`; where a bound on the
    angle rates is finite, the minimum-norm Gauss-Newton step instead), clipped to the
    box, accepted if it lowers |psi|^2 (else the damping rises). Returns (x, psi,
    stationarity measure).

    Why the exact Hessian: at a point of least but nonzero violation J' psi = 0 with
    psi != 0, so J loses rank there and the Gauss-Newton model (curvature J'J alone,
    rank 4 in 3M variables) has no curvature left along the way to it; its descent
    stalled at stationarity measures 3e-5 to 5e-3 after 60 iterations on targets at the
    edge of reach (docs/planning.md)."""
    M = disc.intervals
    psi, Jm = _residual_jacobian(disc, start, goal, x.reshape(M, 3))
    newton = bool(np.all(np.isinf(lo.reshape(M, 3)[:, :2])) and
                  np.all(np.isinf(hi.reshape(M, 3)[:, :2])))
    damping = 1e-6
    measure = np.inf
    for _ in range(iterations):
        pg, free = _projected_gradient(x, Jm.T @ psi, lo, hi)
        measure = float(np.linalg.norm(pg)) / max(
            float(np.linalg.norm(psi)) * float(np.linalg.norm(Jm)), 1e-300)
        if np.max(np.abs(psi)) <= FEASIBLE or measure <= STATIONARY:
            break
        Jf = Jm[:, free]
        scale = float(np.sum(Jm * Jm)) / Jm.shape[1]
        while damping < 1e12:
            d = None
            if newton:
                d, damping = _newton_step(disc, start, x, psi, free, damping, scale)
            if d is None:
                gram = Jf @ Jf.T
                d = np.zeros_like(x)
                d[free] = -Jf.T @ np.linalg.solve(gram + damping * np.trace(gram) * np.eye(4)
                                                  + 1e-300 * np.eye(4), psi)
            x_try = np.clip(x + d, lo, hi)
            psi_try, J_try = _residual_jacobian(disc, start, goal, x_try.reshape(M, 3))
            if psi_try @ psi_try < psi @ psi:
                x, psi, Jm = x_try, psi_try, J_try
                damping = max(damping / 10.0, 1e-12)
                break
            damping *= 10.0
        else:
            break
    return x, psi, measure


def min_violation(disc, start, target, starts, lo, hi, iterations: int = 60) -> dict:
    """The least final-constraint violation from each of ``starts`` (controls (M, 3)):
    ``violation`` (max |psi|, m or rad) and ``controls`` of the best, ``residual`` (its
    psi), ``measure`` (its stationarity measure: the projected gradient over
    |psi| |d psi / d U|), ``starts`` (how many were run)."""
    goal = np.asarray(target, float)[list(TERMINAL_INDEX)]
    M = disc.intervals
    lo_f = np.broadcast_to(lo, (M, 3)).ravel()
    hi_f = np.broadcast_to(hi, (M, 3)).ravel()
    best = None
    for U0 in starts:
        x, psi, measure = _descend(disc, start, goal,
                                   np.clip(np.asarray(U0, float).ravel(), lo_f, hi_f),
                                   lo_f, hi_f, iterations)
        violation = float(np.max(np.abs(psi)))
        if best is None or violation < best["violation"]:
            best = {"violation": violation, "controls": x.reshape(M, 3), "residual": psi,
                    "measure": measure}
    return {**best, "starts": len(starts)}
