"""Batched block LDL^T of DPIP's banded QP: K problems factorised and solved at once.

The QP of one SQP step in node-angle variables (:mod:`missionsim.planning.banded`) is
min 1/2 v'Hv + g'v s.t. J v + psi = 0, with H block tridiagonal: diagonal blocks D_j and
coupling blocks O_j = H[v_{j-1}, v_j] (3x3, j = 0 .. M-1). Eliminating v_0, v_1, ... in
turn is the forward dynamic-programming (Riccati) recursion

    P_0 = D_0,   G_j = P_{j-1}^-1 O_j,   P_j = D_j - O_j' G_j,

so H = L diag(P_j) L' with L's sub-diagonal blocks O_j' P_{j-1}^-1 (the same recursion as
``banded.block_pivots``). Here every array carries a leading problem axis K and the loop
runs over the M stages only: one batched 3x3 product, inverse and determinant per stage
for all K problems. The inertia comes with it: by Sylvester's law H has as many
non-positive eigenvalues as the pivots P_j together, and by Haynsworth the KKT matrix has
the inertia of a strictly convex QP iff that count plus the positive eigenvalues of the
Schur complement S = J H^-1 J' equals the number of constraint rows.

A pivot is numerically singular when |det P_j| <= 1e-12 of its Hadamard bound (the
criterion of ``banded.block_pivots``); such a problem is flagged (``Factor.bad``) and left
to the caller, who solves it by the single-problem banded path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SINGULAR = 1e-12


@dataclass
class Factor:
    """The factors of K problems' KKT systems: pivot inverses, elimination blocks,
    H^-1 J', the Schur complement's inverse; ``bad`` marks problems whose recursion broke
    down (singular pivot or Schur complement) and ``negative`` counts H's non-positive
    eigenvalues, ``positive`` S's positive ones."""

    Pinv: np.ndarray      # (K, M, 3, 3)
    G: np.ndarray         # (K, M, 3, 3), G[:, 0] unused
    J: np.ndarray         # (K, c, 3M)
    YJ: np.ndarray        # (K, 3M, c)
    S_inv: np.ndarray     # (K, c, c)
    bad: np.ndarray       # (K,) bool
    negative: np.ndarray  # (K,) int
    positive: np.ndarray  # (K,) int
    positive_definite: np.ndarray  # (K,) bool: H itself (every pivot)

    @property
    def convex(self) -> np.ndarray:
        """Problems whose KKT matrix has the inertia of a strictly convex QP."""
        return ~self.bad & (self.negative + self.positive == self.J.shape[1])

    def take(self, keep: np.ndarray) -> Factor:
        return Factor(*(getattr(self, f)[keep] for f in (
            "Pinv", "G", "J", "YJ", "S_inv", "bad", "negative", "positive",
            "positive_definite")))


def blocks(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D, O) (K, M, 3, 3) of H = sum of the stage blocks E_k (K, M, 6, 6) over
    (v_{k-1}, v_k) (``banded.Layout.stage_blocks``; stage 0 has no v_{-1})."""
    D = E[:, :, 3:, 3:].copy()
    D[:, :-1] += E[:, 1:, :3, :3]
    O = np.zeros_like(D)
    O[:, 1:] = E[:, 1:, :3, 3:]
    return D, O


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x for stacks of 3x3 blocks and 3-vectors (broadcast products: for many tiny
    matrices this is far cheaper than stacked ``@``)."""
    return (A * x[..., None, :]).sum(axis=-1)


