"""The block-pivot inertia count of a symmetric band matrix (``banded.negative_eigenvalues``)
against trusted counts: exact rational LDL^T (Sylvester) on small matrices, and on
badly conditioned ones the dense count of a well-conditioned matrix they are congruent to.

Why congruence: D H D with D diagonal has H's inertia (Sylvester's law), whatever D's
spread. A dense eigenvalue solver is only normwise backward stable, so on D H D with
entries spread over 1e-12 .. 1e12 it loses the small eigenvalues' signs (measured: the
dense count of the scaled matrix is wrong on about half the cases with D over 1e-5 ..
1e5), while the count of H itself, when |lambda|min >= 1e-6 |lambda|max, is trustworthy.
"""

from fractions import Fraction

import numpy as np
import pytest

from missionsim.planning import band_stack, banded

B = banded.BAND


def _random_band(rng, M, stage_pattern):
    """Upper band storage of a random symmetric matrix of bandwidth 5 (3M rows): the
    3x3 block-tridiagonal stage pattern of DPIP's Hessians, or any bandwidth-5 band."""
    n = 3 * M
    ab = rng.normal(size=(B + 1, n))
    for off in range(1, B + 1):
        ab[B - off, :off] = 0.0             # storage above the matrix
    if stage_pattern:
        ab[0, 6::3] = ab[1, 6::3] = ab[0, 7::3] = 0.0
    ab[B] += rng.uniform(-3.0, 6.0)         # any share of negative eigenvalues
    return ab


def _dense(ab):
    n = ab.shape[1]
    H = np.zeros((n, n))
    for off in range(min(B, n - 1) + 1):
        H[np.arange(n - off), np.arange(off, n)] = ab[B - off, off:]
        H[np.arange(off, n), np.arange(n - off)] = ab[B - off, off:]
    return H


def _congruent(ab, d):
    """D H D in band storage (inertia of H kept)."""
    n = ab.shape[1]
    out = ab.copy()
    for off in range(min(B, n - 1) + 1):
        out[B - off, off:] *= d[: n - off] * d[off:]
    return out


def _exact_negative(H):
    """Negative eigenvalues of the float matrix H, exactly: unpivoted LDL^T in rationals
    (Sylvester's law on D); None at an exactly zero pivot."""
    n = len(H)
    A = [[Fraction(float(x)) for x in row] for row in H]
    neg = 0
    for k in range(n):
        d = A[k][k]
        if d == 0:
            return None
        neg += d < 0
        for i in range(k + 1, min(n, k + B + 1)):
            f = A[i][k] / d
            if f:
                for j in range(k + 1, min(n, k + B + 1)):
                    A[i][j] -= f * A[k][j]
    return neg


