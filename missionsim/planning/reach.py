"""A certificate of infeasibility: how far the discretised vehicle can get in a direction.

The discretised problem (:mod:`missionsim.planning.discretise`) holds each control constant
on an interval of h = tf / (N - 1) and integrates eq. 5.23 by ``m`` RK4 sub-steps, which
for a constant control is exactly composite Simpson on the 2m + 1 points t_j = j h / 2m
(angles linear in time, position rates free of the position). So interval k moves the
vehicle by exactly

    Delta p_k = u3_k h sum_j omega_j e(alpha_k + j da_k, beta_k + j db_k),

with e(a, b) = (cos b cos a, cos b sin a, -sin b) the nose direction (z down), omega the
Simpson weights (1, 4, 2, ..., 4, 1) / 6m (positive, summing to 1), and da_k = u1_k h / 2m,
db_k = u2_k h / 2m the angle increments between the points. For any unit direction w,

    w . (p_N - p_0) = sum_k u3_k h S_k,    S_k = sum_j omega_j e_kj . w  in [-1, 1],

and u3 S <= g(S) = max(u3_max S, u3_min S), increasing in S. Hence the *support bound*

    w . (p_N - p_0) <= h sum_k g(sup S_k)                                        (1)

where each sup is over what the interval can do on its own (the coupling between
intervals is relaxed, so (1) is an upper bound, never an estimate):

* a middle interval: sup S_k <= 1 (the nose may point along w throughout);
* the first interval starts at the start's nose e(alpha_0, beta_0): S_1 = f(da, db) with
  alpha_j = alpha_0 + j da, beta_j = beta_0 + j db; e is 2 pi-periodic in both angles, so
  with unbounded rates (da, db) ranges over a torus, compact, and the sup is found by
  branch and bound (below);
* the last interval ends at the final pitch beta_T with the heading free: with
  alpha_j = a_T - (2m - j) da and beta_j = beta_T - (2m - j) db the maximum over the free
  a_T is closed form, w_h |sum_j omega_j cos beta_j exp(i (2m - j) da)| - w_z sum_j omega_j
  sin beta_j (w_h, w_z: w's horizontal length and its z), again over a torus.

* under finite turn- or pitch-rate bounds, also: every point of interval k has its angles
  in the box alpha_0 + [lo_1, hi_1] t, beta_0 + [lo_2, hi_2] t over t in [t_k, t_{k+1}], so
  S_k <= the maximum of e . w over that box (a turn that takes time cuts the reach of
  every interval until the nose can point along w).

A target with w . (p_T - p_0) above the bound, for w its own direction, cannot be reached
by any admissible controls: the problem is infeasible, and the numbers say why (a target
behind needs the first interval to turn the nose round, in which it makes little ground
along w). As N grows the bound tends to u3_max tf, the continuous problem's reach with
unbounded turn rates.

**Branch and bound.** Each term e_j . w changes at most at rate j (resp. 2m - j) per unit
change of (da, db) in the Euclidean norm (the angular partials of e are orthogonal with
norms cos b <= 1 and 1), so f is Lipschitz with L = sum_j omega_j j = m (the maximum over
a_T of such functions is too). A cell with centre c and half-diagonal r then has
f <= f(c) + L r; cells whose bound cannot beat the best value found by more than ``tol``
are dropped, the others split in four, until the bound is within ``tol`` of the best
value found. The result is an upper bound of the sup (rigorous up to rounding).
"""

from __future__ import annotations

import numpy as np


def simpson_weights(substeps: int) -> np.ndarray:
    """omega_j, j = 0 .. 2m: composite Simpson on 2m sub-intervals, normalised to sum 1."""
    w = np.ones(2 * substeps + 1)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w / w.sum()


def _first_interval(d, alpha0, beta0, omega, w):
    """S_1 at increments d (..., 2): the first interval's Simpson mean of e . w."""
    j = np.arange(len(omega))
    a = alpha0 + d[..., 0:1] * j
    b = beta0 + d[..., 1:2] * j
    cb = np.cos(b)
    dots = w[0] * np.cos(a) * cb + w[1] * np.sin(a) * cb - w[2] * np.sin(b)
    return dots @ omega


