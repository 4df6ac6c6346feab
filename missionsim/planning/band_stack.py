"""K banded QPs of DPIP: one compiled kernel a problem, run in a compiled loop over them.

The QP of one SQP step in node-angle variables (:mod:`missionsim.planning.banded`) has a
band Hessian H_k (upper bandwidth 5) and four dense constraint rows J_k. Each problem
("lane") is factorised and solved by its own compiled band kernels (:mod:`missionsim.
jit`): a banded Cholesky in LAPACK dpbtf2's column-by-column order, and where H is not
positive definite (as it is wherever the costates bend the path: the KKT matrix may
still have the inertia of a convex QP) a banded LU with partial pivoting in dgbtf2's
order, then H^-1 J', the 4x4 Schur complement S = J H^-1 J' and its inverse.
:func:`inertia_right` decides from Haynsworth's inertia formula whether each QP is
convex on its constraints' null space (as ``banded.factor`` does for one problem), with
H's count from the single routine's compiled stage recursion (``banded._stage_count``).
No arithmetic is shared between lanes, so a problem gets the same bits in any batch.

The lane kernels (``_factor_lane``, ``_solve_lane``, ``_inertia_lane``, ...) are called
from other compiled loops (``missionsim.planning.lane_qp``: a whole active-set QP a
lane); the batched functions here (``factor``, ``solve``, ``inertia_right``, ``fix``,
``matvec``, ``negative_counts``) run them over K problems in one compiled loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from missionsim.jit import njit
from missionsim.planning import banded
from missionsim.planning.banded import (
    BAND,
    _block_index,
    _stage_count,
    negative_eigenvalues,
    stage_counts,
)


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


# ---- one lane's band kernels (compiled) --------------------------------------------
#: the LU's upper bandwidth after row interchanges (kl + ku), as LAPACK's dgbtrf
KV = 2 * BAND


@njit
def _fix_lane(ab, fixed):
    """``banded.fix_variables`` of one band: the variables ``fixed`` (n,) bool get the
    identity's rows and columns."""
    out = ab.copy()
    n = ab.shape[1]
    for c in range(n):
        if fixed[c]:
            for off in range(1, BAND + 1):
                out[BAND - off, c] = 0.0                 # H[c - off, c]
                if c + off < n:
                    out[BAND - off, c + off] = 0.0       # H[c, c + off]
            out[BAND, c] = 1.0
    return out


@njit
def _matvec_lane(ab, x):
    """H x for one band (upper storage), in dsbmv's order (column by column)."""
    n = ab.shape[1]
    y = np.zeros(n)
    for j in range(n):
        t1, t2 = x[j], 0.0
        for i in range(max(0, j - BAND), j):
            a = ab[BAND + i - j, j]
            y[i] += t1 * a
            t2 += a * x[i]
        y[j] += t1 * ab[BAND, j] + t2
    return y


@njit
def _cholesky(ab):
    """Banded Cholesky H = U'U (upper storage), dpbtf2's column-by-column order: (U,
    whether H is positive definite; False at the first non-positive pivot)."""
    n = ab.shape[1]
    c = ab.copy()
    for j in range(n):
        ajj = c[BAND, j]
        if ajj <= 0.0:
            return c, False
        ajj = math.sqrt(ajj)
        c[BAND, j] = ajj
        kn = min(BAND, n - 1 - j)
        r = 1.0 / ajj
        for t in range(1, kn + 1):
            c[BAND - t, j + t] *= r
        for q in range(1, kn + 1):            # the trailing block minus row j's outer product
            xq = c[BAND - q, j + q]
            for p in range(1, q + 1):
                c[BAND + p - q, j + q] -= c[BAND - p, j + p] * xq
    return c, True


@njit
def _lu(ab):
    """Banded LU with partial pivoting (dgbtf2's algorithm, kl = ku = BAND) of the
    symmetric band ``ab``: (lu (3 BAND + 1, n) in LAPACK's band layout, pivots (n,),
    singular: a zero or non-finite pivot)."""
    n = ab.shape[1]
    lu = np.zeros((KV + BAND + 1, n))
    for j in range(n):
        for i in range(max(0, j - BAND), min(n, j + BAND + 1)):
            lu[KV + i - j, j] = ab[BAND + i - j, j] if i <= j else ab[BAND + j - i, i]
    piv = np.empty(n, np.int64)
    ju = 0
    for j in range(n):
        km = min(BAND, n - 1 - j)
        p, amax = 0, abs(lu[KV, j])
        for t in range(1, km + 1):
            v = abs(lu[KV + t, j])
            if v > amax:
                p, amax = t, v
        piv[j] = j + p
        if lu[KV + p, j] == 0.0:
            continue
        ju = max(ju, min(j + BAND + p, n - 1))
        if p:
            for c in range(j, ju + 1):
                a = lu[KV + j - c, c]
                lu[KV + j - c, c] = lu[KV + j + p - c, c]
                lu[KV + j + p - c, c] = a
        if km:
            r = 1.0 / lu[KV, j]
            for t in range(1, km + 1):
                lu[KV + t, j] *= r
            for c in range(j + 1, ju + 1):
                u = lu[KV + j - c, c]
                if u != 0.0:
                    for t in range(1, km + 1):
                        lu[KV + j + t - c, c] -= lu[KV + t, j] * u
    singular = False
    for j in range(n):
        d = lu[KV, j]
        if d == 0.0 or not math.isfinite(d):
            singular = True
    return lu, piv, singular