@pytest.mark.parametrize("stage_pattern", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_count_is_exact_on_small_band_matrices(seed, stage_pattern):
    rng = np.random.default_rng(100 + seed)
    for _ in range(10):
        M = int(rng.integers(1, 6))
        ab = _random_band(rng, M, stage_pattern)
        exact = _exact_negative(_dense(ab))
        count = banded.negative_eigenvalues(ab, M)
        assert count == exact or count == 3 * M      # 3M: the documented fail safe
        if rng.random() < 0.5:                      # scaling by powers of 2 is exact
            d = 2.0 ** rng.integers(-30, 31, size=3 * M).astype(float)
            assert banded.negative_eigenvalues(_congruent(ab, d), M) in (exact, 3 * M)


@pytest.mark.parametrize("cases", [60, pytest.param(600, marks=pytest.mark.slow)])
@pytest.mark.parametrize("stage_pattern", [True, False])
def test_count_matches_the_inertia_of_a_congruent_well_conditioned_matrix(stage_pattern,
                                                                           cases):
    """Random band matrices, M up to 50, congruently scaled over 10^-k .. 10^k, k 0-6.
    Where the unscaled matrix's inertia is well defined (|lambda|min >= 1e-6
    |lambda|max) the count is exact, or the fail safe (every eigenvalue counted, which
    makes the caller regularise) on a badly scaled one; never fail safe for k <= 2
    (DPIP's Hessians span about 1e4 in scale). Without the wide-block path for bands
    outside the stage pattern, most general bands got a count 1-5 short."""
    rng = np.random.default_rng(7 if stage_pattern else 8)
    checked = exact_hits = 0
    for _ in range(cases):
        M = int(rng.integers(1, 51))
        n = 3 * M
        ab = _random_band(rng, M, stage_pattern)
        ev = np.linalg.eigvalsh(_dense(ab))
        if np.abs(ev).min() < 1e-6 * np.abs(ev).max():
            continue
        true = int(np.sum(ev <= 0.0))
        k = int(rng.integers(0, 7))
        scaled = _congruent(ab, 10.0 ** rng.uniform(-k, k, size=n))
        count = banded.negative_eigenvalues(scaled, M)
        checked += 1
        if k <= 2:
            assert count == true, (M, k)
        else:
            assert count in (true, n), (M, k)
        exact_hits += count == true
        capped = banded.negative_eigenvalues(scaled, M, limit=4)
        assert (capped > 4) == (count > 4) and (count > 4 or capped == count)
    assert checked >= 0.8 * cases and exact_hits >= 0.6 * checked


def test_general_band_matrix_regression():
    """A random bandwidth-5 matrix with M = 50 (the kind of matrix on which the stage
    recursion, reading only the 3x3 stage blocks, gave a count 3 short of the exact one):
    against the exact rational count."""
    rng = np.random.default_rng(0)
    M, n = 50, 150
    ab = rng.normal(size=(B + 1, n)) * 10.0 ** rng.uniform(-3, 3, size=(1, n))
    ab[B] += rng.uniform(0, 8)
    for off in range(1, B + 1):
        ab[B - off, :off] = 0.0
    assert banded.off_pattern(ab)
    exact = _exact_negative(_dense(ab))
    assert exact == 49
    assert banded.negative_eigenvalues(ab, M) == exact
    with pytest.raises(ValueError, match="stage pattern"):
        banded.block_pivots(ab, M)


def test_dpip_hessians_are_in_the_stage_pattern():
    """The fast stage recursion is the one that runs on DPIP's QP Hessians."""
    rng = np.random.default_rng(3)
    M = 24
    layout = banded.Layout(M, 1.0 / M)
    W = rng.normal(size=(M, 5, 5))
    ab = layout.hessian_band(layout.stage_blocks(W + np.swapaxes(W, 1, 2)))
    ab = layout.add_control_diagonal(ab, np.abs(rng.normal(size=(M, 3))))
    assert not banded.off_pattern(ab)
    held = np.isin(np.arange(3 * M), [2, 5, 30])
    assert not banded.off_pattern(band_stack.fix_variables(ab, held))


def _dpip_band(rng, M):
    layout = banded.Layout(M, 2.0 / M)
    W = rng.normal(size=(M, 5, 5))
    return layout, layout.hessian_band(layout.stage_blocks(W + np.swapaxes(W, 1, 2)))


@pytest.mark.parametrize("seed", range(8))
def test_dpip_fast_count_equals_the_general_recursion(seed):
    """DPIP's H (zero last row in every O_j) is counted by the 2x2 specialisation: the
    same count as the general stage recursion, with and without the early stop, on
    the band, shifted, and with variables held (as the QP routines count them)."""
    rng = np.random.default_rng(seed)
    M = int(rng.integers(2, 60))
    layout, ab = _dpip_band(rng, M)
    held = band_stack.fix_variables(ab, np.isin(np.arange(3 * M),
                                                 rng.choice(3 * M, size=M // 3, replace=False)))
    for band in (ab, layout.add_control_diagonal(ab, np.abs(rng.normal(size=(M, 3)))), held):
        rows, cols = banded._block_index(M)
        assert not band[rows, cols][:, 15:].any()
        for limit in (np.inf, 4, 0):
            assert banded.negative_eigenvalues(band, M, limit) == \
                banded._pivot_recursion(band, M, limit)[1]
        ev = np.linalg.eigvalsh(_dense(band))
        if np.abs(ev).min() > 1e-9 * np.abs(ev).max():
            assert banded.negative_eigenvalues(band, M) == int(np.sum(ev <= 0.0))


def test_check_inertia_on_a_factor_in_hand_is_the_factor_verdict():
    """``check_inertia`` on a factor computed without the check gives the verdict (and
    message) of ``factor(check_inertia=True)`` on the same band: on indefinite bands
    with 1-3 negative stage directions, right and wrong inertias both seen."""
    rng = np.random.default_rng(20)
    seen = {"right": 0, "wrong": 0}
    for _ in range(60):
        M = int(rng.integers(3, 25))
        layout = banded.Layout(M, 2.0 / M)
        W = rng.normal(size=(M, 5, 5))
        h5 = W @ np.swapaxes(W, 1, 2) / 5.0 + 0.1 * np.eye(5)
        for k in rng.choice(M, size=int(rng.integers(1, 4)), replace=False):
            e = rng.normal(size=5)
            h5[k] -= rng.uniform(1.0, 20.0) * np.outer(e, e)
        ab = layout.hessian_band(layout.stage_blocks(h5))
        J = rng.normal(size=(4, 3 * M))
        if rng.random() < 0.5:
            ev, V = np.linalg.eigh(_dense(ab))
            if np.sum(ev < 0) <= 4:
                # constrain H's negative directions away: positive definite on J's null
                # space
                J[: np.sum(ev < 0)] = V[:, ev < 0].T
        try:
            fac = banded.factor(ab, J, M, check_inertia=False)
        except banded.InertiaError:
            continue
        if fac.kind == "cholesky":
            continue
        try:
            banded.factor(ab, J, M, check_inertia=True)
            expected = None
        except banded.InertiaError as exc:
            expected = str(exc)
        try:
            banded.check_inertia(fac, ab, M)
            got = None
        except banded.InertiaError as exc:
            got = str(exc)
        assert got == expected
        seen["right" if got is None else "wrong"] += 1
    assert seen["right"] >= 5 and seen["wrong"] >= 5, seen


def _stage_blocks(ab, M):
    rows, cols = banded._block_index(M)
    return ab[rows, cols]


def test_lane_counts_are_each_lanes_own_and_match_dense_counts():
    """The compiled count over K lanes: each lane's count is the single band's, and the
    dense eigenvalue count where the inertia is well defined; zero lanes give an empty
    count, one lane its own, and a per-lane limit stops each lane at its own limit."""
    rng = np.random.default_rng(31)
    M = 9
    bands = []
    for _ in range(12):
        _, ab = _dpip_band(rng, M)
        ab[B] += rng.uniform(-2.0, 8.0)
        bands.append(ab)
    blocks = np.stack([_stage_blocks(ab, M) for ab in bands])
    assert not blocks[:, :, 15:].any()
    counts = banded.stage_counts(blocks, np.full(len(bands), np.inf))
    for ab, count in zip(bands, counts, strict=True):
        ev = np.linalg.eigvalsh(_dense(ab))
        assert np.abs(ev).min() > 1e-9 * np.abs(ev).max()
        assert count == int(np.sum(ev <= 0.0)) == banded.negative_eigenvalues(ab, M)
    assert len(set(counts.tolist())) > 3
    limits = np.arange(len(bands)) % 3.0
    capped = banded.stage_counts(blocks, limits)
    assert ((capped > limits) == (counts > limits)).all()
    assert (capped[counts <= limits] == counts[counts <= limits]).all()
    assert banded.stage_counts(blocks[:0], np.zeros(0)).shape == (0,)
    assert banded.stage_counts(blocks[3:4], np.array([np.inf])).tolist() == [counts[3]]


def test_lane_counts_on_singular_and_zero_minor_pivots():
    """A numerically singular pivot counts every eigenvalue (the fail safe, 3M); a
    pivot with a zero leading minor but a nonzero determinant (where Jacobi's sign rule
    does not apply) is counted by its eigenvalues: hand-worked blocks."""
    M = 3
    ab = np.zeros((B + 1, 3 * M))
    ab[B] = [0.0, 0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    ab[B - 1, 1] = 1.0     # D_0 = [[0, 1, 0], [1, 0, 0], [0, 0, 1]]: eigenvalues -1, 1, 1
    assert banded.negative_eigenvalues(ab, M) == 1 == int(np.sum(np.linalg.eigvalsh(
        _dense(ab)) <= 0.0))
    singular = ab.copy()
    singular[B, 3:6] = 0.0  # D_1 = 0: a singular pivot
    blocks = np.stack([_stage_blocks(ab, M), _stage_blocks(singular, M)])
    assert banded.stage_counts(blocks, np.full(2, np.inf)).tolist() == [1, 3 * M]
    minor = np.zeros((B + 1, 3 * M))
    minor[B] = [1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    minor[B - 1, 1] = minor[B - 2, 2] = 1.0   # D_0 = [[1, 1, 1], [1, 1, 0], [1, 0, 1]]:
    ev = np.linalg.eigvalsh(_dense(minor))    # m2 = 0, det = -1
    assert banded.negative_eigenvalues(minor, M) == 1 == int(np.sum(ev <= 0.0))


def test_zero_minor_pivots_counted_as_their_eigenvalues():
    """Pivots whose leading minor m1 = a or m2 = ae - b^2 is exactly zero (Jacobi's sign
    rule does not apply), or whose whole diagonal is zero: the closed-form count by a
    symmetric elimination equals the dense eigenvalue count, on random such blocks."""
    rng = np.random.default_rng(77)
    kinds = {"a = 0": 0, "m2 = 0": 0, "zero diagonal": 0}
    for t in range(300):
        kind = list(kinds)[t % 3]
        b, c, f = (rng.integers(-4, 5, size=3) * 2.0 ** rng.integers(-3, 4, size=3))
        e, i = rng.normal(size=2) * 3.0
        a = 0.0
        if kind == "m2 = 0":
            a = float(rng.choice([-2.0, -0.5, 1.0, 4.0]))
            e = b * b / a                     # exact: a and b are small powers-of-2 multiples
        elif kind == "zero diagonal":
            e = i = 0.0
        P = np.array([[a, b, c], [b, e, f], [c, f, i]])
        if P[0, 0] * P[1, 1] - P[0, 1] ** 2 != 0.0 and P[0, 0] != 0.0:
            continue
        ev = np.linalg.eigvalsh(P)
        if np.abs(ev).min() < 1e-6 * np.abs(ev).max():
            continue
        ab = np.zeros((B + 1, 3))
        ab[B], ab[B - 1, 1:], ab[B - 2, 2] = (a, e, i), (b, f), c
        assert banded.negative_eigenvalues(ab, 1) == int(np.sum(ev <= 0.0)), P
        kinds[kind] += 1
    assert min(kinds.values()) >= 40, kinds


def test_stage_count_as_plain_python_equals_the_compiled_kernel():
    """The kernel's own Python (what ``NUMBA_DISABLE_JIT=1`` runs, on numpy scalars, whose
    bools add as "or") gives the compiled count, on bands of every inertia and on
    zero-minor pivots."""
    rng = np.random.default_rng(12)
    for _ in range(20):
        M = int(rng.integers(2, 12))
        _, ab = _dpip_band(rng, M)
        ab[B] += rng.uniform(-4.0, 6.0)
        blocks = _stage_blocks(ab, M)
        for limit in (np.inf, 2.0):
            assert banded._stage_count.py_func(blocks, limit) == banded._stage_count(blocks,
                                                                                   limit)
    for args in [(0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (1.0, 1.0, 1.0, 1.0, 0.0, 1.0),
                 (0.0, 1.0, 2.0, 0.0, 3.0, 0.0), (0.0, -1.0, 2.0, 0.0, 3.0, 0.0)]:
        assert banded._pivoted_count.py_func(*args) == banded._pivoted_count(*args)
