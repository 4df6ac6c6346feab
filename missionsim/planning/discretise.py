"""The discretised manoeuvre problem: RK4 of eq. 5.23 on N nodes, piecewise-constant controls.

``nodes`` N gives N - 1 intervals of length h = tf / (N - 1); the control is constant on
each interval and the state is advanced by ``substeps`` classical RK4 steps of h /
substeps (4 by default). The same discretisation is used by DPIP and by the independent
reference solvers, so their optima can be compared to round-off.

# NOTE: shaped for speed. Under eq. 5.23 with a constant control, alpha and beta grow
# linearly in time and the position rates depend on (alpha, beta, u3) only, never on the
# position. RK4's stages then evaluate the rate at the start, the midpoint (twice) and the
# end of each sub-step exactly, so one RK4 step *is* Simpson's rule on the sub-step and an
# interval is composite Simpson on 2*substeps + 1 points. ``Discretisation`` uses that
# closed form (vectorised over all intervals, with analytic first and second derivatives);
# ``rk4_rollout`` is the plain step-by-step RK4, kept as the reference it is tested against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missionsim.vehicle.kinematics import state_derivative

#: Index of the terminal equalities in the state: beta, x, y, z (heading free).
TERMINAL_INDEX = (1, 2, 3, 4)


def rk4_step(q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """One classical RK4 step of eq. 5.23 with the control held constant."""
    k1 = state_derivative(q, u)
    k2 = state_derivative(q + 0.5 * dt * k1, u)
    k3 = state_derivative(q + 0.5 * dt * k2, u)
    k4 = state_derivative(q + dt * k3, u)
    return q + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_rollout(start, controls, tf: float, substeps: int = 4) -> np.ndarray:
    """Node states (N, 5) from piecewise-constant ``controls`` (N-1, 3) by plain RK4."""
    controls = np.asarray(controls, dtype=float)
    h = tf / len(controls)
    states = [np.asarray(start, dtype=float)]
    for u in controls:
        q = states[-1]
        for _ in range(substeps):
            q = rk4_step(q, u, h / substeps)
        states.append(q)
    return np.array(states)


@dataclass(frozen=True)
class Discretisation:
    """N nodes over [0, tf], piecewise-constant controls, RK4 with ``substeps`` an interval."""

    nodes: int
    tf: float
    substeps: int = 4

    def __post_init__(self):
        if self.nodes < 2:
            raise ValueError(f"need at least 2 nodes, got {self.nodes}")
        if not (np.isfinite(self.tf) and self.tf > 0):
            raise ValueError(f"final time must be finite and > 0 s, got {self.tf}")
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {self.substeps}")
        points = 2 * self.substeps + 1
        dt = self.h / self.substeps
        simpson = np.ones(points)
        simpson[1:-1:2] = 4.0
        simpson[2:-1:2] = 2.0
        object.__setattr__(self, "_tau", np.linspace(0.0, self.h, points))
        object.__setattr__(self, "_w", simpson * dt / 6.0)
        # (points, 2): the Simpson weights w and w tau, for the Jacobians' sums
        object.__setattr__(self, "_weights2", np.stack([self._w, self._w * self._tau], axis=1))

    @property
    def intervals(self) -> int:
        return self.nodes - 1

    @property
    def h(self) -> float:
        """Interval length (s)."""
        return self.tf / (self.nodes - 1)

    @property
    def times(self) -> np.ndarray:
        return np.linspace(0.0, self.tf, self.nodes)

    def cost(self, controls: np.ndarray, weight: np.ndarray) -> float:
        """sum_k h u_k' R u_k: the integral of u'Ru for piecewise-constant controls."""
        return float(self.h * np.einsum("ki,ij,kj->", controls, weight, controls))

    def _angles(self, start, controls):
        h = self.h
        zero = np.zeros(controls.shape[:-2] + (1,))
        alpha = start[..., 0:1] + h * np.concatenate([zero, np.cumsum(controls[..., 0], -1)], -1)
        beta = start[..., 1:2] + h * np.concatenate([zero, np.cumsum(controls[..., 1], -1)], -1)
        a = alpha[..., :-1, None] + self._tau * controls[..., 0:1]
        b = beta[..., :-1, None] + self._tau * controls[..., 1:2]
        return alpha, beta, a, b

    def rollout(self, start, controls) -> np.ndarray:
        """Node states (N, 5) from the start state and controls (N-1, 3) (or a batch:
        start (K, 5), controls (K, N-1, 3) -> (K, N, 5); every kernel here takes leading
        batch axes, the same arithmetic per problem).

        # NOTE: shaped for speed (called several times an SQP iteration): only the nose
        # direction d = (ca cb, sa cb, -sb) is formed, Simpson-weighted by a matrix-vector
        # product per component, into a preallocated state array.
        """
        alpha, beta, a, b = self._angles(start, controls)
        cb, w = np.cos(b), self._w
        lead, m = controls.shape[:-2], controls.shape[-2]
        out = np.empty(lead + (m + 1, 5))
        out[..., 0], out[..., 1] = alpha, beta
        steps = np.empty(lead + (m, 3))
        steps[..., 0] = (np.cos(a) * cb) @ w
        steps[..., 1] = (np.sin(a) * cb) @ w
        steps[..., 2] = -(np.sin(b) @ w)
        steps *= controls[..., 2:3]
        out[..., 0, 2:5] = start[..., 2:5]
        np.cumsum(steps, axis=-2, out=out[..., 1:, 2:5])
        out[..., 1:, 2:5] += start[..., None, 2:5]
        return out

    def jacobians(self, start, controls):
        """States (N, 5) and the interval maps' Jacobians A (N-1, 5, 5), B (N-1, 5, 3).

        # NOTE: shaped for speed. With d = (ca cb, sa cb, -sb), d_a = (-sa cb, ca cb, 0)
        # and d_b = (-ca sb, -sa sb, -cb), every Simpson sum needed is one of
        # ca cb, sa cb, ca sb, sa sb, sb, cb weighted by w or w tau: one matrix product.
        """
        alpha, beta, a, b = self._angles(start, controls)
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        lead, m = controls.shape[:-2], controls.shape[-2]
        prods = np.empty((6,) + lead + (m, len(self._w)))
        np.multiply(ca, cb, out=prods[0])
        np.multiply(sa, cb, out=prods[1])
        np.multiply(ca, sb, out=prods[2])
        np.multiply(sa, sb, out=prods[3])
        prods[4], prods[5] = sb, cb
        (cacb, sacb, casb, sasb, sb_, cb_) = prods @ self._weights2   # each (..., m, 2)
        u3 = controls[..., 2]
        g = np.stack([cacb[..., 0], sacb[..., 0], -sb_[..., 0]], axis=-1)
        states = np.empty(lead + (m + 1, 5))
        states[..., 0], states[..., 1] = alpha, beta
        states[..., 0, 2:5] = start[..., 2:5]
        np.cumsum(u3[..., None] * g, axis=-2, out=states[..., 1:, 2:5])
        states[..., 1:, 2:5] += start[..., None, 2:5]
        A = np.broadcast_to(np.eye(5), lead + (m, 5, 5)).copy()
        B = np.zeros(lead + (m, 5, 3))
        A[..., 2, 0], A[..., 3, 0] = -u3 * sacb[..., 0], u3 * cacb[..., 0]     # u3 w.d_a
        A[..., 2, 1], A[..., 3, 1], A[..., 4, 1] = (-u3 * casb[..., 0], -u3 * sasb[..., 0],
                                                    -u3 * cb_[..., 0])
        B[..., 0, 0] = self.h
        B[..., 1, 1] = self.h
        B[..., 2, 0], B[..., 3, 0] = -u3 * sacb[..., 1], u3 * cacb[..., 1]     # u3 (w tau).d_a
        B[..., 2, 1], B[..., 3, 1], B[..., 4, 1] = (-u3 * casb[..., 1], -u3 * sasb[..., 1],
                                                    -u3 * cb_[..., 1])
        B[..., 2:5, 2] = g
        return states, A, B

    def lagrangian_hessians(self, states, controls, lam_next) -> np.ndarray:
        """Hessians (N-1, 8, 8) of lam_{k+1}' F(x_k, u_k) in the stage variables
        (x_k, u_k) = (a, b, x, y, z, u1, u2, u3).

        ``lam_next`` (N-1, 5) holds the multiplier of each interval's end state.
        """
        a = states[..., :-1, 0:1] + self._tau * controls[..., 0:1]
        b = states[..., :-1, 1:2] + self._tau * controls[..., 1:2]
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        c = lam_next[..., None, 2:5]                     # (M, 1, 3) position multipliers
        cx, cy, cz = c[..., 0], c[..., 1], c[..., 2]
        e_aa = -cx * ca * cb - cy * sa * cb               # c . d_aa
        e_ab = cx * sa * sb - cy * ca * sb                # c . d_ab
        e_bb = -cx * ca * cb - cy * sa * cb + cz * sb     # c . d_bb
        e_a = -cx * sa * cb + cy * ca * cb                # c . d_a
        e_b = -cx * ca * sb - cy * sa * sb - cz * cb      # c . d_b
        E = np.stack([e_aa, e_ab, e_bb, e_a, e_b], axis=-1)   # (M, J, 5)
        w, tau = self._w, self._tau
        s0, s1, s2 = (np.einsum("j,...jq->...q", w * tau**p, E) for p in (0, 1, 2))
        u3 = controls[..., 2]
        H = np.zeros(controls.shape[:-1] + (8, 8))
        ia, ib, i1, i2, i3 = 0, 1, 5, 6, 7

        def put(i, j, v):
            H[..., i, j] = v
            H[..., j, i] = v

        put(ia, ia, u3 * s0[..., 0])
        put(ia, ib, u3 * s0[..., 1])
        put(ib, ib, u3 * s0[..., 2])
        put(ia, i1, u3 * s1[..., 0])
        put(ia, i2, u3 * s1[..., 1])
        put(ib, i1, u3 * s1[..., 1])
        put(ib, i2, u3 * s1[..., 2])
        put(i1, i1, u3 * s2[..., 0])
        put(i1, i2, u3 * s2[..., 1])
        put(i2, i2, u3 * s2[..., 2])
        put(ia, i3, s0[..., 3])
        put(ib, i3, s0[..., 4])
        put(i1, i3, s1[..., 3])
        put(i2, i3, s1[..., 4])
        return H

