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

Speed (docs/cooperative.md): ``RunningFit`` keeps each run's normal-equation inverse up to
date as the sequential update replaces one reading at a time; ``repaired_newton`` takes
the repaired Newton step in closed form (no batched ``eigh``).

Beyond the thesis: ``range_fit`` estimates the light's position from the readings read
as ranges (geometric least squares, robust to the errors in the believed positions that
bias the quadratic fit), the engine of ``--method trilateration``.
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
    """6 in 2D (eq. 2.1), 10 in 3D (eq. 2.7); D + 2 for the isotropic model (D + 1 unknowns
    for ``range``, which starts from the isotropic fit)."""
    if model in ("isotropic", "range"):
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
    source_cov: np.ndarray | None = None  # (B, D, D) covariance of the minimiser, if known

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
    if spec.method == "trust_region":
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
    step_c, repaired = steps_for_centers(
        fit, centroid[:, None, :], spec.model_copy(update={"max_step_m": 1e12}))
    shift = step_c[:, 0]
    if fit.source_cov is not None:
        shift = significant_part(shift, fit.source_cov)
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
    newton_ok = (lam[..., 0] >= tol) & (norm_at(np.zeros_like(lo)) <= radius)
    hi = lo + np.linalg.norm(grad, axis=-1) / radius + 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        too_long = norm_at(mid) > radius
        lo = np.where(too_long, mid, lo)
        hi = np.where(too_long, hi, mid)
    mu = np.where(newton_ok, 0.0, hi)
    return -np.einsum("bij,bkj->bki", vec, gt / (lam + mu[..., None]))


def row_weights(values: np.ndarray, spec: SearchSpec, of: np.ndarray | None = None
                ) -> np.ndarray | None:
    """The least-squares weights ``spec.weighting`` asks for (None: unweighted).

    ``of`` (B, K): weights of these values only, relative to the rows ``values`` (B, M).
    """
    if spec.weighting == "relative":
        mag = np.abs(values)
        floor = 1e-12 * np.maximum(mag.max(axis=-1, keepdims=True), 1e-300)
        return 1.0 / np.maximum(mag if of is None else np.abs(of), floor)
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


