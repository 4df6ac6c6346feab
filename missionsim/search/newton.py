"""The step of II.A (eq. 2.6): Hessian repair, capped Newton step, fallbacks, batched.

``repaired_newton`` takes the repaired Newton step in closed form (no batched ``eigh``;
docs/cooperative.md); ``formation_steps`` and the trust-region step are the methods
beyond the thesis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missionsim.search.methods import search_method
from missionsim.search.models import quadratic_form
from missionsim.search.quadfit import (
    FALLBACK_GRADIENT,
    FALLBACK_MIN_NORM,
    ILL_CONDITIONED,
    OK,
    TOO_FEW,
    Fit,
    fit_linear,
    fit_quadratic,
    n_coefficients,
    row_weights,
)
from missionsim.search.rangefit import significant_part
from missionsim.search.spec import SearchSpec


def repair_hessian(hess: np.ndarray, kind: str, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Make H positive definite (II.A); returns (H_repaired, was_repaired).

    - ``flip`` (the thesis): when min eig < tol, H = V |L| V'. Eigenvalues whose magnitude
      is still below ``tol`` are raised to ``tol`` so that H stays invertible (the printed
      pseudo-code leaves them, which divides by zero for a singular H).
    - ``clip``: eigenvalues below tol raised to tol (modified Newton).
    - ``shift``: H + tau I with tau the smallest shift giving min eig >= tol.
    - ``gradient``: no repair here; ``newton_step`` takes a steepest-descent step instead.
    """
    lam, vec = np.linalg.eigh(hess)
    bad = lam[:, 0] < tol
    if kind == "flip":
        lam_new = np.maximum(np.abs(lam), tol)
    elif kind == "clip":
        lam_new = np.maximum(lam, tol)
    elif kind == "shift":
        lam_new = lam + np.maximum(tol - lam[:, :1], 0.0)
    elif kind == "gradient":
        return hess, bad
    else:
        raise ValueError(f"unknown Hessian repair {kind!r}")
    lam_new = np.where(bad[:, None], lam_new, lam)
    fixed = np.einsum("bij,bj,bkj->bik", vec, lam_new, vec)
    return fixed, bad


def cap_step(step: np.ndarray, max_step_m: float) -> np.ndarray:
    """Scale each step down to ``max_step_m`` (Euclidean norm) when it is longer."""
    norm = np.linalg.norm(step, axis=-1, keepdims=True)
    factor = np.where(norm > max_step_m, max_step_m / np.maximum(norm, 1e-300), 1.0)
    return step * factor


@dataclass(frozen=True)
class StepResult:
    step: np.ndarray  # (B, D), capped
    status: np.ndarray  # (B,) int
    cond: np.ndarray  # (B,)
    rank: np.ndarray  # (B,) readings used (count); name kept for the mission's API
    repaired: np.ndarray  # (B,) bool