def _last_interval(d, beta_t, omega, w):
    """sup over the final heading of the last interval's Simpson mean of e . w."""
    k = (len(omega) - 1) - np.arange(len(omega))     # 2m - j
    b = beta_t - d[..., 1:2] * k
    wh = float(np.hypot(w[0], w[1]))
    rot = np.exp(1j * d[..., 0:1] * k)
    horizontal = np.abs((omega * np.cos(b) * rot).sum(axis=-1))
    return wh * horizontal - w[2] * (np.sin(b) @ omega)


def torus_sup(f, lipschitz: float, box=None, tol: float = 1e-4, grid: int = 48,
              max_evaluations: int = 200_000):
    """An upper bound of sup f over the box [(lo_a, hi_a), (lo_b, hi_b)] (default: the
    torus [-pi, pi)^2) for f (vectorised over points (n, 2)) Lipschitz with constant
    ``lipschitz`` in the Euclidean norm: (bound, best value found, where). Cells dropped
    had bounds <= best + tol, so the bound is max(bound of the cells left, best + tol)."""
    (la, ha), (lb, hb) = box if box is not None else ((-np.pi, np.pi), (-np.pi, np.pi))
    ca = la + (np.arange(grid) + 0.5) * (ha - la) / grid
    cb = lb + (np.arange(grid) + 0.5) * (hb - lb) / grid
    centres = np.stack(np.meshgrid(ca, cb, indexing="ij"), -1).reshape(-1, 2)
    half = np.array([(ha - la) / grid, (hb - lb) / grid]) / 2.0
    best, arg = -np.inf, centres[0]
    upper = np.inf
    evaluated = 0
    while centres.size:
        values = f(centres)
        evaluated += len(centres)
        i = int(np.argmax(values))
        if values[i] > best:
            best, arg = float(values[i]), centres[i]
        radius = float(np.hypot(*half))
        bounds = values + lipschitz * radius
        upper = float(bounds.max())
        if upper <= best + tol or evaluated + 4 * len(centres) > max_evaluations:
            break
        keep = centres[bounds > best + tol]
        half = half / 2.0
        offsets = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]]) * half
        centres = (keep[:, None, :] + offsets).reshape(-1, 2)
    return max(upper, best + tol), best, arg


def _nose_dot(d, w):
    """e(alpha, beta) . w at angles d (..., 2)."""
    cb = np.cos(d[..., 1])
    return w[0] * np.cos(d[..., 0]) * cb + w[1] * np.sin(d[..., 0]) * cb \
        - w[2] * np.sin(d[..., 1])


def _angle_box(start, lo, hi, t0, t1):
    """The box of (alpha, beta) reachable at some t in [t0, t1] under the rate bounds,
    or None when both angles are free (the whole torus)."""
    box = []
    for i in (0, 1):
        a = start[i] + min(lo[i] * t0, lo[i] * t1)
        b = start[i] + max(hi[i] * t0, hi[i] * t1)
        box.append((-np.pi, np.pi) if not (np.isfinite(a) and np.isfinite(b))
                   or b - a >= 2.0 * np.pi else (float(a), float(b)))
    return None if box == [(-np.pi, np.pi)] * 2 else box


def _increment_box(lo, hi, h, substeps):
    """The (da, db) box the rate bounds allow, or None for the whole torus."""
    box = []
    for i in (0, 1):
        a, b = lo[i] * h / (2 * substeps), hi[i] * h / (2 * substeps)
        if not (np.isfinite(a) and np.isfinite(b)) or b - a >= 2.0 * np.pi:
            box.append((-np.pi, np.pi))
        else:
            box.append((float(a), float(b)))
    return None if box == [(-np.pi, np.pi)] * 2 else box