@njit
def _h_solve_lane(kind, chol, lu, piv, rhs):
    """H^-1 rhs (n, R) by the Cholesky factor (``kind`` 0) or the LU (1)."""
    n, R = rhs.shape
    x = rhs.copy()
    if kind == 0:
        for j in range(n):                      # U' y = rhs
            for r in range(R):
                s = x[j, r]
                for t in range(max(0, j - BAND), j):
                    s -= chol[BAND + t - j, j] * x[t, r]
                x[j, r] = s / chol[BAND, j]
        for j in range(n - 1, -1, -1):          # U x = y
            for r in range(R):
                s = x[j, r]
                for t in range(j + 1, min(n, j + BAND + 1)):
                    s -= chol[BAND + j - t, t] * x[t, r]
                x[j, r] = s / chol[BAND, j]
        return x
    for j in range(n):                          # L y = P rhs
        km = min(BAND, n - 1 - j)
        p = piv[j]
        for r in range(R):
            if p != j:
                x[j, r], x[p, r] = x[p, r], x[j, r]
            for t in range(1, km + 1):
                x[j + t, r] -= lu[KV + t, j] * x[j, r]
    for j in range(n - 1, -1, -1):              # U x = y
        for r in range(R):
            x[j, r] /= lu[KV, j]
            for i in range(max(0, j - KV), j):
                x[i, r] -= lu[KV + i - j, j] * x[j, r]
    return x


@njit
def _inverse(S):
    """S^-1 by Gauss-Jordan elimination with partial pivoting: (inverse, invertible;
    False at an exactly zero pivot, as LAPACK's dgesv)."""
    m = S.shape[0]
    a = S.copy()
    inv = np.eye(m)
    for j in range(m):
        p, amax = j, abs(a[j, j])
        for i in range(j + 1, m):
            if abs(a[i, j]) > amax:
                p, amax = i, abs(a[i, j])
        if a[p, j] == 0.0:
            return np.eye(m), False
        for c in range(m):
            a[j, c], a[p, c] = a[p, c], a[j, c]
            inv[j, c], inv[p, c] = inv[p, c], inv[j, c]
        r = 1.0 / a[j, j]
        for c in range(m):
            a[j, c] *= r
            inv[j, c] *= r
        for i in range(m):
            f = a[i, j]
            if i != j and f != 0.0:
                for c in range(m):
                    a[i, c] -= f * a[j, c]
                    inv[i, c] -= f * inv[j, c]
    return inv, True


@njit
def _factor_lane(ab, J, indefinite):
    """One problem's factors: (kind, chol, lu, piv, YJ, S, S_inv, pd, singular).
    ``kind`` 0: Cholesky (H positive definite); 1: banded LU (H not positive definite,
    ``indefinite``); 2: neither (not solvable here). YJ = H^-1 J' (n, c), S = J YJ and
    its inverse (the identity where singular: H's LU or S singular, or not finite)."""
    n, c = ab.shape[1], J.shape[0]
    chol, pd = _cholesky(ab)
    lu, piv = np.zeros((1, 1)), np.zeros(1, np.int64)
    singular = False
    kind = 0 if pd else (1 if indefinite else 2)
    if kind == 2:
        return kind, chol, lu, piv, np.zeros((n, c)), np.eye(c), np.eye(c), pd, singular
    if kind == 1:
        lu, piv, singular = _lu(ab)
        if singular:    # a zero or non-finite pivot: no solve (LAPACK's would be inf/NaN)
            return kind, chol, lu, piv, np.full((n, c), np.nan), np.eye(c), np.eye(c), pd, True
    YJ = _h_solve_lane(kind, chol, lu, piv, np.ascontiguousarray(J.T))
    S = np.zeros((c, c))
    finite = True
    for a in range(c):
        for b in range(c):
            s = 0.0
            for i in range(n):
                s += J[a, i] * YJ[i, b]
            S[a, b] = s
            finite &= math.isfinite(s)
    singular |= not finite
    if singular:
        return kind, chol, lu, piv, YJ, np.eye(c), np.eye(c), pd, singular
    S_inv, invertible = _inverse(S)
    return kind, chol, lu, piv, YJ, S, S_inv, pd, not invertible


