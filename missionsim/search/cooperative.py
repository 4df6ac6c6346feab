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

The parts live in ``quadfit`` (the fit), ``newton`` (the repaired, capped step) and
``rangefit`` (the range fit); this module is their public face, the one the models import.

Speed (docs/cooperative.md): ``RunningFit`` keeps each run's normal-equation inverse up to
date as the sequential update replaces one reading at a time; ``repaired_newton`` takes
the repaired Newton step in closed form (no batched ``eigh``).

Beyond the thesis: ``range_fit`` estimates the light's position from the readings read
as ranges (geometric least squares, robust to the errors in the believed positions that
bias the quadratic fit), the engine of ``--method trilateration``.
"""

from __future__ import annotations

from missionsim.search.newton import (  # noqa: F401
    StepResult,
    cap_step,
    formation_steps,
    newton_step,
    repair_hessian,
    repaired_newton,
    step_from_fit,
    steps_for_centers,
    sym_eigvals_closed_form,
)
from missionsim.search.quadfit import (  # noqa: F401
    FALLBACK_GRADIENT,
    FALLBACK_MIN_NORM,
    ILL_CONDITIONED,
    OK,
    STATUS_NAMES,
    SUBSPACE,
    TOO_FEW,
    Fit,
    RunningFit,
    coefficients_to_model,
    design_matrix,
    fit_linear,
    fit_quadratic,
    n_coefficients,
    row_weights,
    well_posed,
)
from missionsim.search.rangefit import (  # noqa: F401
    range_fit,
    significant_part,
)
