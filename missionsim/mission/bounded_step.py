"""The cooperative step solved within the vehicle's operating bounds (``mission.step_bounds``).

The thesis's step is the capped Newton step of the fitted model; the mission then clips
its target into the water box (``manoeuvre.clip_target``: a commanded step cut, a
``step_clipped`` row). A vehicle knows its own operating bounds (the surface, the walls,
the seabed clearance its depth controller keeps), so it can instead solve the step
subproblem within them:

    minimise |y - x*|^2  subject to  lo <= y <= hi,  |y - x| <= D,

with x the believed position, x* the model's minimiser (the uncapped step's target), D the
step cap (``search.max_step_m``, or the trust radius). For the isotropic model
(``search.model: isotropic``, f = c0 + g.p + c2/2 |p|^2, c2 > 0) the model's value is a
function of |y - x*| alone, so this *is* the model's minimiser in the bounds. For a
general quadratic it is only the Euclidean projection of the Newton point, which can be
worse for the model than staying put (H = 0.01 u u' + 100 w w' with u = (1, 1)/sqrt 2,
w = (1, -1)/sqrt 2: from x = (1, 0) towards x* = (0, -1) over x_2 >= 0 the projection
(0, 0) has (y - x*)' H (y - x*) = 50.005, x itself 0.02), so a scenario selecting
``solve`` must fit the isotropic model (``missionsim.cross_checks``).

The solution (KKT of a convex problem; the box is separable, the ball has multiplier
lambda >= 0): ``y_i = clip((x*_i + lambda x_i) / (1 + lambda), lo_i, hi_i)``; with
``s = 1 / (1 + lambda)`` in (0, 1], ``y(s) = clip(x + s (x* - x))``, whose distance from x
grows with s, so the solution is the largest s with ``|y(s) - x| <= D`` (s = 1 when the
projected minimiser is within the cap; bisection otherwise). When even ``clip(x)`` is
farther than D (a belief outside the bounds by more than a step) the step is ``clip(x)``:
the nearest point within them.

Why it matters: a beacon below the seabed clearance has its constrained optimum on the
clearance plane, above it. Cutting the capped step (mostly downward there) leaves only its
small horizontal part, so the vehicle creeps along the plane, and at the optimum every
step, a zero hold included when the belief is below the plane, is cut: its last 10 steps
are "clipped" although it sits where it should. Solved within the bounds, the step slides
along the plane at the full cap towards the point above the beacon and then holds there;
the bound is active in the step (a ``step_bounded`` row, ``bounded_steps``), and nothing
is cut.
"""

from __future__ import annotations

import math

BISECTIONS = 60


def _clip_along(x, v, s, lo, hi) -> list[float]:
    return [min(max(a + s * b, low), high) for a, b, low, high in zip(x, v, lo, hi, strict=True)]


def _dist(a, b) -> float:
    return math.sqrt(sum((p - q) * (p - q) for p, q in zip(a, b, strict=True)))


def bounded_target(x, x_star, lo, hi, radius_m: float) -> list[float]:
    """The point of the box ``lo``-``hi`` within ``radius_m`` of ``x`` nearest ``x_star``
    (plain float sequences of one length; see the module docstring)."""
    x = [float(c) for c in x]
    v = [float(a) - b for a, b in zip(x_star, x, strict=True)]
    lo, hi = [float(c) for c in lo], [float(c) for c in hi]
    full = _clip_along(x, v, 1.0, lo, hi)
    if _dist(full, x) <= radius_m:
        return full
    if _dist(_clip_along(x, v, 0.0, lo, hi), x) >= radius_m:
        return _clip_along(x, v, 0.0, lo, hi)
    a, b = 0.0, 1.0  # |y(a) - x| < radius <= |y(b) - x|
    for _ in range(BISECTIONS):
        mid = 0.5 * (a + b)
        if _dist(_clip_along(x, v, mid, lo, hi), x) <= radius_m:
            a = mid
        else:
            b = mid
    return _clip_along(x, v, a, lo, hi)


def bounded_step(x, step, x_star, box, radius_m: float) -> tuple[list[float], bool]:
    """The step from ``x`` solved within ``box`` = (lo, hi), and whether a bound is active
    (the solution differs from the unbounded ``step``). ``x_star``: the model's minimiser
    (or the rule's own target), ``radius_m``: the cap."""
    target = [float(a) + float(s) for a, s in zip(x, step, strict=True)]
    inside = all(low <= t <= high for t, low, high in zip(target, box[0], box[1], strict=True))
    if inside:
        return [float(s) for s in step], False
    y = bounded_target(x, x_star, box[0], box[1], radius_m)
    return [a - float(b) for a, b in zip(y, x, strict=True)], True