@njit
def _solve_lane(kind, chol, lu, piv, J, YJ, S_inv, g, psi):
    """v, nu of min 1/2 v'Hv + g'v s.t. J v + psi = 0 (``banded.solve``: nu = S^-1
    (psi - J H^-1 g), v = -H^-1 g - H^-1 J' nu)."""
    n, c = YJ.shape
    yg = _h_solve_lane(kind, chol, lu, piv, g.reshape(n, 1))[:, 0]
    r = psi.copy()
    for a in range(c):
        s = 0.0
        for i in range(n):
            s += J[a, i] * yg[i]
        r[a] -= s
    nu = S_inv @ r
    v = -yg - YJ @ nu
    return v, nu


@njit
def _negative_count(ab, limit):
    """``banded._stage_count`` of a band of DPIP's stage pattern (its O_j's last rows
    zero, no coupling of v_{j-1} with v_{j+1}): H's non-positive eigenvalues (some
    count above ``limit`` once it exceeds it); -1 for a band outside the pattern."""
    n = ab.shape[1]
    M = n // 3
    for j in range(2, M):       # banded.off_pattern
        if ab[0, 3 * j] != 0.0 or ab[1, 3 * j] != 0.0 or ab[0, 3 * j + 1] != 0.0:
            return -1
    blocks = np.zeros((M, 18))
    for j in range(M):
        for p in range(3):
            for q in range(3):
                lo, hi = min(p, q), max(p, q)
                blocks[j, 3 * p + q] = ab[BAND + lo - hi, 3 * j + hi]
                if j:           # O_j[p, q] = H[3(j-1) + p, 3j + q]
                    blocks[j, 9 + 3 * p + q] = ab[BAND - 3 + p - q, 3 * j + q]
        if blocks[j, 15] != 0.0 or blocks[j, 16] != 0.0 or blocks[j, 17] != 0.0:
            return -1
    return _stage_count(blocks, limit)


@njit
def _inertia_lane(pd, kind, singular, YJ, S, ab, known):
    """Whether the QP's KKT matrix has the inertia of a strictly convex QP, by
    Haynsworth (:func:`inertia_right`) for one problem: 1 right, 0 wrong, -1 unknown
    here (H's count needed, for a band outside DPIP's stage pattern: a compiled caller
    takes it as wrong, which sends the QP to the single solve's routine)."""
    if singular or (not pd and kind != 1):
        return 0
    if pd:
        return 1
    finite = np.isfinite(YJ).all()
    if known:
        return int(finite)
    c = S.shape[0]
    w = np.linalg.eigvalsh(0.5 * (S + S.T))
    pos = 0
    for x in w:
        pos += x > 0.0
    neg = _negative_count(ab, float(c - pos))
    if neg < 0:
        return -1
    return int(neg + pos == c and finite)


# ---- the batched API (K problems; a compiled loop over them) ------------------------
def matvec(ab: np.ndarray, x: np.ndarray) -> np.ndarray:
    """H_k x_k for every problem (x (K, n))."""
    x = np.asarray(x, float)
    return np.array([_matvec_lane(a, v) for a, v in zip(ab, x, strict=True)]).reshape(x.shape)