class RunningFit:
    """The least-squares quadratic of eq. 2.5, kept up to date one replaced reading at a time.

    In the sequential update (II.A) each robot's move replaces one row of the fit's
    readings, so rebuilding the normal equations from every row for each robot is wasted
    work. This keeps, per batch member, the inverse of the Jacobi-scaled, ridge-regularised
    normal matrix of ``fit_quadratic`` and its right-hand side, and replaces a row by two
    Sherman-Morrison updates (add the new row, then remove the old one): O(P^2) instead of
    O(M P^2) plus a P x P solve.

    Decisions (numerics):
    - The frame (centroid and spread of the readings; the Jacobi column scales; the
      ``1e-12`` ridge) is fixed when the fit is (re)built, not moved with every reading.
      The least-squares quadratic does not depend on the frame; only the rounding and
      the ridge's tiny pull do. Callers rebuild once per update (the team moves at most
      ``max_step_m`` meanwhile, so the fixed frame stays well scaled).
    - Updating an ill-conditioned inverse loses accuracy (the rounding is amplified by the
      condition number, and with ``cond > ~1e10`` the ridge decides the answer). A member
      is reported *stale* when the downdate's denominator ``1 - v' G^-1 v`` is below
      ``stale_tol`` or the largest diagonal element of the scaled inverse (within a
      factor P^2 of its condition number, as the scaled matrix has a unit diagonal)
      exceeds ``max_inverse_diag``; the caller then rebuilds it from its readings
      (``refresh``), which is exactly ``fit_quadratic``'s fit in the readings' own frame.
      So ill-conditioned fits are always refitted from scratch, well-conditioned ones are
      updated to within ~1e-10 relative.
    - No condition estimate (``Fit.cond`` is NaN): well-posedness is judged by the count,
      as in ``fit_quadratic(..., condition=False)``; use it with the ``min_norm`` fallback.
    """

    stale_tol = 1e-6
    max_inverse_diag = 1e5

    def __init__(self, points, values, mask, weights=None, model: str = "full"):
        self.model = model
        self.dims = np.asarray(points).shape[-1]
        for name, value in self._build(points, values, mask, weights).items():
            setattr(self, name, value)

    def _build(self, points, values, mask, weights):
        points = np.asarray(points, float)
        values = np.asarray(values, float)
        mask = np.asarray(mask, bool) & np.isfinite(values) & np.isfinite(points).all(-1)
        values = np.where(mask, values, 0.0)
        rel, origin, scale, w, count = _scaled_relative(np.where(mask[..., None], points, 0.0),
                                                        mask)
        if weights is not None:
            w = w * np.where(mask, weights, 0.0)
        dw = design_matrix(rel, self.model) * w[..., None]
        gram = np.matmul(dw.transpose(0, 2, 1), dw)
        diag = np.sqrt(np.maximum(np.einsum("bii->bi", gram), 1e-300))
        p = gram.shape[-1]
        gram_s = gram / diag[:, :, None] / diag[:, None, :] + 1e-12 * np.eye(p)
        rows = dw / diag[:, None, :]
        wv = values * w
        return {"origin": origin, "scale": scale, "diag": diag, "rows": rows, "wv": wv,
                "used": mask.copy(), "inv": np.linalg.inv(gram_s),
                "rhs": np.einsum("bmp,bm->bp", rows, wv)}

    def refresh(self, members, points, values, mask, weights=None) -> None:
        """Rebuild ``members`` (bool (B,) or indices) from their current readings."""
        for name, value in self._build(points, values, mask, weights).items():
            getattr(self, name)[members] = value

    def replace(self, slot: int, point, value, weight=None) -> np.ndarray:
        """Put the reading (``point`` (B, D), ``value`` (B,)) in row ``slot``; (B,) stale."""
        ok = np.isfinite(value) & np.isfinite(point).all(-1)
        w = ok.astype(float) if weight is None else np.where(ok, weight, 0.0)
        rel = (np.where(ok[:, None], point, 0.0) - self.origin) / self.scale[:, None]
        u = design_matrix(rel[:, None, :], self.model)[:, 0] * w[:, None] / self.diag
        uv = np.where(ok, value, 0.0) * w
        v, vv = self.rows[:, slot], self.wv[:, slot]
        inv = self.inv
        gu = np.einsum("bpq,bq->bp", inv, u)  # add u: G1^-1 = G^-1 - gu gu' / (1 + u' gu)
        gu_s = gu / (1.0 + np.einsum("bp,bp->b", u, gu))[:, None]
        gv = np.einsum("bpq,bq->bp", inv, v)
        gv -= gu * np.einsum("bp,bp->b", gu_s, v)[:, None]  # G1^-1 v
        den = 1.0 - np.einsum("bp,bp->b", v, gv)  # remove v: + gv gv' / (1 - v' gv)
        gv_s = gv / np.where(den > 0, den, 1.0)[:, None]
        inv -= np.matmul(np.stack([gu, -gv], axis=-1), np.stack([gu_s, gv_s], axis=1))
        self.rhs += u * uv[:, None] - v * vv[:, None]
        self.rows[:, slot], self.wv[:, slot], self.used[:, slot] = u, uv, ok
        worst = np.einsum("bii->bi", inv).max(axis=-1)
        return ~((den >= self.stale_tol) & (worst <= self.max_inverse_diag))

    def fit(self) -> Fit:
        """The current fit, as ``fit_quadratic(..., condition=False)`` would give it."""
        coef = np.einsum("bpq,bq->bp", self.inv, self.rhs) / self.diag
        grad, hess = coefficients_to_model(coef, self.dims, self.model)
        count = self.used.sum(-1)
        ok = (count >= n_coefficients(self.dims, self.model)) & np.isfinite(coef).all(-1)
        return Fit(self.origin, coef[:, 0], grad / self.scale[:, None],
                   hess / (self.scale**2)[:, None, None], np.full(len(coef), np.nan),
                   count, ok)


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


