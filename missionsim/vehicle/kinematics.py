"""Kinematics of the Ranger AUV, eq. 5.23 of the thesis.

State ``q = [alpha, beta, x, y, z]`` (heading positive left, pitch positive up, inertial
position in m); control ``u = [u1, u2, u3]`` = heading rate, pitch rate (rad/s),
forward speed (m/s). Motion is along the body's nose only (the non-holonomic
constraints eq. 4.8).
"""

from __future__ import annotations

import numpy as np


def state_derivative(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """dq/dt of eq. 5.23; ``q`` (..., 5), ``u`` (..., 3), broadcasting over leading axes."""
    alpha, beta = q[..., 0], q[..., 1]
    u1, u2, u3 = u[..., 0], u[..., 1], u[..., 2]
    cb = np.cos(beta)
    return np.stack(
        [u1, u2, u3 * np.cos(alpha) * cb, u3 * np.sin(alpha) * cb, -u3 * np.sin(beta)],
        axis=-1,
    )


def state_jacobians(q: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(df/dq, df/du) of eq. 5.23 at one point: shapes (5, 5) and (5, 3)."""
    alpha, beta = float(q[0]), float(q[1])
    u3 = float(u[2])
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    fq = np.zeros((5, 5))
    fq[2, 0], fq[2, 1] = -u3 * sa * cb, -u3 * ca * sb
    fq[3, 0], fq[3, 1] = u3 * ca * cb, -u3 * sa * sb
    fq[4, 1] = -u3 * cb
    fu = np.zeros((5, 3))
    fu[0, 0] = 1.0
    fu[1, 1] = 1.0
    fu[2, 2], fu[3, 2], fu[4, 2] = ca * cb, sa * cb, -sb
    return fq, fu