def steps_for_centers(fit: Fit, centers: np.ndarray, spec: SearchSpec
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Capped Newton steps (eq. 2.6) at ``centers`` (B, K, D) from one fit per member.

    Returns (steps (B, K, D), repaired (B,)). The repair depends on H only, so it is
    done once per member; the gradient moves with the centre (``Fit.gradient_at``).
    """
    grad = fit.grad[:, None, :] + np.einsum("bij,bkj->bki", fit.hess,
                                            centers - fit.origin[:, None, :])
    if search_method(spec).trust_region:
        _, repaired = repair_hessian(fit.hess, spec.hessian_repair, spec.repair_tol)
        step = _trust_region(fit.hess, grad, spec.max_step_m, spec.repair_tol)
    else:
        step, repaired = repaired_newton(fit.hess, grad, spec.hessian_repair, spec.repair_tol)
        if spec.hessian_repair == "gradient":
            step = np.where(repaired[:, None, None], -_unit(grad) * spec.max_step_m, step)
    return cap_step(step, spec.max_step_m), repaired


def repaired_newton(hess: np.ndarray, grad: np.ndarray, kind: str, tol: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``-H_r^-1 g`` (B, K, D) with ``H_r`` the repair of H (``repair_hessian``); (step, repaired).

    NOTE (speed): for D = 2, 3 and the eigenvalue repairs (flip, clip, shift) the step
    comes from closed-form eigenvalues (``_repaired_closed_form``) instead of a batched
    ``eigh``, a reconstruction and a solve; a member whose eigenvalues all reach ``tol``
    gets the plain Newton step either way. Same result as ``repair_hessian`` + solve, to
    rounding. ``gradient`` (and D > 3) keep the general path.
    """
    if hess.shape[-1] in (2, 3) and kind in ("flip", "clip", "shift"):
        step, repaired = _repaired_closed_form(hess, grad, kind, tol)
    else:
        fixed, repaired = repair_hessian(hess, kind, tol)
        step = _safe_solve(fixed, grad)
    return np.where(np.isfinite(step), step, 0.0), repaired


def formation_steps(fit: Fit, centers: np.ndarray, team: np.ndarray, spec: SearchSpec
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Steps towards the model's minimiser that keep the team's formation (B, K, D).

    The minimiser is ``x* = c + s`` for the Newton (or trust-region) step ``s`` at the
    team centroid ``c``; robot k aims at ``x* + o_k min(1, rho / R)`` where ``o_k`` is its
    offset from the centroid, ``R`` the formation's radius and ``rho`` =
    ``spec.formation_radius_m``: far from the source the readings keep their spread (the
    fit stays well posed), and the formation closes to radius ``rho`` around ``x*``.
    ``team`` (B, N, D) holds every robot's believed position.
    """
    centroid = team.mean(axis=1)
    if fit.source_cov is not None:
        # a range fit's model (1/k^2) |p - s|^2 has its minimiser at the estimated
        # source s = origin: the Newton step from the centroid lands there exactly
        shift = significant_part(fit.origin - centroid, fit.source_cov)
        repaired = np.zeros(len(centroid), bool)
    else:
        step_c, repaired = steps_for_centers(
            fit, centroid[:, None, :], spec.model_copy(update={"max_step_m": 1e12}))
        shift = step_c[:, 0]
    target = centroid + shift
    offset = centers - centroid[:, None, :]
    radius = np.linalg.norm(team - centroid[:, None, :], axis=-1).max(axis=1)
    shrink = np.minimum(1.0, spec.formation_radius_m / np.maximum(radius, 1e-12))
    aim = target[:, None, :] + offset * shrink[:, None, None]
    return cap_step(aim - centers, spec.max_step_m), repaired


def step_from_fit(fit: Fit, center: np.ndarray, spec: SearchSpec) -> tuple[np.ndarray, np.ndarray]:
    """Capped Newton step (eq. 2.6) at one ``center`` (B, D) per member; (step, repaired)."""
    step, repaired = steps_for_centers(fit, center[:, None, :], spec)
    return step[:, 0], repaired


def _safe_solve(hess, grad):
    """-H^-1 g for H (B, D, D) and g (B, K, D)."""
    step = -np.linalg.solve(hess[:, None], grad[..., None])[..., 0]
    return np.where(np.isfinite(step), step, 0.0)


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 0, v / np.maximum(n, 1e-300), 0.0)


def _trust_region(hess, grad, radius, tol):
    """The minimiser of the fitted model within ``||s|| <= radius`` (More-Sorensen).

    In H's eigenbasis the step is ``-(L + mu)^-1 g'``; mu = 0 when H is positive definite
    and the Newton step already lies inside, else the mu >= max(0, tol - min eig) giving
    ``||s|| = radius``, found by bisection (D <= 3: cheap and exact to ~1e-12 m).
    ``hess`` (B, D, D), ``grad`` (B, K, D).
    """
    lam, vec = np.linalg.eigh(hess)
    gt = np.einsum("bji,bkj->bki", vec, grad)
    lam = lam[:, None, :]

    def norm_at(mu):
        return np.linalg.norm(gt / (lam + mu[..., None]), axis=-1)

    lo = np.broadcast_to(np.maximum(0.0, tol - lam[..., 0]), gt.shape[:2]).copy()
    # the Newton step's length is needed only where H is positive definite (min eig >=
    # tol); elsewhere it is evaluated at mu = lo, where lam + mu >= tol > 0, instead of at
    # 0, where a singular H (an empty fit: H = 0, g = 0) gave 0 / 0
    posdef = lam[..., 0] >= tol
    newton_ok = posdef & (norm_at(np.where(posdef, 0.0, lo)) <= radius)
    hi = lo + np.linalg.norm(grad, axis=-1) / radius + 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        too_long = norm_at(mid) > radius
        lo = np.where(too_long, mid, lo)
        hi = np.where(too_long, hi, mid)
    mu = np.where(newton_ok, 0.0, hi)
    return -np.einsum("bij,bkj->bki", vec, gt / (lam + mu[..., None]))


def newton_step(points: np.ndarray, values: np.ndarray, center: np.ndarray,
                spec: SearchSpec, mask: np.ndarray | None = None) -> StepResult:
    """The capped cooperative step for each batch member (eqs. 2.5-2.6, II.A repair).

    Ill-posed fits (too few readings, or a condition estimate above
    ``spec.max_condition``) never give NaN or a wild step. ``fallback="min_norm"`` takes
    the (capped) step of the minimum-norm least-squares fit, which the regularised solve
    already is (status FALLBACK_MIN_NORM; needs at least D + 1 readings);
    ``"gradient"`` moves ``max_step_m`` down the gradient of a least-squares plane when
    that is well posed (status FALLBACK_GRADIENT); otherwise, or with ``"hold"``, the
    member holds (status TOO_FEW or ILL_CONDITIONED, step 0).
    """
    points = np.asarray(points, float)
    values = np.asarray(values, float)
    center = np.asarray(center, float)
    mask = np.ones(values.shape, bool) if mask is None else np.asarray(mask, bool)
    form = quadratic_form(spec)
    fit = fit_quadratic(points, values, mask, spec.max_condition, row_weights(values, spec),
                        form)
    step, repaired = step_from_fit(fit, center, spec)
    ok = fit.well_posed & np.isfinite(step).all(-1)
    status = np.where(ok, OK, np.where(fit.count < n_coefficients(points.shape[-1], form),
                                       TOO_FEW, ILL_CONDITIONED))
    raw = np.where(np.isfinite(step), step, 0.0)
    step = np.where(ok[:, None], step, 0.0)
    if spec.fallback == "min_norm" and not ok.all():
        use = ~ok & (fit.count >= points.shape[-1] + 1)
        step = np.where(use[:, None], raw, step)
        status = np.where(use, FALLBACK_MIN_NORM, status)
    if spec.fallback == "gradient" and not ok.all():
        grad, lin_ok = fit_linear(points, values, mask, spec.max_condition)
        use = ~ok & lin_ok
        step = np.where(use[:, None], -_unit(grad) * spec.max_step_m, step)
        status = np.where(use, FALLBACK_GRADIENT, status)
    return StepResult(step, status.astype(int), fit.cond, fit.count, repaired & ok)


def _repair_function(kind, lam_min, tol):
    """The map of an eigenvalue under each repair of ``repair_hessian``."""
    if kind == "flip":
        return lambda lam: np.maximum(np.abs(lam), tol)
    if kind == "clip":
        return lambda lam: np.maximum(lam, tol)
    if kind == "shift":
        return lambda lam: lam + np.maximum(tol - lam_min, 0.0)
    raise ValueError(f"unknown Hessian repair {kind!r}")


def sym_eigvals_closed_form(hess: np.ndarray) -> np.ndarray:
    """Eigenvalues (B, D), ascending, of symmetric 2x2 or 3x3 matrices (B, D, D).

    2x2: the quadratic formula; 3x3: the trigonometric solution of the characteristic
    cubic (Smith, 1961), accurate to rounding for separated eigenvalues and to ~1e-8 of
    the spread for a nearly repeated pair (the arccos near +-1).
    """
    if hess.shape[-1] == 2:
        a, b, d = hess[:, 0, 0], hess[:, 0, 1], hess[:, 1, 1]
        mid, rad = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
        return np.stack([mid - rad, mid + rad], axis=-1)
    a, b, c = hess[:, 0, 0], hess[:, 0, 1], hess[:, 0, 2]
    d, e, f = hess[:, 1, 1], hess[:, 1, 2], hess[:, 2, 2]
    q = (a + d + f) / 3.0
    aq, dq, fq = a - q, d - q, f - q
    p = np.sqrt((aq * aq + dq * dq + fq * fq + 2.0 * (b * b + c * c + e * e)) / 6.0)
    ps = np.where(p > 0, p, 1.0)
    det = (aq * (dq * fq - e * e) - b * (b * fq - e * c) + c * (b * e - dq * c)) / ps**3
    phi = np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0
    hi = q + 2.0 * p * np.cos(phi)
    lo = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return np.stack([lo, 3.0 * q - hi - lo, hi], axis=-1)


def _cross(a, b):
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=-1)


def _isolated_eigvec(hess, lam):
    """Unit eigenvector (B, 3) for the eigenvalue ``lam`` (B,): the longest cross product
    of two rows of ``H - lam I`` (accurate when ``lam`` is separated from the others)."""
    m = hess - lam[:, None, None] * np.eye(3)
    best = _cross(m[:, 0], m[:, 1])
    size = np.einsum("bj,bj->b", best, best)
    for i, j in ((0, 2), (1, 2)):
        cand = _cross(m[:, i], m[:, j])
        csize = np.einsum("bj,bj->b", cand, cand)
        longer = csize > size
        best = np.where(longer[:, None], cand, best)
        size = np.where(longer, csize, size)
    unit = np.zeros_like(best)
    unit[:, 0] = 1.0  # H = lam I: any unit vector is an eigenvector
    good = size > 0
    return np.where(good[:, None], best / np.sqrt(np.where(good, size, 1.0))[:, None], unit)


def _repaired_closed_form(hess, grad, kind, tol):
    """``-f(H)^-1 g`` (B, K, D) for the repair ``f`` of each eigenvalue, without ``eigh``;
    returns (step, repaired) with repaired = (min eigenvalue < tol), as ``repair_hessian``.

    NOTE (speed): most of the thesis's fits need the repair (in Tables I-XX ~85 % of the
    corner's Hessians are indefinite), and a batched 3x3 ``eigh`` costs more than the
    whole rest of the step. With h = 1/f on H's eigenvalues (f = identity when no
    eigenvalue is below tol, i.e. the plain Newton step): for 2x2,
    ``h(H) = h(l1) I + h[l1, l2] (H - l1 I)`` (Newton's interpolation form, h[., .] the
    divided difference) needs no eigenvectors. For 3x3 the eigenvector v of the most
    separated eigenvalue comes from cross products, and the other two are handled in
    v's orthogonal complement Q the same way:
    ``h(H) = h(l_iso) v v' + Q (h(l_lo) I + h[l_lo, l_hi] (H - l_lo I)) Q``.
    Every repair maps eigenvalues continuously (Lipschitz), so the divided difference
    stays bounded as a pair merges, and the pair's own eigenvectors are never needed.
    Same step as ``repair_hessian`` then a solve, to rounding (tested).
    """
    lam = sym_eigvals_closed_form(hess)
    repaired = lam[:, 0] < tol
    f = _repair_function(kind, lam[:, :1], tol)(lam)
    f = np.where(repaired[:, None], f, lam)
    with np.errstate(divide="ignore"):
        h = 1.0 / f

    def newton2(lo, hi, h_lo, h_hi, vec):
        gap = hi - lo
        dd = np.where(gap > 0, (h_hi - h_lo) / np.where(gap > 0, gap, 1.0), 0.0)
        hv = np.einsum("bij,bkj->bki", hess, vec) - lo[:, None, None] * vec
        return h_lo[:, None, None] * vec + dd[:, None, None] * hv

    if hess.shape[-1] == 2:
        return -newton2(lam[:, 0], lam[:, 1], h[:, 0], h[:, 1], grad), repaired
    top = (lam[:, 2] - lam[:, 1]) >= (lam[:, 1] - lam[:, 0])  # l3 is the most separated
    iso = np.where(top, lam[:, 2], lam[:, 0])
    lo, hi = np.where(top, lam[:, 0], lam[:, 1]), np.where(top, lam[:, 1], lam[:, 2])
    h_iso = np.where(top, h[:, 2], h[:, 0])
    h_lo, h_hi = np.where(top, h[:, 0], h[:, 1]), np.where(top, h[:, 1], h[:, 2])
    v = _isolated_eigvec(hess, iso)[:, None, :]  # (B, 1, 3)

    def perp(x):
        return x - v * np.einsum("bj,bkj->bk", v[:, 0], x)[..., None]

    along = grad - perp(grad)
    step = -(h_iso[:, None, None] * along + perp(newton2(lo, hi, h_lo, h_hi, perp(grad))))
    return step, repaired
