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
# closed form (with analytic first and second derivatives), in compiled loops over the
# problems of a batch and their intervals (``missionsim.jit``; one pass over an interval's
# Simpson points gives every sum it needs); ``rk4_rollout`` is the plain step-by-step RK4,
# kept as the reference it is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from missionsim.jit import njit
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
        # the Simpson weights times tau and tau^2, for the Jacobians' and Hessians' sums
        object.__setattr__(self, "_wtau", self._w * self._tau)
        object.__setattr__(self, "_wtau2", self._w * self._tau**2)

    @property
    def intervals(self) -> int:
        return self.nodes - 1

    @property
    def h(self) -> float:
        """Interval length (s)."""
        return self.tf / (self.nodes - 1)

    @property
    def times(self) -> np.ndarray:
        """The node times (N,), a new copy each call (of one computed once)."""
        cached = self.__dict__.get("_times")
        if cached is None:
            cached = np.linspace(0.0, self.tf, self.nodes)
            object.__setattr__(self, "_times", cached)
        return cached.copy()

    def cost(self, controls: np.ndarray, weight: np.ndarray) -> float:
        """sum_k h u_k' R u_k: the integral of u'Ru for piecewise-constant controls."""
        return float(self.h * np.einsum("ki,ij,kj->", controls, weight, controls))

    def _lanes(self, start, controls):
        """(start (K, 5), controls (K, M, 3), leading batch shape): the kernels' form."""
        controls = np.asarray(controls, dtype=float)
        start = np.asarray(start, dtype=float)
        lead, m = controls.shape[:-2], controls.shape[-2]
        if start.shape != lead + (5,):
            start = np.broadcast_to(start, lead + (5,))
        return (np.ascontiguousarray(start.reshape(-1, 5)),
                np.ascontiguousarray(controls.reshape(-1, m, 3)), lead)

    def rollout(self, start, controls) -> np.ndarray:
        """Node states (N, 5) from the start state and controls (N-1, 3) (or a batch:
        start (K, 5), controls (K, N-1, 3) -> (K, N, 5); every kernel here takes leading
        batch axes, the same arithmetic per problem)."""
        s, u, lead = self._lanes(start, controls)
        out = _sweep(s, u, self.h, self._tau, self._w, self._wtau, False)[0]
        return out.reshape(lead + out.shape[1:])

    def jacobians(self, start, controls):
        """States (N, 5) and the interval maps' Jacobians A (N-1, 5, 5), B (N-1, 5, 3).

        With d = (ca cb, sa cb, -sb), d_a = (-sa cb, ca cb, 0) and d_b = (-ca sb,
        -sa sb, -cb), every Simpson sum needed is one of ca cb, sa cb, ca sb, sa sb, sb,
        cb weighted by w or w tau; the states are :meth:`rollout`'s, bit for bit.
        """
        s, u, lead = self._lanes(start, controls)
        X, A, B = _sweep(s, u, self.h, self._tau, self._w, self._wtau, True)
        return (X.reshape(lead + X.shape[1:]), A.reshape(lead + A.shape[1:]),
                B.reshape(lead + B.shape[1:]))

    def lagrangian_hessians(self, states, controls, lam_next) -> np.ndarray:
        """Hessians (N-1, 8, 8) of lam_{k+1}' F(x_k, u_k) in the stage variables
        (x_k, u_k) = (a, b, x, y, z, u1, u2, u3).

        ``lam_next`` (N-1, 5) holds the multiplier of each interval's end state.
        """
        controls = np.asarray(controls, dtype=float)
        lead, m = controls.shape[:-2], controls.shape[-2]

        def lanes(x, shape):
            x = np.asarray(x, dtype=float)
            if x.shape != lead + shape:
                x = np.broadcast_to(x, lead + shape)
            return np.ascontiguousarray(x.reshape((-1,) + shape))

        H = _hessians(lanes(states, (m + 1, 5)), lanes(controls, (m, 3)), lanes(lam_next, (m, 5)),
                      self._tau, self._w, self._wtau, self._wtau2)
        return H.reshape(lead + H.shape[1:])


