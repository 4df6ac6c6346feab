"""The cooperative quadratic-Newton search of II.A-B (eqs. 2.1-2.7), batched.

Every robot fits the quadratic model

    f(p) = a1 + g . (p - c) + 1/2 (p - c)' H (p - c)

(6 coefficients in 2D, eq. 2.1; 10 in 3D, eq. 2.7) to the available readings by least
squares (eq. 2.5), and moves by the Newton step of eq. 2.6, ``dx = -H^-1 g``, after the
Hessian repair of II.A, capped at ``max_step_m``.

All arrays are batched over a leading axis B (vehicles x runs). The fitted quadratic is a
function of the readings only; its expansion point merely moves the gradient
(``g(c) = g0 + H (c - c0)``). So one fit about the centroid of the readings, with columns
scaled by the readings' spread for conditioning, serves every robot that shares those
readings, and is algebraically the thesis's fit centred at each robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missionsim.search.spec import SearchSpec

# Status codes of a step.
OK = 0
TOO_FEW = 1
ILL_CONDITIONED = 2
FALLBACK_GRADIENT = 3  # quadratic ill-posed, moved down a linear fit's gradient
FALLBACK_MIN_NORM = 4  # quadratic ill-posed, stepped on the minimum-norm fit
STATUS_NAMES = {OK: "ok", TOO_FEW: "too_few", ILL_CONDITIONED: "ill_conditioned",
                FALLBACK_GRADIENT: "fallback_gradient", FALLBACK_MIN_NORM: "fallback_min_norm"}


def n_coefficients(dims: int, model: str = "full") -> int:
    """6 in 2D (eq. 2.1), 10 in 3D (eq. 2.7); D + 2 for the isotropic model."""
    if model == "isotropic":
        return dims + 2
    return 1 + dims + dims * (dims + 1) // 2


def _pairs(dims: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(dims) for j in range(i, dims)]


def design_matrix(rel: np.ndarray, model: str = "full") -> np.ndarray:
    """Rows of [D] in eq. 2.2 / 2.7 for relative positions ``rel`` (..., M, D).

    Columns: 1, the D linear terms, then for i <= j the quadratic terms, 1/2 d_i^2 on
    the diagonal and d_i d_j off it, in the thesis's order (x, y, z; xx, xy, xz, yy, ...).
    """
    dims = rel.shape[-1]
    cols = [np.ones(rel.shape[:-1])] + [rel[..., i] for i in range(dims)]
    if model == "isotropic":
        return np.stack(cols + [0.5 * np.einsum("...i,...i->...", rel, rel)], axis=-1)
    for i, j in _pairs(dims):
        cols.append(0.5 * rel[..., i] ** 2 if i == j else rel[..., i] * rel[..., j])
    return np.stack(cols, axis=-1)


def coefficients_to_model(coef: np.ndarray, dims: int,
                          model: str = "full") -> tuple[np.ndarray, np.ndarray]:
    """(gradient, Hessian) at the expansion point from the coefficients (eqs. 2.6, 2.7)."""
    grad = coef[..., 1: 1 + dims]
    hess = np.zeros(coef.shape[:-1] + (dims, dims))
    if model == "isotropic":
        hess[..., range(dims), range(dims)] = coef[..., -1:]
        return grad, hess
    for k, (i, j) in enumerate(_pairs(dims)):
        hess[..., i, j] = hess[..., j, i] = coef[..., 1 + dims + k]
    return grad, hess


@dataclass(frozen=True)
class Fit:
    """A batched least-squares fit about ``origin`` (B, D)."""

    origin: np.ndarray
    value: np.ndarray  # (B,)
    grad: np.ndarray  # (B, D) at origin
    hess: np.ndarray  # (B, D, D)
    cond: np.ndarray  # (B,) condition estimate of the scaled normal matrix
    count: np.ndarray  # (B,) readings used
    well_posed: np.ndarray  # (B,) bool

    def gradient_at(self, center: np.ndarray) -> np.ndarray:
        """g(c) = g0 + H (c - c0): the fitted model's gradient at ``center`` (B, D)."""
        return self.grad + np.einsum("bij,bj->bi", self.hess, center - self.origin)


def _scaled_relative(points, mask):
    w = mask.astype(float)
    count = w.sum(axis=-1)
    origin = np.einsum("bm,bmd->bd", w, points) / np.maximum(count, 1)[:, None]
    rel = (points - origin[:, None, :]) * w[..., None]
    spread = np.sqrt(np.einsum("bmd,bmd->b", rel, rel) / np.maximum(count, 1))
    scale = np.where(spread > 0, spread, 1.0)
    return rel / scale[:, None, None], origin, scale, w, count


def _solve_normal(design, values, w, condition=True):
    """Weighted normal equations, regularised so no batch member can raise.

    NOTE: a batched solve of the Jacobi-scaled normal equations, for speed. The condition
    number (extreme eigenvalues of the scaled normal matrix) costs more than the solve;
    with ``condition=False`` it is skipped and reported as NaN.
    """
    dw = design * w[..., None]
    gram = np.matmul(dw.transpose(0, 2, 1), dw)
    diag = np.sqrt(np.maximum(np.einsum("bii->bi", gram), 1e-300))
    gram_s = gram / diag[:, :, None] / diag[:, None, :]
    if condition:
        eig = np.linalg.eigvalsh(gram_s)
        cond = eig[:, -1] / np.maximum(eig[:, 0], 1e-300)
    else:
        cond = np.full(gram.shape[0], np.nan)
    p = gram.shape[-1]
    ridge = 1e-12 * np.eye(p)
    rhs = np.einsum("bmp,bm->bp", dw, values * w)[..., None]
    sol = np.linalg.solve(gram_s + ridge, rhs / diag[..., None])[..., 0] / diag
    return sol, cond


