"""How a point-mass robot turns the readings it knows into a step: the fit of the
scenario's ``search`` section (quadratic or range), its condition estimate, and the
capped step with the fallbacks for ill-posed fits."""

from __future__ import annotations

import numpy as np

from missionsim.search import cooperative as coop
from missionsim.search.models import search_model


class Fitter:
    """The fits of one batch (``search`` of ``scenario``): the shared state the search
    model (``search.model``, a ``missionsim.search.fit_models.FitModel``) fits with, and
    each run's source estimate for the range model, the warm start of its next fit.

    NOTE: the condition estimate costs more than the fit; the min_norm fallback steps on
    the same solution whatever it is, so the dynamics compute it only where it matters.
    A trace records it from a separate fit of the same readings, so that the dynamics
    (and so every result) are the same with and without a trace.
    """

    def __init__(self, scenario, noise_frac: np.ndarray, position_m: np.ndarray,
                 trace: bool):
        search, source = scenario.search, scenario.source
        self.search, self.source = search, source
        self.model = search_model(search)
        problem = self.model.problem(scenario)
        if problem is not None:
            raise ValueError(f"search.model: {problem}")
        self.need_cond = search.fallback != "min_norm"
        self.record_cond = trace and not self.need_cond and self.model.records_condition
        # the range model: the robots know their instruments' error levels (radial variance
        # of a uniform +-a position error per axis: a^2 / 3, 2/3 of it when only x and y
        # are off).
        xy_only = scenario.errors.position_axes == "xy"
        dims = scenario.dims
        self.noise = noise_frac
        self.radial_var = position_m**2 / 3 * (2 / 3 if xy_only and dims == 3 else 1.0)
        self.estimate = np.full((len(noise_frac), dims + 1), np.nan)
        self.pool = ((scenario.pool.low_m, scenario.pool.high_m)
                     if search.source_in_pool else None)

    @property
    def incremental(self) -> bool:
        """Whether the sequential update keeps one fit per update up to date reading by
        reading (a ``RunningFit``, or a ``RunningTrilateration``): no condition estimate,
        and a model that can."""
        return (not self.need_cond and self.search.update_order == "sequential"
                and self.model.incremental(self))

    def fit(self, pts, val, fil, idx):
        """The fit of the runs ``idx`` to their readings (pts (R, M, d), val, fil (R, M))."""
        return self.model.fit(self, pts, val, fil, idx)

    def cond(self, fit, pts, val, fil):
        """The condition estimate to record for a fit (NaN when nothing records it)."""
        if not self.record_cond:
            return fit.cond
        search = self.search
        return coop.fit_quadratic(pts, val, fil, search.max_condition,
                                  coop.row_weights(val, search), self.model.quadratic_form,
                                  True).cond

    def running(self, pts, val, fil, idx):
        """The fit of one update kept up to date as its readings are replaced, or None
        when the fits are not incremental."""
        if not self.incremental:
            return None
        return self.model.running(self, pts, val, fil, idx)

    def replace(self, running, slot, pts, val, fil):
        """Replace row ``slot`` of ``running`` by the new reading; refit the stale runs."""
        if not isinstance(running, coop.RunningFit):
            running.replace(slot, pts[:, slot], val[:, slot])
            return
        stale = running.replace(slot, pts[:, slot], val[:, slot],
                                _new_weight(val, slot, self.search))
        if stale.any():
            running.refresh(stale, pts[stale], val[stale], fil[stale],
                            coop.row_weights(val[stale], self.search))

    def step(self, fit, centres, team, pts, val, fil):
        """The capped steps (R, k, d) at ``centres`` (R, k, d); ``team`` (R, n, d) the
        believed positions formation keeping holds together."""
        search = self.search
        if search.formation_radius_m is not None:
            step = coop.formation_steps(fit, centres, team, search)[0]
        else:
            step = coop.steps_for_centers(fit, centres, search)[0]
        return _fallback(step, fit, pts, val, fil, search)


def _new_weight(values, slot, search):
    w = coop.row_weights(values, search, of=values[:, slot: slot + 1])
    return None if w is None else w[:, 0]


def _fallback(step, fit, points, values, filled, search):
    """Ill-posed fits: a capped step down a least-squares plane's gradient, or hold."""
    bad = ~fit.well_posed
    if not bad.any() or search.fallback == "min_norm":
        enough = fit.count >= points.shape[-1] + 1
        return np.where(enough[:, None, None], step, 0.0)
    step = np.where(bad[:, None, None], 0.0, step)
    if search.fallback == "gradient":
        grad, ok = coop.fit_linear(points, values, filled, search.max_condition)
        use = bad & ok
        unit = -grad / np.maximum(np.linalg.norm(grad, axis=-1, keepdims=True), 1e-300)
        step = np.where(use[:, None, None], unit[:, None, :] * search.max_step_m, step)
    return step
