"""K banded QPs of DPIP as one band matrix: each factorisation and solve one LAPACK call.

The QP of one SQP step in node-angle variables (:mod:`missionsim.planning.banded`) has a
band Hessian H_k (upper bandwidth 5) and four dense constraint rows J_k. The K problems'
Hessians, laid end to end along the diagonal, form one band matrix of the same bandwidth
with no coupling between problems (each band's first columns hold zeros above the
diagonal), so LAPACK's banded Cholesky (dpbtrf) of the stack *is* the K problems'
factorisations, computed in one call, and dpbtrs / dsbmv solve and multiply all K at
once. For kd = 5 LAPACK runs its unblocked column-by-column code, so each problem's
factor has the same bits as when factorised alone (``banded.factor``).

A problem whose H is not positive definite is found from dpbtrf's ``info`` (the first
non-positive leading minor lies in that problem's block); its block is replaced by the
identity and the stack factorised again, and the caller treats the problem by the
single-problem routine (``banded.factor``: the LU with the inertia check).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import blas, lapack

from missionsim.planning.banded import BAND


def bands(layout, E: np.ndarray) -> np.ndarray:
    """``banded.Layout.hessian_band`` for K problems: (K, BAND+1, 3M) from E (K, M, 6, 6)."""
    K = len(E)
    D = E[:, :, 3:, 3:].copy()
    D[:, :-1] += E[:, 1:, :3, :3]
    ab = np.zeros((K, BAND + 1, layout.n))
    j, p, q = layout.d_src.T
    ab[:, layout.d_rows, layout.d_cols] = D[:, j, p, q]
    j, p, q = layout.o_src.T
    ab[:, layout.o_rows, layout.o_cols] = E[:, j, p, q + 3]
    return ab


def stacked(ab: np.ndarray) -> np.ndarray:
    """(BAND+1, K n) band storage of the K problems end to end."""
    return np.ascontiguousarray(np.swapaxes(ab, 0, 1).reshape(ab.shape[1], -1))


def matvec(ab: np.ndarray, x: np.ndarray) -> np.ndarray:
    """H_k x_k for every problem (x (K, n)), one dsbmv of the stack."""
    K, n = x.shape
    return blas.dsbmv(BAND, 1.0, stacked(ab), x.reshape(-1), lower=0).reshape(K, n)


def fix(ab: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """``banded.fix_variables`` for K problems: the variables ``fixed`` (K, n) bool get
    the identity's rows and columns."""
    out = ab.copy()
    k, c = np.nonzero(fixed)
    n = ab.shape[2]
    for off in range(1, BAND + 1):
        out[k, BAND - off, c] = 0.0                  # H[j - off, j]
        right = c + off
        ok = right < n
        out[k[ok], BAND - off, right[ok]] = 0.0      # H[j, j + off]
    out[k, BAND, c] = 1.0
    return out


@dataclass
class Factor:
    """The Cholesky factors of the K problems (``chol``, stacked), H^-1 J' (K, n, c) and
    the Schur complements' inverses; ``pd``: H_k positive definite (else its block is the
    identity's and the problem must be solved otherwise); ``singular``: S_k singular."""

    chol: np.ndarray
    J: np.ndarray
    YJ: np.ndarray
    S_inv: np.ndarray
    pd: np.ndarray
    singular: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        return self.pd & ~self.singular

    def take(self, keep) -> Factor:
        """The factors of the problems ``keep`` (indices)."""
        K = len(self.pd)
        chol = self.chol.reshape(self.chol.shape[0], K, -1)[:, keep]
        return Factor(np.ascontiguousarray(chol.reshape(chol.shape[0], -1)), self.J[keep],
                      self.YJ[keep], self.S_inv[keep], self.pd[keep], self.singular[keep])


def factor(ab: np.ndarray, J: np.ndarray) -> Factor:
    """Factorise K problems (bands ``ab`` (K, BAND+1, n), rows ``J`` (K, c, n))."""
    K, _, n = ab.shape
    pd = np.ones(K, bool)
    parts, first = [], 0
    while first < K:   # the problems before a failed one are factorised: go on after it
        chol, info = lapack.dpbtrf(stacked(ab[first:]), lower=0)
        if info < 0:  # pragma: no cover - LAPACK argument error
            raise np.linalg.LinAlgError(f"dpbtrf: LAPACK info {info}")
        if info == 0:
            parts.append(chol)
            break
        bad = first + (info - 1) // n
        pd[bad] = False
        if bad > first:
            parts.append(chol[:, : (bad - first) * n])
        eye = np.zeros((BAND + 1, n))
        eye[BAND] = 1.0
        parts.append(eye)
        first = bad + 1
    chol = np.ascontiguousarray(np.concatenate(parts, axis=1))
    YJ = _h_solve(chol, np.swapaxes(J, 1, 2))
    S = J @ YJ
    singular = ~np.isfinite(S).all(axis=(1, 2))
    S = np.where(singular[:, None, None], np.eye(S.shape[-1]), S)
    try:
        S_inv = np.linalg.inv(S)
    except np.linalg.LinAlgError:   # an exactly singular Schur complement: flag it
        S_inv = np.empty_like(S)
        for k in range(K):
            try:
                S_inv[k] = np.linalg.inv(S[k])
            except np.linalg.LinAlgError:
                singular[k], S_inv[k] = True, np.eye(S.shape[-1])
    return Factor(chol, J, YJ, S_inv, pd, singular)


def _h_solve(chol: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """H_k^-1 rhs_k for rhs (K, n, R): one dpbtrs of the stack."""
    K, n, R = rhs.shape
    x, info = lapack.dpbtrs(chol, rhs.reshape(K * n, R), lower=0)
    if info != 0:  # pragma: no cover - LAPACK argument error
        raise np.linalg.LinAlgError(f"dpbtrs: LAPACK info {info}")
    return x.reshape(K, n, R)


def solve(fac: Factor, g: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """v (K, n), nu (K, c) of min 1/2 v'H_k v + g_k'v s.t. J_k v + psi_k = 0 for every
    problem (``banded.solve``: nu = S^-1 (psi - J H^-1 g), v = -H^-1 g - H^-1 J' nu)."""
    yg = _h_solve(fac.chol, g[..., None])[..., 0]
    nu = (fac.S_inv @ (psi - (fac.J @ yg[..., None])[..., 0])[..., None])[..., 0]
    v = -yg - (fac.YJ @ nu[..., None])[..., 0]
    return v, nu