def fit_quadratic(points: np.ndarray, values: np.ndarray, mask: np.ndarray | None = None,
                  max_condition: float = 1e10, weights: np.ndarray | None = None,
                  model: str = "full", condition: bool = True) -> Fit:
    """Least-squares quadratic of eq. 2.5 over the valid readings of each batch member.

    ``points`` (B, M, D), ``values`` (B, M), ``mask`` (B, M) bool. A member is well posed
    when it has at least ``n_coefficients(D)`` readings and the condition estimate of its
    scaled normal matrix is at most ``max_condition``. ``weights`` (B, M) scale each
    row's residual (weighted least squares); None is eq. 2.5's unweighted fit.
    ``condition=False`` skips the condition estimate (NaN; well-posedness is then judged
    by the count alone) where the caller's fallback does not depend on it.
    """
    points = np.asarray(points, float)
    values = np.asarray(values, float)
    bsz, _, dims = points.shape
    mask = np.ones(values.shape, bool) if mask is None else np.asarray(mask, bool)
    mask = mask & np.isfinite(values) & np.isfinite(points).all(axis=-1)
    values = np.where(mask, values, 0.0)
    rel, origin, scale, w, count = _scaled_relative(np.where(mask[..., None], points, 0.0), mask)
    if weights is not None:
        w = w * np.where(mask, weights, 0.0)
    coef, cond = _solve_normal(design_matrix(rel, model), values, w, condition)
    grad, hess = coefficients_to_model(coef, dims, model)
    grad = grad / scale[:, None]
    hess = hess / (scale**2)[:, None, None]
    ok = (count >= n_coefficients(dims, model)) & np.isfinite(coef).all(-1)
    if condition:
        ok &= cond <= max_condition
    return Fit(origin, coef[:, 0], grad, hess, cond, count.astype(int), ok)


def fit_linear(points: np.ndarray, values: np.ndarray, mask: np.ndarray,
               max_condition: float = 1e10) -> tuple[np.ndarray, np.ndarray]:
    """Gradient of a least-squares plane (the fallback), and whether it is well posed."""
    dims = points.shape[-1]
    mask = mask & np.isfinite(values)
    rel, _, scale, w, count = _scaled_relative(np.where(mask[..., None], points, 0.0), mask)
    design = np.concatenate([np.ones(rel.shape[:-1] + (1,)), rel], axis=-1)
    coef, cond = _solve_normal(design, np.where(mask, values, 0.0), w)
    ok = (count >= dims + 1) & (cond <= max_condition)
    return coef[:, 1:] / scale[:, None], ok


def well_posed(points: np.ndarray, mask: np.ndarray, spec: SearchSpec) -> np.ndarray:
    """Whether the readings at ``points`` determine the quadratic (count and conditioning)."""
    dummy = np.zeros(np.asarray(mask).shape)
    return fit_quadratic(points, dummy, mask, spec.max_condition, model=spec.model).well_posed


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
    hess, repaired = repair_hessian(fit.hess, spec.hessian_repair, spec.repair_tol)
    if spec.method == "trust_region":
        step = _trust_region(fit.hess, grad, spec.max_step_m, spec.repair_tol)
    else:
        step = _safe_solve(hess, grad)
        if spec.hessian_repair == "gradient":
            step = np.where(repaired[:, None, None], -_unit(grad) * spec.max_step_m, step)
    return cap_step(step, spec.max_step_m), repaired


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
    step_c, repaired = steps_for_centers(
        fit, centroid[:, None, :], spec.model_copy(update={"max_step_m": 1e12}))
    target = centroid + step_c[:, 0]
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
    newton_ok = (lam[..., 0] >= tol) & (norm_at(np.zeros_like(lo)) <= radius)
    hi = lo + np.linalg.norm(grad, axis=-1) / radius + 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        too_long = norm_at(mid) > radius
        lo = np.where(too_long, mid, lo)
        hi = np.where(too_long, hi, mid)
    mu = np.where(newton_ok, 0.0, hi)
    return -np.einsum("bij,bkj->bki", vec, gt / (lam + mu[..., None]))


def row_weights(values: np.ndarray, spec: SearchSpec) -> np.ndarray | None:
    """The least-squares weights ``spec.weighting`` asks for (None: unweighted)."""
    if spec.weighting == "relative":
        mag = np.abs(values)
        return 1.0 / np.maximum(mag, 1e-12 * np.maximum(mag.max(axis=-1, keepdims=True), 1e-300))
    return None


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
    fit = fit_quadratic(points, values, mask, spec.max_condition, row_weights(values, spec),
                        spec.model)
    step, repaired = step_from_fit(fit, center, spec)
    ok = fit.well_posed & np.isfinite(step).all(-1)
    status = np.where(ok, OK, np.where(fit.count < n_coefficients(points.shape[-1], spec.model),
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