def support_bound(start, target, tf: float, nodes: int, substeps: int, lo, hi,
                  tol: float = 1e-3) -> dict:
    """Bound (1) along the target's direction w. A dict: ``reach_m`` (the most the
    vehicle can cover along w), ``distance_m``, ``h_s``, ``intervals``, ``u3_max`` and the
    sups of S_k as fractions of a full-speed interval: ``first``, ``last`` and the mean
    over the ``middle`` intervals. ``tol``: the branch and bound's gap on each sup."""
    start, target = np.asarray(start, float), np.asarray(target, float)
    offset = target[2:5] - start[2:5]
    dist = float(np.linalg.norm(offset))
    intervals = nodes - 1
    h = tf / intervals
    vmin, vmax = float(lo[2]), float(hi[2])
    out = {"distance_m": dist, "h_s": h, "intervals": intervals, "u3_max": vmax,
           "first": 1.0, "last": 1.0, "middle": 1.0, "reach_m": vmax * tf}
    if dist == 0.0 or not np.isfinite(vmax):
        return out
    w = offset / dist
    omega = simpson_weights(substeps)
    box = _increment_box(lo, hi, h, substeps)
    sups = np.ones(intervals)
    # Lipschitz constant sum_j omega_j j = sum_j omega_j (2m - j) = m (module docstring)
    sups[0] = torus_sup(lambda d: _first_interval(d, start[0], start[1], omega, w),
                        float(substeps), box, tol)[0]
    sups[-1] = min(sups[-1], torus_sup(lambda d: _last_interval(d, target[1], omega, w),
                                       float(substeps), box, tol)[0])
    if np.isfinite(lo[:2]).any() or np.isfinite(hi[:2]).any():
        for k in range(intervals):  # the rate bounds' angle box of each interval
            angles = _angle_box(start, lo, hi, k * h, (k + 1) * h)
            if angles is not None:  # e . w has Lipschitz constant 1 in the angles
                sups[k] = min(sups[k], torus_sup(lambda d: _nose_dot(d, w), 1.0, angles,
                                                 tol)[0])
    sups = np.minimum(sups, 1.0)
    reach = h * float(np.sum(np.maximum(vmax * sups, vmin * sups)))
    out.update(first=float(sups[0]), last=float(sups[-1]), reach_m=reach,
               middle=float(np.mean(sups[1:-1])) if intervals > 2 else 1.0)
    return out


def needs_bound(dist, tf, intervals, lo, hi) -> np.ndarray:
    """Where :func:`infeasible_reason` can decide, for K problems (distances ``dist`` (K,)
    m, final times ``tf`` (K,), ``intervals`` (K,)): a top speed, a nonzero offset, and,
    unless the turn or pitch rates are bounded, a target farther than u3_max h (N - 3)
    (what the middle intervals alone can cover)."""
    vmax = float(hi[2])
    rates_bounded = bool(np.isfinite(lo[:2]).any() or np.isfinite(hi[:2]).any())
    if not np.isfinite(vmax):
        return np.zeros(len(dist), bool)
    return (dist != 0.0) & (rates_bounded | (dist > vmax * tf / intervals * (intervals - 2)))


def infeasible_reason(start, target, tf: float, nodes: int, substeps: int, lo, hi) -> str:
    """Why no admissible controls reach ``target`` (bound (1) along its direction), or ''.

    With free turn and pitch rates (1) can only decide near the edge of reach, a target
    farther than u3_max h (N - 3) (what the middle intervals alone can cover); closer
    ones are passed without the branch and bound.
    """
    start, target = np.asarray(start, float), np.asarray(target, float)
    vmax = float(hi[2])
    dist = float(np.linalg.norm(target[2:5] - start[2:5]))
    intervals = nodes - 1
    rates_bounded = bool(np.isfinite(lo[:2]).any() or np.isfinite(hi[:2]).any())
    if not needs_bound(np.array([dist]), np.array([tf]), np.array([intervals]), lo, hi)[0]:
        return ""
    b = support_bound(start, target, tf, nodes, substeps, lo, hi)
    if dist <= b["reach_m"] * (1.0 + 1e-9) + 1e-12:
        return ""
    nose = np.array([np.cos(start[0]) * np.cos(start[1]), np.sin(start[0]) * np.cos(start[1]),
                     -np.sin(start[1])])
    off_nose = float(np.degrees(np.arccos(np.clip(nose @ (target[2:5] - start[2:5]) / dist,
                                                  -1.0, 1.0))))
    rates = (f", the middle ones (turn and pitch rates bounded) at most {b['middle']:.3f} on "
             f"average" if rates_bounded else "")
    return (f"infeasible: the target is {dist:.4g} m away, {off_nose:.0f} deg off the start's "
            f"nose, but at most {b['reach_m']:.4g} m can be covered in its direction in tf "
            f"{tf:g} s on {intervals} intervals of {b['h_s']:.4g} s at top speed {vmax:g} m/s "
            f"(support bound): the first interval, turning from the start's nose, makes at "
            f"most {b['first']:.3f} of a full-speed interval along it, the last, ending at "
            f"the final pitch, at most {b['last']:.3f}{rates}")