def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A B for stacks of small matrices (broadcast products, as :func:`_mv`)."""
    return (A[..., :, :, None] * B[..., None, :, :]).sum(axis=-2)


def matvec(D: np.ndarray, O: np.ndarray, x: np.ndarray) -> np.ndarray:
    """H x for x (K, 3M) (no loop: y_j = D_j x_j + O_j' x_{j-1} + O_{j+1} x_{j+1})."""
    K, M = D.shape[:2]
    X = x.reshape(K, M, 3)
    y = _mv(D, X)
    y[:, 1:] += _mv(np.swapaxes(O[:, 1:], -1, -2), X[:, :-1])
    y[:, :-1] += _mv(O[:, 1:], X[:, 1:])
    return y.reshape(K, 3 * M)


def _hadamard_ok(P: np.ndarray, det: np.ndarray) -> np.ndarray:
    bound = np.sqrt((P * P).sum(axis=-2)).prod(axis=-1)
    return np.isfinite(det) & (np.abs(det) > SINGULAR * bound)


def factor(D: np.ndarray, O: np.ndarray, J: np.ndarray) -> Factor:
    """Factorise K problems (blocks ``D``, ``O``; constraint rows ``J`` (K, c, 3M))."""
    K, M = D.shape[:2]
    eye = np.eye(3)
    P = np.empty_like(D)
    Pinv = np.empty_like(D)
    G = np.zeros_like(D)
    bad = np.zeros(K, bool)
    Ot = np.swapaxes(O, -1, -2)
    for j in range(M):
        if j == 0:
            pj = D[:, 0]
        else:
            gj = _mm(Pinv[:, j - 1], O[:, j])
            G[:, j] = gj
            pj = D[:, j] - _mm(Ot[:, j], gj)
        P[:, j] = pj
        try:
            Pinv[:, j] = np.linalg.inv(pj)
        except np.linalg.LinAlgError:   # an exactly singular pivot: flag it, go on
            ok = np.abs(np.linalg.det(pj)) > 0.0
            bad |= ~ok
            Pinv[:, j] = np.linalg.inv(np.where(ok[:, None, None], pj, eye))
    det_all = np.linalg.det(P)
    bad |= ~_hadamard_ok(P, det_all).all(axis=1)
    negative = np.zeros(K, int)
    # a pivot with positive leading minors is positive definite (Sylvester's criterion):
    # only the problems with another pivot need its eigenvalues counted
    a, b, e = P[..., 0, 0], P[..., 0, 1], P[..., 1, 1]
    pd = (a > 0.0) & (a * e - b * b > 0.0) & (det_all > 0.0)
    odd = ~pd.all(axis=1)
    if odd.any():
        Po = P[odd]
        negative[odd] = np.sum(np.linalg.eigvalsh(0.5 * (Po + np.swapaxes(Po, -1, -2)))
                               <= 0.0, axis=(1, 2))
    YJ = _h_solve(Pinv, G, np.swapaxes(J, -1, -2))
    S = J @ YJ
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    eig = np.linalg.eigvalsh(S)
    positive = np.sum(eig > 0.0, axis=1)
    scale = np.max(np.abs(eig), axis=1)
    singular = ~np.isfinite(eig).all(axis=1) | (np.min(np.abs(eig), axis=1)
                                                 <= SINGULAR * scale)
    bad |= singular | ~np.isfinite(YJ).all(axis=(1, 2))
    S = np.where(bad[:, None, None], np.eye(S.shape[-1]), S)
    return Factor(Pinv, G, J, YJ, np.linalg.inv(S), bad, negative, positive, ~odd)


def _h_solve(Pinv: np.ndarray, G: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """H^-1 rhs for rhs (K, 3M, R): forward then backward substitution over the stages."""
    K, M = Pinv.shape[:2]
    R = rhs.shape[-1]
    y = rhs.reshape(K, M, 3, R).copy()
    Gt = np.swapaxes(G, -1, -2)
    for j in range(1, M):
        y[:, j] -= _mm(Gt[:, j], y[:, j - 1])
    x = _mm(Pinv, y)
    for j in range(M - 2, -1, -1):
        x[:, j] -= _mm(G[:, j + 1], x[:, j + 1])
    return x.reshape(K, 3 * M, R)


def solve(fac: Factor, g: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """v (K, 3M) and nu (K, c) of min 1/2 v'Hv + g'v s.t. J v + psi = 0 (as
    ``banded.solve``: H v + g + J' nu = 0, nu = S^-1 (psi - J H^-1 g))."""
    yg = _h_solve(fac.Pinv, fac.G, g[..., None])[..., 0]
    nu = (fac.S_inv @ (psi - (fac.J @ yg[..., None])[..., 0])[..., None])[..., 0]
    v = -yg - (fac.YJ @ nu[..., None])[..., 0]
    return v, nu


def fix(D: np.ndarray, O: np.ndarray, fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The blocks with the variables ``fixed`` (K, 3M) bool replaced by the identity's rows
    and columns (``banded.fix_variables`` in block form)."""
    K, M = D.shape[:2]
    f = fixed.reshape(K, M, 3)
    keep = ~f
    Df = D * (keep[..., :, None] & keep[..., None, :])
    Df = Df + f[..., :, None] * np.eye(3)
    Of = O.copy()
    Of[:, 1:] *= keep[:, :-1, :, None] & keep[:, 1:, None, :]
    return Df, Of