def range_fit(points: np.ndarray, values: np.ndarray, mask: np.ndarray,
              position_var: np.ndarray | None = None, noise_frac: np.ndarray | None = None,
              init: np.ndarray | None = None, iterations: int = 3,
              known_scale: np.ndarray | None = None,
              bounds: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[Fit, np.ndarray]:
    """The source of ``F = |p - s|^2 / k^2`` by geometric (orthogonal-distance) least squares.

    Each reading of the 1/r^2 light (III.B, objective ``1/G = r^2 / power``) is a *range*
    measurement: ``k sqrt(F) = |p - s|`` with ``k = sqrt(power)`` unknown. The readings'
    positions are believed positions ``p^ = p + e``; for a reading ``(p^, F)`` the
    maximum-likelihood residual under isotropic position errors is the distance from
    ``p^`` to the sphere of radius ``k sqrt(F)`` about ``s``:
    ``r = |p^ - s| - k sqrt(F)``. Its error is the position error's radial component (of
    the same size wherever the reading was taken) plus the sensor noise turned into range
    (``k sqrt(F)`` is off by ~ range x noise / 2). Minimising ``sum r^2 / var`` over
    ``(s, k)`` (Gauss-Newton, Levenberg-damped) with each residual's variance
    ``var = position_var + (k sqrt(F) noise_frac)^2 / 12`` (the radial variance of the
    position error, (B,), plus that of a reading off by a uniform +-``noise_frac`` (B,);
    the robots' instrument specifications, not the errors themselves; None: 0) is
    unbiased to first order, where ordinary least
    squares of the quadratic on ``p^`` is not (errors in the regressors attenuate the
    curvature and, in a flat formation, drag the minimiser off the plane: see
    docs/cooperative.md). It assumes ``F(source) = 0``, true of ``1/G``.

    ``init`` (B, D + 1): starting ``(s, k)`` (e.g. the last estimate, so a few iterations
    suffice as one reading changes at a time); rows with NaN start from the isotropic
    quadratic's minimiser and get 10 iterations. ``known_scale`` (B,): k = sqrt(power)
    when the source's power (its reading at 1 m: a beacon's specified source level) is
    known; every reading is then an absolute range and the fit a trilateration of s
    alone. With k fitted, a flat formation confounds k with the source's offset from
    its plane (equal ranges fit a source in the plane or far off it with a larger k);
    ``bounds`` (low (D,), high (D,)), the search volume (the source is in the water,
    between surface and bottom), keeps every estimate inside it (projected steps), which
    bounds that confusion by the water's depth. Returns (fit, estimate (B, D + 1)); the fit
    is the model ``(1/k^2) |p - s|^2`` (gradient and Hessian ``2/k^2 I``), whose Newton
    step from anywhere lands on ``s``.
    """
    points = np.asarray(points, float)
    values = np.asarray(values, float)
    bsz, _, dims = points.shape
    mask = np.asarray(mask, bool) & np.isfinite(values) & np.isfinite(points).all(-1)
    root = np.sqrt(np.maximum(np.where(mask, values, 0.0), 0.0))
    pvar = np.zeros(bsz) if position_var is None else np.asarray(position_var, float)
    nf2 = np.zeros(bsz) if noise_frac is None else np.asarray(noise_frac, float) ** 2 / 12
    est = np.full((bsz, dims + 1), np.nan) if init is None else np.array(init, float)
    cold = ~np.isfinite(est).all(-1)
    fixed = known_scale is not None
    if fixed:
        kk = np.asarray(known_scale, float)
        est[:, dims] = kk
    if cold.any():  # two starts, the better one kept: the isotropic quadratic's minimiser
        # (good when the source is off to one side) and the readings' centroid (good
        # when the team surrounds it, where the quadratic's curvature is barely seen)
        args = (points[cold], root[cold], mask[cold], pvar[cold], nf2[cold], 10, fixed,
                _box(bounds, dims))
        starts = _range_starts(points[cold], values[cold], mask[cold], root[cold])
        if fixed:
            for s0 in starts:
                s0[:, dims] = kk[cold]
        fits = [_levenberg_marquardt(_box(bounds, dims)(s0), *args) for s0 in starts]
        est[cold] = np.where((fits[0][1] <= fits[1][1])[:, None], fits[0][0], fits[1][0])

    clip = _box(bounds, dims)
    est = clip(est)
    est, cost = _levenberg_marquardt(est, points, root, mask, pvar, nf2, iterations, fixed,
                                     clip)
    # The mirror ambiguity: ranges from a (nearly) flat formation fit the source and its
    # reflection in the formation's plane almost equally, and a warm start stays on its
    # side even after the team, following it, has moved the wrong way. So the reflection
    # of the estimate in the readings' best-fit plane is refined too, and the lower cost
    # wins (the readings' own depth spread decides as soon as it can).
    mirror = est.copy()
    mirror[:, :dims] = _reflect(est[:, :dims], points, mask)
    mirror, m_cost = _levenberg_marquardt(clip(mirror), points, root, mask, pvar, nf2,
                                          iterations, fixed, clip)
    est = np.where((m_cost < cost)[:, None], mirror, est)
    info = _range_information(est, points, root, mask, pvar, nf2)
    if fixed:
        info = info[:, :dims, :dims]
    info = np.where(np.isfinite(info).all((-1, -2))[:, None, None], info, 0.0)
    cov = np.linalg.pinv(info, hermitian=True)[:, :dims, :dims]
    k = np.maximum(np.abs(est[:, dims]), 1e-9)
    curv = 2.0 / k**2
    origin = est[:, :dims]
    hess = curv[:, None, None] * np.eye(dims)
    count = mask.sum(-1)
    ok = (count >= dims + 2) & np.isfinite(est).all(-1)
    fit = Fit(origin, np.zeros(bsz), np.zeros((bsz, dims)), hess, np.full(bsz, np.nan),
              count, ok, cov)
    return fit, est


def _range_starts(points, values, mask, root):
    """Two starting (s, k) for ``range_fit``: the isotropic quadratic's minimiser (the
    readings' centroid where its curvature is not positive) and the readings' centroid;
    k by the median ratio of distance to sqrt(F)."""
    lin = fit_quadratic(points, values, mask, model="isotropic", condition=False)
    curv = lin.hess[:, 0, 0]
    ok = curv > 0
    quad = np.where(ok[:, None], lin.origin - lin.grad / np.where(ok, curv, 1.0)[:, None],
                    lin.origin)
    out = []
    for s0 in (quad, lin.origin):
        dist = np.linalg.norm(points - s0[:, None, :], axis=-1)
        ratio = np.where(mask & (root > 0), dist / np.where(root > 0, root, 1.0), np.nan)
        k0 = np.nanmedian(np.where(np.isfinite(ratio).any(-1, keepdims=True), ratio, 1.0),
                          axis=-1)
        out.append(np.concatenate([s0, k0[:, None]], axis=-1))
    return out


def _range_cost(theta, points, root, mask, pvar, nf2):
    dims = points.shape[-1]
    var = pvar[:, None] + nf2[:, None] * (theta[:, None, dims] * root) ** 2
    w = mask / np.maximum(var, 1e-6)  # floor: 1 mm^2 (error-free readings weigh alike)
    diff = points - theta[:, None, :dims]
    dist = np.sqrt(np.einsum("bmd,bmd->bm", diff, diff))
    res = dist - theta[:, None, dims] * root
    return (w * res * res).sum(-1), w, diff, dist, res


def _box(bounds, dims):
    """Projection of (s, k) estimates onto the search volume (identity without bounds)."""
    if bounds is None:
        return lambda theta: theta
    low, high = (np.asarray(b, float)[:dims] for b in bounds)

    def clip(theta):
        out = theta.copy()
        out[:, :dims] = np.clip(theta[:, :dims], low, high)
        return out
    return clip


def _levenberg_marquardt(est, points, root, mask, pvar, nf2, iterations, fixed_k=False,
                         clip=None):
    """Batched Levenberg-Marquardt on ``range_fit``'s residuals; (estimate, cost).
    Gauss-Newton's normal matrix J'WJ at the estimate is ``_range_information``.

    A step is kept only where it lowers the cost, so the estimate never leaves a better
    start; the damping grows where steps fail.
    """
    dims = points.shape[-1]
    lam = np.full(len(est), 1e-3)
    eye = np.eye(dims + 1)
    cost, w, diff, dist, res = _range_cost(est, points, root, mask, pvar, nf2)
    for _ in range(iterations):
        unit = diff / np.maximum(dist, 1e-9)[..., None]
        jac = np.concatenate([-unit, -root[..., None] * (0.0 if fixed_k else 1.0)], axis=-1)
        jw = jac * w[..., None]
        normal = np.matmul(jw.transpose(0, 2, 1), jac)
        if fixed_k:  # k stays: its row and column give delta_k = 0
            normal[:, dims, dims] = 1.0
        diag = np.einsum("bii->bi", normal)
        floor = 1e-12 * diag.max(-1, keepdims=True) + 1e-300
        damp = (lam[:, None] * np.maximum(diag, floor))[..., None] * eye
        delta = np.linalg.solve(normal + damp, -np.einsum("bmp,bm->bp", jw, res)[..., None])
        trial = est + np.where(np.isfinite(delta[..., 0]), delta[..., 0], 0.0)
        if clip is not None:
            trial = clip(trial)
        t_cost, t_w, t_diff, t_dist, t_res = _range_cost(trial, points, root, mask, pvar, nf2)
        better = t_cost < cost
        est = np.where(better[:, None], trial, est)
        cost = np.where(better, t_cost, cost)
        w = np.where(better[:, None], t_w, w)
        diff = np.where(better[:, None, None], t_diff, diff)
        dist = np.where(better[:, None], t_dist, dist)
        res = np.where(better[:, None], t_res, res)
        lam = np.clip(np.where(better, lam / 3.0, lam * 4.0), 1e-9, 1e9)
    return est, cost


def _reflect(src, points, mask):
    """``src`` (B, D) reflected in the plane best fitting the readings' positions."""
    w = mask.astype(float)
    ctr = np.einsum("bm,bmd->bd", w, points) / np.maximum(w.sum(-1), 1)[:, None]
    rel = (points - ctr[:, None, :]) * w[..., None]
    cov = np.matmul(rel.transpose(0, 2, 1), rel)
    normal = np.linalg.eigh(cov)[1][..., 0]  # direction of least spread
    return src - 2.0 * np.einsum("bd,bd->b", src - ctr, normal)[:, None] * normal


def _range_information(est, points, root, mask, pvar, nf2):
    """J'WJ (B, D+1, D+1) of ``range_fit``'s residuals at ``est``: with W the inverse
    variances, its inverse is the estimate's covariance (to first order)."""
    _, w, diff, dist, _ = _range_cost(est, points, root, mask, pvar, nf2)
    unit = diff / np.maximum(dist, 1e-9)[..., None]
    jac = np.concatenate([-unit, -root[..., None]], axis=-1)
    return np.matmul((jac * w[..., None]).transpose(0, 2, 1), jac)


def significant_part(shift: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``shift`` (B, D) with each component along an eigenvector of ``cov`` (B, D, D)
    scaled by ``d^2 / (d^2 + sigma^2)``: d the component, sigma^2 its variance.

    The posterior mean of a displacement observed with error covariance ``cov`` under a
    zero-mean prior as wide as the observation itself (empirical Bayes): well-determined
    components pass (d >> sigma), components the readings do not determine (a flat
    formation's normal) are followed only as far as they stand out of their noise.
    """
    lam, vec = np.linalg.eigh(cov)
    comp = np.einsum("bji,bj->bi", vec, shift)
    factor = comp**2 / np.maximum(comp**2 + np.maximum(lam, 0.0), 1e-300)
    return np.einsum("bij,bj->bi", vec, comp * factor)
