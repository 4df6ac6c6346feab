"""The quadratic fit on the subspace the readings span: a rank-aware step, batched.

The fit of eq. 2.5 needs readings that span every direction of the model. A team that
swims straight lanes, each vehicle at its own depth, does not give that: the best readings
of two lanes lie in one plane, those of one lane on a line. In the plane ``n . p = k`` the
columns of the normal gradient component (and, for the general quadratic, of every
curvature term with a normal factor) are constant or zero, so the normal matrix of eq.
2.5 is singular (condition estimate ~1e16) and the thesis's fit is never well posed: the
vehicle either never switches to the cooperative search or steps on the minimum-norm
solution, which carries no information about the missing direction.

What the readings *do* determine is the model restricted to their affine span. Take the
principal frame of the readings' positions (origin o = their centroid, orthonormal axes
V = [v_1 .. v_D] by decreasing spread, from the SVD of the centred positions) and the
first r axes, ``u = V_r' (p - o)``. The restriction of any quadratic to ``o + span(V_r)``
is a quadratic in u (for the isotropic model ``c2/2 |p - s|^2``, again isotropic:
``c2/2 |u - u_s|^2 + const``), so the same least-squares fit of eq. 2.5 in r dimensions
(``quadfit.fit_quadratic``, same model, weights, repair and cap) is exact on that span.
Its Newton step from the vehicle's projected position ``u_c = V_r' (c - o)`` moves the
vehicle parallel to the span, towards the minimiser of the restricted model, by
``V_r s_u``. This is the step the data support, and only that: nothing is assumed about
the directions the readings do not span.

:func:`subspace_steps` keeps the full fit wherever it is well posed (bit for bit the step
of ``newton_step``) and, for the other members, takes the largest r (D - 1, ..., 1)
whose restricted fit is well posed (count >= its coefficients, condition estimate <=
``search.max_condition``). It also returns the first axis *not* used, ``v_{r+1}`` (its
largest component made positive, so the direction does not flip between updates with
nearly the same readings): the least observable direction, along which the mission's
excitation moves the vehicle so that its own readings make it observable
(``missionsim.mission.recovery``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missionsim.search.newton import newton_step
from missionsim.search.quadfit import OK, SUBSPACE, fit_quadratic, n_coefficients
from missionsim.search.spec import SearchSpec


@dataclass(frozen=True)
class SubspaceStep:
    """The batched result of :func:`subspace_steps` (B members)."""

    step: np.ndarray  # (B, D) capped
    status: np.ndarray  # (B,) int: newton_step's codes, SUBSPACE for a restricted fit
    cond: np.ndarray  # (B,) condition estimate of the fit used
    count: np.ndarray  # (B,) readings used
    rank: np.ndarray  # (B,) dimensions of the fit used (D: the full fit)
    unobserved: np.ndarray  # (B, D) unit axis v_{rank+1} (zeros when rank == D)
    repaired: np.ndarray  # (B,) bool: the fit used had no minimum (its Hessian was repaired)


def principal_frame(points: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid (B, D) and principal axes (B, D, D; columns by decreasing spread) of the
    masked positions ``points`` (B, M, D)."""
    w = np.asarray(mask, float)
    count = np.maximum(w.sum(-1), 1.0)
    origin = np.einsum("bm,bmd->bd", w, points) / count[:, None]
    rel = (points - origin[:, None, :]) * w[..., None]
    _, _, vt = np.linalg.svd(rel, full_matrices=True)
    axes = np.swapaxes(vt, -1, -2)
    # a deterministic sign: each axis's largest component positive
    big = np.take_along_axis(axes, np.abs(axes).argmax(axis=-2)[:, None, :], axis=-2)
    return origin, axes * np.where(big < 0, -1.0, 1.0)


def subspace_well_posed(points: np.ndarray, mask: np.ndarray, spec: SearchSpec,
                        min_rank: int = 1) -> np.ndarray:
    """Whether the fit on the span of the readings (of dimension >= ``min_rank``) is
    well posed, for each member; the full fit's rule first (``quadfit.well_posed``)."""
    points = np.asarray(points, float)
    mask = np.asarray(mask, bool)
    dims = points.shape[-1]
    dummy = np.zeros(mask.shape)
    ok = fit_quadratic(points, dummy, mask, spec.max_condition, model=spec.model).well_posed
    if ok.all() or min_rank >= dims:
        return ok
    origin, axes = principal_frame(points, mask)
    rel = points - origin[:, None, :]
    for r in range(dims - 1, min_rank - 1, -1):
        u = np.einsum("bmd,bdr->bmr", rel, axes[:, :, :r])
        ok |= fit_quadratic(u, dummy, mask, spec.max_condition, model=spec.model).well_posed
        if ok.all():
            break
    return ok


def subspace_steps(points: np.ndarray, values: np.ndarray, center: np.ndarray,
                   spec: SearchSpec, mask: np.ndarray | None = None) -> SubspaceStep:
    """The capped step of each member on the largest span its readings determine.

    ``points`` (B, M, D), ``values`` (B, M), ``center`` (B, D) believed positions,
    ``mask`` (B, M). Members whose full fit is well posed get ``newton_step``'s result;
    the others the restricted fit's step (status ``SUBSPACE``), or, when no span of
    dimension >= 1 is well posed, ``newton_step``'s fallback.
    """
    points = np.asarray(points, float)
    values = np.asarray(values, float)
    center = np.asarray(center, float)
    mask = np.ones(values.shape, bool) if mask is None else np.asarray(mask, bool)
    bsz, _, dims = points.shape
    full = newton_step(points, values, center, spec, mask)
    step, status = full.step.copy(), full.status.copy()
    cond, count = full.cond.copy(), full.rank.copy()
    repaired = full.repaired.copy()
    rank = np.full(bsz, dims)
    unobserved = np.zeros((bsz, dims))
    todo = status != OK
    if todo.any():
        idx = np.flatnonzero(todo)
        origin, axes = principal_frame(points[idx], mask[idx])
        rel = points[idx] - origin[:, None, :]
        rel_c = center[idx] - origin
        for r in range(dims - 1, 0, -1):
            if not len(idx):
                break
            sub = axes[:, :, :r]
            u = np.einsum("bmd,bdr->bmr", rel, sub)
            u_c = np.einsum("bd,bdr->br", rel_c, sub)
            res = newton_step(u, values[idx], u_c, spec, mask[idx])
            got = (res.status == OK) & (res.rank >= n_coefficients(r, spec.model))
            if got.any():
                at = idx[got]
                step[at] = np.einsum("bdr,br->bd", sub[got], res.step[got])
                status[at], cond[at], count[at], rank[at] = SUBSPACE, res.cond[got], \
                    res.rank[got], r
                unobserved[at] = axes[got, :, r]
                repaired[at] = res.repaired[got]
            keep = ~got
            idx, origin, axes, rel, rel_c = idx[keep], origin[keep], axes[keep], \
                rel[keep], rel_c[keep]
    return SubspaceStep(step, status, cond, count, rank, unobserved, repaired)