def fix(ab: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """``banded.fix_variables`` for K problems: the variables ``fixed`` (K, n) bool get
    the identity's rows and columns."""
    return np.array([_fix_lane(a, f) for a, f in zip(ab, fixed, strict=True)]).reshape(ab.shape)


@dataclass
class Factor:
    """The factors of the K problems: ``kind`` (K,) 0 Cholesky (``chol``), 1 banded LU
    (``lu``, ``piv``), 2 neither (H not positive definite, factorised without
    ``indefinite``); H^-1 J' (K, n, c) and the Schur complements S = J H^-1 J' and their
    inverses. ``pd``: H_k positive definite; ``singular``: H_k (LU) or S_k singular;
    ``ok``: solvable."""

    kind: np.ndarray
    chol: np.ndarray
    lu: np.ndarray
    piv: np.ndarray
    J: np.ndarray
    YJ: np.ndarray
    S: np.ndarray
    S_inv: np.ndarray
    pd: np.ndarray
    singular: np.ndarray

    @property
    def lu_lanes(self) -> np.ndarray:
        return np.flatnonzero(self.kind == 1)

    @property
    def ok(self) -> np.ndarray:
        return (self.kind < 2) & ~self.singular


@njit
def _factor_all(ab, J, indefinite):
    K, _, n = ab.shape
    c = J.shape[1]
    kind = np.empty(K, np.int64)
    chol = np.zeros((K, BAND + 1, n))
    lu = np.zeros((K, KV + BAND + 1, n))
    piv = np.zeros((K, n), np.int64)
    YJ = np.empty((K, n, c))
    S = np.empty((K, c, c))
    S_inv = np.empty((K, c, c))
    pd = np.empty(K, np.bool_)
    singular = np.empty(K, np.bool_)
    for k in range(K):
        kd, ch, l, p, y, s, si, pdk, sg = _factor_lane(ab[k], J[k], indefinite)
        kind[k], pd[k], singular[k] = kd, pdk, sg
        chol[k], YJ[k], S[k], S_inv[k] = ch, y, s, si
        if kd == 1:
            lu[k], piv[k] = l, p
    return kind, chol, lu, piv, YJ, S, S_inv, pd, singular


def factor(ab: np.ndarray, J: np.ndarray, indefinite: bool = False) -> Factor:
    """Factorise K problems (bands ``ab`` (K, BAND+1, n), rows ``J`` (K, c, n)).

    Banded Cholesky of each; with ``indefinite`` a problem whose H is not positive
    definite gets a banded LU, which solves it whatever H's inertia: the caller decides
    with :func:`inertia_right` whether the solution is a minimiser. Without it such a
    problem is flagged (``pd`` false, not ``ok``).
    """
    J = np.ascontiguousarray(J, float)
    kind, chol, lu, piv, YJ, S, S_inv, pd, singular = _factor_all(
        np.ascontiguousarray(ab, float), J, bool(indefinite))
    return Factor(kind, chol, lu, piv, J, YJ, S, S_inv, pd, singular)


@njit
def _solve_all(kind, singular, chol, lu, piv, J, YJ, S_inv, g, psi):
    v = np.zeros_like(g)
    nu = np.zeros_like(psi)
    for k in range(len(g)):
        if kind[k] == 0 or (kind[k] == 1 and not singular[k]):
            v[k], nu[k] = _solve_lane(kind[k], chol[k], lu[k], piv[k], J[k], YJ[k],
                                      S_inv[k], g[k], psi[k])
    return v, nu


def solve(fac: Factor, g: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """v (K, n), nu (K, c) of min 1/2 v'H_k v + g_k'v s.t. J_k v + psi_k = 0 for every
    problem (``banded.solve``: nu = S^-1 (psi - J H^-1 g), v = -H^-1 g - H^-1 J' nu);
    zeros for a problem of ``kind`` 2 or with a singular LU."""
    return _solve_all(fac.kind, fac.singular, fac.chol, fac.lu, fac.piv, fac.J, fac.YJ, fac.S_inv,
                      np.ascontiguousarray(g, float), np.ascontiguousarray(psi, float))


@njit
def _inertia_all(kind, YJ, S, pd, singular, ab, known):
    out = np.empty(len(ab), np.int64)
    for k in range(len(ab)):
        out[k] = _inertia_lane(pd[k], kind[k], singular[k], YJ[k], S[k], ab[k], known[k])
    return out


def inertia_right(fac: Factor, ab: np.ndarray, known: np.ndarray | None = None) -> np.ndarray:
    """Whether each QP's KKT matrix has the inertia of a strictly convex QP (K,) (H
    positive definite on J's null space): by Haynsworth, inertia(KKT) = inertia(H) +
    inertia(-S), and the KKT matrix has n positive and c negative eigenvalues iff
    H's non-positive eigenvalues and S's positive ones add up to c (``banded.factor``'s
    check). H's count is the single routine's (``banded._stage_count``: the block
    pivots of the stage-wise LDL^T, O(N), stopping once it exceeds c - pos), run per
    problem, so a verdict never depends on the batch; it is needed only for the
    problems factorised by LU. A positive definite H passes, and so does a problem of
    ``known`` (K,) bool (its inertia known right by the caller) whose factors are not
    singular and finite. A band outside DPIP's stage pattern (never DPIP's) gets the
    single routine's verdict (``banded.factor`` with its inertia check)."""
    K = len(ab)
    known = np.zeros(K, bool) if known is None else np.ascontiguousarray(known, bool)
    code = _inertia_all(fac.kind, fac.YJ, fac.S, fac.pd, fac.singular,
                        np.ascontiguousarray(ab, float), known)
    for k in np.flatnonzero(code < 0):
        try:
            banded.factor(ab[k], fac.J[k], ab.shape[2] // 3, check_inertia=True)
            code[k] = 1
        except banded.InertiaError:
            code[k] = 0
    return code > 0


def negative_counts(ab: np.ndarray, limit) -> np.ndarray:
    """``banded.negative_eigenvalues(ab[k], M, limit[k])`` for each of K bands (K,;
    ``limit`` a number or one a band): the
    stage blocks of all K gathered by one fancy index, then the single routine's
    compiled recursion over the lanes (``banded.stage_counts``: ``banded._stage_count``
    per problem, so the same count); a band outside DPIP's stage pattern goes
    to ``negative_eigenvalues`` itself."""
    K, _, n = ab.shape
    M = n // 3
    rows, cols = _block_index(M)
    blocks = ab[:, rows, cols]                                   # (K, M, 18)
    wide = ab[:, 0, 6::3].any(axis=1) | ab[:, 1, 6::3].any(axis=1) | \
        ab[:, 0, 7::3].any(axis=1)                               # banded.off_pattern
    stage = ~wide & ~blocks[:, :, 15:].any(axis=(1, 2))
    out = np.empty(K, int)
    limits = np.broadcast_to(np.asarray(limit, float), (K,))
    out[stage] = stage_counts(blocks[stage], np.ascontiguousarray(limits[stage]))
    for k in np.flatnonzero(~stage):
        out[k] = negative_eigenvalues(ab[k], M, limit=limits[k])
    return out


class LaneLayout:
    """``banded.Layout``'s maps for K problems of M stages, each with its own interval
    h_k (the tf of one instant's steps differ: 1, 2 or 3 s by the integration-time
    rule), so that problems of every tf share one batched QP. The band's index maps
    depend on M only (``base``, any layout of M stages); T_k, the gradient and the
    control maps use each problem's 1 / h_k, the single layout's arithmetic per
    problem (``rows`` gives the maps of a subset)."""

    def __init__(self, base, h: np.ndarray, T: np.ndarray | None = None):
        self.base, self.M, self.n = base, base.M, base.n
        self.d_rows, self.d_cols, self.d_src = base.d_rows, base.d_cols, base.d_src
        self.o_rows, self.o_cols, self.o_src = base.o_rows, base.o_cols, base.o_src
        self.h = np.asarray(h, float)
        self.inv_h = 1.0 / self.h
        if T is None:   # banded.Layout.T per problem
            T = np.zeros((len(self.h), 5, 6))
            T[:, 0, 0] = T[:, 1, 1] = T[:, 4, 5] = 1.0
            T[:, 2, 0], T[:, 2, 3] = -1.0 / self.h, 1.0 / self.h
            T[:, 3, 1], T[:, 3, 4] = -1.0 / self.h, 1.0 / self.h
        self.T = T

    def rows(self, idx) -> LaneLayout:
        return LaneLayout(self.base, self.h[idx], self.T[idx])

    def stage_blocks(self, h5: np.ndarray) -> np.ndarray:
        """E_k = T_k' h5_k T_k (K, M, 6, 6)."""
        T = self.T[:, None]
        return np.swapaxes(T, -1, -2) @ h5 @ T

    def constraint_rows(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """J_k (K, 4, 3M), as ``banded.Layout.constraint_rows``."""
        M = self.M
        C = np.concatenate([A[..., 2:5, 0:2], B[..., 2:5, :]], axis=-1)  # (K, M, 3, 5)
        JB = C @ self.T[:, None]                                        # (K, M, 3, 6)
        Jp = JB[..., 3:].copy()
        Jp[..., :-1, :, :] += JB[..., 1:, :, :3]
        J = np.zeros((len(A), 4, 3 * M))
        J[:, 1:, :] = np.swapaxes(Jp, -3, -2).reshape(len(A), 3, 3 * M)
        J[:, 0, 3 * (M - 1) + 1] = 1.0
        return J

    def gradient(self, b: np.ndarray) -> np.ndarray:
        """g_k (K, 3M) of the linear terms b_k (K, M, 3) (``banded.node_gradients``)."""
        return banded.node_gradients(np.ascontiguousarray(b, float), self.h)

    def controls(self, v: np.ndarray) -> np.ndarray:
        """du_k (K, M, 3) from v_k (K, 3M) (``banded.node_controls_many``)."""
        return banded.node_controls_many(
            np.ascontiguousarray(np.asarray(v, float).reshape(len(v), -1)), self.h)
