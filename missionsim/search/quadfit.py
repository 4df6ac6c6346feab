"""The least-squares quadratic fit of II.A-B (eqs. 2.1-2.5 and 2.7), batched.

Every robot fits ``f(p) = a1 + g . (p - c) + 1/2 (p - c)' H (p - c)`` (6 coefficients in
2D, eq. 2.1; 10 in 3D, eq. 2.7) to the readings it knows. The fitted quadratic is a
function of the readings only; its expansion point merely moves the gradient, so one fit
about the readings' centroid, with columns scaled by their spread, serves every robot that
shares those readings (``Fit``). ``RunningFit`` keeps each run's normal-equation inverse
up to date as the sequential update replaces one reading at a time (docs/cooperative.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missionsim.search.models import quadratic_form
from missionsim.search.spec import SearchSpec

# Status codes of a step.
OK = 0


TOO_FEW = 1


ILL_CONDITIONED = 2


FALLBACK_GRADIENT = 3  # quadratic ill-posed, moved down a linear fit's gradient


FALLBACK_MIN_NORM = 4  # quadratic ill-posed, stepped on the minimum-norm fit


SUBSPACE = 5  # full fit ill-posed; well posed on the span of the readings (search.subspace)


STATUS_NAMES = {OK: "ok", TOO_FEW: "too_few", ILL_CONDITIONED: "ill_conditioned",
                FALLBACK_GRADIENT: "fallback_gradient", FALLBACK_MIN_NORM: "fallback_min_norm",
                SUBSPACE: "subspace"}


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
    return fit_quadratic(points, dummy, mask, spec.max_condition,
                         model=quadratic_form(spec)).well_posed


def row_weights(values: np.ndarray, spec: SearchSpec, of: np.ndarray | None = None
                ) -> np.ndarray | None:
    """The least-squares weights ``spec.weighting`` asks for (None: unweighted).

    ``of`` (B, K): weights of these values only, relative to the rows ``values`` (B, M).
    """
    if spec.weighting == "relative":
        mag = np.abs(values)
        # NOTE: the floor itself is floored at 1e-300: a member with no readings (its
        # padded values all 0, e.g. an Optdata emptied by memory.ttl_s) had a floor of
        # 1e-312, whose reciprocal overflows; any member with a value above 1e-288 gets
        # the same floor, bit for bit, as before
        floor = np.maximum(1e-12 * mag.max(axis=-1, keepdims=True), 1e-300)
        return 1.0 / np.maximum(mag if of is None else np.abs(of), floor)
    return None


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
