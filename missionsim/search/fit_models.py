"""The built-in search models (``search.model``): one strategy object per model.

A :class:`FitModel` says what a robot fits to the readings it knows and how. The
point-mass fitter (``missionsim.pointmass.fitting.Fitter``) calls :meth:`FitModel.fit` and
:meth:`FitModel.running` with itself as ``fitter`` (the batch's shared state: ``search``,
``source``, the error levels ``radial_var`` and ``noise``, the warm-start ``estimate``, the
``pool`` bounds and ``need_cond``); the mission's quadratic-Newton step uses
:attr:`FitModel.quadratic_form`. ``problem(scenario)`` is checked when a scenario is
loaded (reported at ``search.model``'s line).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from missionsim.search import cooperative as coop
from missionsim.search.trilateration import RunningTrilateration, trilaterate


class FitModel(ABC):
    """A search model: the fit of one update's readings (see the module docstring)."""

    name = ""
    #: the quadratic form the mission's Newton step fits, or None (point-mass model only)
    quadratic_form: str | None = None
    #: whether a fit's condition estimate means something (recorded by traces)
    records_condition = True

    def problem(self, scenario) -> str | None:
        """Why ``scenario`` cannot use this model (None: it can)."""
        if scenario.model == "mission" and self.quadratic_form is None:
            return (f"{self.name!r} runs in the point-mass model only; the mission's "
                    "cooperative step fits a quadratic (full or isotropic)")
        return None

    @abstractmethod
    def incremental(self, fitter) -> bool:
        """Whether one fit per update can be kept up to date reading by reading."""

    @abstractmethod
    def fit(self, fitter, pts, val, fil, idx):
        """The fits (a batched ``Fit``) of runs ``idx`` to pts (R, M, d), val, fil (R, M)."""

    @abstractmethod
    def running(self, fitter, pts, val, fil, idx):
        """A running fit of the runs ``idx`` (``fit()``, ``replace(slot, ...)``)."""


class Quadratic(FitModel):
    """Least-squares quadratic of eqs. 2.1-2.7: the ``full`` or ``isotropic`` form."""

    def __init__(self, form: str):
        self.name = self.quadratic_form = form

    def incremental(self, fitter) -> bool:
        return True

    def fit(self, fitter, pts, val, fil, idx):
        search = fitter.search
        return coop.fit_quadratic(pts, val, fil, search.max_condition,
                                  coop.row_weights(val, search), self.quadratic_form,
                                  fitter.need_cond)

    def running(self, fitter, pts, val, fil, idx):
        return coop.RunningFit(pts, val, fil, coop.row_weights(val, fitter.search),
                               self.quadratic_form)


class Range(FitModel):
    """Each reading a range to the source: geometric least squares on ``k sqrt(F)``
    (``cooperative.range_fit``), or, with ``source_power_known``, a trilateration."""

    name = "range"
    records_condition = False

    def __init__(self, power_known: bool):
        self.power_known = power_known

    def problem(self, scenario) -> str | None:
        if getattr(scenario.source, "objective", None) != "inverse":
            return ("'range' needs the light's objective 'inverse' (F = 1/G = r^2 / power, "
                    "zero at the source)")
        return super().problem(scenario)

    def incremental(self, fitter) -> bool:
        return self.power_known

    def _trilateration_args(self, fitter, pts, val, fil, idx):
        import numpy as np

        scale = np.full(idx.size, np.sqrt(fitter.source.power))
        return (pts, val, fil, scale, fitter.radial_var[idx], fitter.noise[idx],
                fitter.estimate[idx], True, fitter.pool)

    def fit(self, fitter, pts, val, fil, idx):
        if self.power_known:
            fit, fitter.estimate[idx] = trilaterate(
                *self._trilateration_args(fitter, pts, val, fil, idx))
            return fit
        fit, fitter.estimate[idx] = coop.range_fit(
            pts, val, fil, fitter.radial_var[idx], fitter.noise[idx], fitter.estimate[idx],
            bounds=fitter.pool)
        return fit

    def running(self, fitter, pts, val, fil, idx):
        running = RunningTrilateration(*self._trilateration_args(fitter, pts, val, fil, idx))
        fitter.estimate[idx] = running.estimate()
        return _Tracked(running, fitter.estimate, idx)


class _Tracked:
    """A ``RunningTrilateration`` that writes its estimate back to the fitter's (the next
    update's warm start) after every change."""

    def __init__(self, running, estimate, idx):
        self.running, self.estimate, self.idx = running, estimate, idx

    def fit(self):
        return self.running.fit()

    def replace(self, slot, point, value):
        self.running.replace(slot, point, value)
        self.estimate[self.idx] = self.running.estimate()


def full(options, *, search) -> FitModel:
    """Factory of ``search.model: full``."""
    return Quadratic("full")


def isotropic(options, *, search) -> FitModel:
    """Factory of ``search.model: isotropic``."""
    return Quadratic("isotropic")


def range_model(options, *, search) -> FitModel:
    """Factory of ``search.model: range``."""
    return Range(search.source_power_known)
