"""DPIP's banded QP kernels, compiled, one problem a call.

The QP of one SQP step in node-angle variables (:mod:`missionsim.planning.banded`) has a
band Hessian H (upper bandwidth 5) and four dense constraint rows J. It is factorised
and solved by compiled band kernels (:mod:`missionsim.jit`): a banded Cholesky in
LAPACK dpbtf2's column-by-column order, and where H is not positive definite (as it is
wherever the costates bend the path: the KKT matrix may still have the inertia of a
convex QP) a banded LU with partial pivoting in dgbtf2's order, then H^-1 J', the 4x4
Schur complement S = J H^-1 J' and its inverse. :func:`_inertia_lane` decides from
Haynsworth's inertia formula whether the QP is convex on its constraints' null space,
with H's count from the stage recursion of :mod:`banded` (``banded._stage_count``).

They are called from the compiled QP solvers: the active set of one lane
(:mod:`missionsim.planning.lane_qp`), the interior point
(:mod:`missionsim.planning.interior_point`), and through them both ``plan`` and
``plan_many``'s compiled SQP (:mod:`missionsim.planning.lane_sqp`).
"""

from __future__ import annotations

import math

import numpy as np

from missionsim.jit import njit
from missionsim.planning.banded import BAND, _stage_count

# ---- one lane's band kernels (compiled) --------------------------------------------
#: the LU's upper bandwidth after row interchanges (kl + ku), as LAPACK's dgbtrf
KV = 2 * BAND


@njit
def fix_variables(ab, fixed):
    """H's band with the rows and columns of the variables ``fixed`` (n,) bool replaced
    by the identity's: the Hessian of the QP in which those variables are held at given
    values (moved to the right-hand side, as ``lane_qp.active_set_lane`` holds them)."""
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
    """Whether the QP's KKT matrix has the inertia of a strictly convex QP (H positive
    definite on J's null space): by Haynsworth, inertia(KKT) = inertia(H) +
    inertia(-S), so the KKT matrix has n positive and c negative eigenvalues iff H's
    non-positive eigenvalues (the stage recursion's block pivots, O(N), stopping once
    above c - pos) and S's positive ones add up to c. 1 right, 0 wrong, -1 unknown here
    (a band outside DPIP's stage pattern, never DPIP's: the callers take it as wrong).
    A positive definite H passes, and so does a QP ``known`` right (its inertia
    certified by the caller) whose factors are finite."""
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