@njit
def _sweep(start, controls, h, tau, w, wtau, jacobians):
    """:meth:`Discretisation.rollout` (``jacobians`` false) or ``.jacobians`` on K
    problems: start (K, 5), controls (K, M, 3) -> states (K, M+1, 5), A (K, M, 5, 5),
    B (K, M, 5, 3) (empty without ``jacobians``).

    Per interval k the angles on the Simpson points are a_j = alpha_k + tau_j u1_k,
    b_j = beta_k + tau_j u2_k, and the position step is u3_k sum_j w_j d(a_j, b_j)
    (composite Simpson, eq. 5.23 under a constant control). The node angles are the
    start plus h times the running sum of the rates, the positions the start plus the
    running sum of the steps (sums in interval order). The Jacobians: the angle rows are
    exact integrators (A = I there, B's h), the position rows u3 w.d_a, u3 w.d_b (A)
    and u3 (w tau).d_a, u3 (w tau).d_b, w.d (B)."""
    K, M = controls.shape[0], controls.shape[1]
    X = np.empty((K, M + 1, 5))
    size = M if jacobians else 0
    A = np.zeros((K, size, 5, 5))
    B = np.zeros((K, size, 5, 3))
    for q in range(K):
        a0, b0 = start[q, 0], start[q, 1]
        X[q, 0, 0], X[q, 0, 1] = a0, b0
        X[q, 0, 2], X[q, 0, 3], X[q, 0, 4] = start[q, 2], start[q, 3], start[q, 4]
        s1 = s2 = 0.0
        px = py = pz = 0.0
        alpha, beta = a0, b0
        for k in range(M):
            u1, u2, u3 = controls[q, k, 0], controls[q, k, 1], controls[q, k, 2]
            # Simpson sums weighted by w (0) and by w tau (1)
            cacb0 = sacb0 = casb0 = sasb0 = sb0 = cb0 = 0.0
            cacb1 = sacb1 = casb1 = sasb1 = sb1 = cb1 = 0.0
            for j in range(tau.shape[0]):
                a = alpha + tau[j] * u1
                b = beta + tau[j] * u2
                ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
                wj = w[j]
                cacb, sacb = ca * cb, sa * cb
                cacb0 += cacb * wj
                sacb0 += sacb * wj
                sb0 += sb * wj
                if jacobians:
                    tj = wtau[j]
                    casb, sasb = ca * sb, sa * sb
                    casb0 += casb * wj
                    sasb0 += sasb * wj
                    cb0 += cb * wj
                    cacb1 += cacb * tj
                    sacb1 += sacb * tj
                    casb1 += casb * tj
                    sasb1 += sasb * tj
                    sb1 += sb * tj
                    cb1 += cb * tj
            px += u3 * cacb0
            py += u3 * sacb0
            pz += u3 * -sb0
            s1 += u1
            s2 += u2
            alpha, beta = a0 + h * s1, b0 + h * s2
            X[q, k + 1, 0], X[q, k + 1, 1] = alpha, beta
            X[q, k + 1, 2] = px + start[q, 2]
            X[q, k + 1, 3] = py + start[q, 3]
            X[q, k + 1, 4] = pz + start[q, 4]
            if jacobians:
                Ak, Bk = A[q, k], B[q, k]
                for i in range(5):
                    Ak[i, i] = 1.0
                Ak[2, 0], Ak[3, 0] = -u3 * sacb0, u3 * cacb0
                Ak[2, 1], Ak[3, 1], Ak[4, 1] = -u3 * casb0, -u3 * sasb0, -u3 * cb0
                Bk[0, 0] = h
                Bk[1, 1] = h
                Bk[2, 0], Bk[3, 0] = -u3 * sacb1, u3 * cacb1
                Bk[2, 1], Bk[3, 1], Bk[4, 1] = -u3 * casb1, -u3 * sasb1, -u3 * cb1
                Bk[2, 2], Bk[3, 2], Bk[4, 2] = cacb0, sacb0, -sb0
    return X, A, B


@njit
def _hessians(states, controls, lam_next, tau, w, wtau, wtau2):
    """:meth:`Discretisation.lagrangian_hessians` on K problems (K, M, 8, 8): with the
    position multipliers c = lam_{k+1}[2:5] and e_.. = c . d_.. on each Simpson point,
    the sums s_p = sum_j w_j tau_j^p e_j (p = 0, 1, 2) fill the (angle, rate) blocks
    (times u3) and the u3 column (p = 0, 1; d_a, d_b)."""
    K, M = controls.shape[0], controls.shape[1]
    H = np.zeros((K, M, 8, 8))
    for q in range(K):
        for k in range(M):
            alpha, beta = states[q, k, 0], states[q, k, 1]
            u1, u2, u3 = controls[q, k, 0], controls[q, k, 1], controls[q, k, 2]
            cx, cy, cz = lam_next[q, k, 2], lam_next[q, k, 3], lam_next[q, k, 4]
            aa0 = ab0 = bb0 = a0 = b0 = 0.0          # sums weighted by w
            aa1 = ab1 = bb1 = a1 = b1 = 0.0          # by w tau
            aa2 = ab2 = bb2 = 0.0                    # by w tau^2
            for j in range(tau.shape[0]):
                a = alpha + tau[j] * u1
                b = beta + tau[j] * u2
                ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
                e_aa = -cx * ca * cb - cy * sa * cb               # c . d_aa
                e_ab = cx * sa * sb - cy * ca * sb                # c . d_ab
                e_bb = -cx * ca * cb - cy * sa * cb + cz * sb     # c . d_bb
                e_a = -cx * sa * cb + cy * ca * cb                # c . d_a
                e_b = -cx * ca * sb - cy * sa * sb - cz * cb      # c . d_b
                w0, w1, w2 = w[j], wtau[j], wtau2[j]
                aa0 += w0 * e_aa
                ab0 += w0 * e_ab
                bb0 += w0 * e_bb
                a0 += w0 * e_a
                b0 += w0 * e_b
                aa1 += w1 * e_aa
                ab1 += w1 * e_ab
                bb1 += w1 * e_bb
                a1 += w1 * e_a
                b1 += w1 * e_b
                aa2 += w2 * e_aa
                ab2 += w2 * e_ab
                bb2 += w2 * e_bb
            Hk = H[q, k]                 # variables (a, b, x, y, z, u1, u2, u3)
            Hk[0, 0] = u3 * aa0
            Hk[0, 1] = Hk[1, 0] = u3 * ab0
            Hk[1, 1] = u3 * bb0
            Hk[0, 5] = Hk[5, 0] = u3 * aa1
            Hk[0, 6] = Hk[6, 0] = u3 * ab1
            Hk[1, 5] = Hk[5, 1] = u3 * ab1
            Hk[1, 6] = Hk[6, 1] = u3 * bb1
            Hk[5, 5] = u3 * aa2
            Hk[5, 6] = Hk[6, 5] = u3 * ab2
            Hk[6, 6] = u3 * bb2
            Hk[0, 7] = Hk[7, 0] = a0
            Hk[1, 7] = Hk[7, 1] = b0
            Hk[5, 7] = Hk[7, 5] = a1
            Hk[6, 7] = Hk[7, 6] = b1
    return H
