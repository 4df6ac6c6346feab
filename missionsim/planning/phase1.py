"""Phase 1: the least violation of the final conditions that the control bounds allow.

When no start of the SQP converges and no certificate (:mod:`missionsim.planning.reach`)
proves the problem infeasible, the planner solves

    min_U  1/2 |psi(U)|^2    s.t.  lo <= U <= hi,

psi(U) = (beta_N, x_N, y_N, z_N)(U) - target (the final-constraint residual of the
rolled-out controls), from each start. Its Jacobian is exact and costs one adjoint pass per
terminal row: d psi_i / d u_k = B_k' lam_{k+1} with lam_N = e_i and lam_k = A_k' lam_{k+1}
(the interval maps' Jacobians of :mod:`missionsim.planning.discretise`), by a
projected Levenberg-Marquardt method (minimum-norm steps of the variables not held at a
bound, clipped to the box).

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

import numpy as np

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


def _descend(disc, start, goal, x, lo, hi, iterations):
    """Projected Levenberg-Marquardt on 1/2 |psi|^2 over the box: the minimum-norm step
    of the free variables, clipped to the box, accepted if it lowers |psi|^2 (else the
    damping rises). Returns (x, psi, stationarity measure)."""
    M = disc.intervals
    psi, Jm = _residual_jacobian(disc, start, goal, x.reshape(M, 3))
    damping = 1e-6
    measure = np.inf
    for _ in range(iterations):
        pg, free = _projected_gradient(x, Jm.T @ psi, lo, hi)
        measure = float(np.linalg.norm(pg)) / max(
            float(np.linalg.norm(psi)) * float(np.linalg.norm(Jm)), 1e-300)
        if np.max(np.abs(psi)) <= FEASIBLE or measure <= STATIONARY:
            break
        Jf = Jm[:, free]
        while damping < 1e12:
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
