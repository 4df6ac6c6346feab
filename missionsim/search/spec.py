"""The scenario's ``search`` section: how the cooperative quadratic-Newton step is made."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from missionsim.quantities import MAX_EXTENT_M, MAX_TIME_S
from missionsim.registry import named_part
from missionsim.search.methods import SEARCH_METHODS
from missionsim.search.models import SEARCH_MODELS
from missionsim.spec import Spec

Repair = Literal["flip", "clip", "shift", "gradient"]
Method = str  # a name of the search-method registry (missionsim.search.methods)


class SearchSpec(Spec):
    """Cooperative search (II.A-B, eqs. 2.1-2.7) and its improvements.

    ``method``: ``thesis`` fits the readings of the current update only (the thesis's
    method); ``history`` fits every reading of the last ``history_updates`` updates
    (readings of a stationary source stay valid after the robot has moved on, and their
    independent position and sensor errors average out); ``trust_region`` is ``history``
    with the Hessian regularised so the step never leaves a ball where the model is trusted.
    ``model: range`` (with ``history`` and formation keeping) reads each reading as a
    range to the source and trilaterates it (``cooperative.range_fit``); with
    ``source_power_known`` it is the ``trilateration`` method of docs/cooperative.md.
    """

    method: Method = Field("thesis", description="thesis | history | trust_region (the "
                           "search-method registry, plus any plug-in)")
    method_options: SEARCH_METHODS.options_field("method") = Field(
        default_factory=dict, description="options of the search method, checked by its "
        "options model (the built-ins have none: they use this section's shared fields)")
    model: str = Field(
        "full", description="the search-model registry, plus any plug-in: full: the "
        "general quadratic of eqs. 2.1/2.7 (6 / 10 coefficients); isotropic: a + g.(p-c) "
        "+ c2/2 |p-c|^2 (D + 2 coefficients), the exact form of 1/G = r^2 for a point "
        "source in a homogeneous medium; range (point-mass model only): |p - s|^2 / k^2 "
        "fitted by geometric least squares on the ranges k sqrt(F), with the residuals "
        "weighted by the known error levels (needs F(source) = 0: the objective 1/G; see "
        "cooperative.range_fit)")
    model_options: SEARCH_MODELS.options_field("model") = Field(
        default_factory=dict, description="options of the search model, checked by its "
        "options model (the built-ins have none)")
    source_power_known: bool = Field(
        False, description="model range: the source's power (its reading at 1 m, e.g. a "
        "beacon's specified source level) is known, so each reading is an absolute range "
        "and the fit a trilateration; false: the scale is fitted too (a flat formation "
        "then confounds it with the source's offset from the formation's plane)")
    source_in_pool: bool = Field(
        True, description="model range: keep the source estimate inside the scenario's "
        "pool (the source is in the water, between surface and bottom)")
    max_step_m: float = Field(1.0, gt=0, le=MAX_EXTENT_M,
                              description="cap on the length of one update (m)")
    hessian_repair: Repair = Field(
        "flip", description="flip: |eigenvalues| when min eig < repair_tol (II.A); clip: "
        "eigenvalues raised to repair_tol; shift: H + tau*I so min eig >= repair_tol; "
        "gradient: a capped steepest-descent step whenever H is not positive definite")
    repair_tol: float = Field(0.01, gt=0, le=1e12, description="eigenvalue threshold of the repair "
                              "(objective units / m^2); the thesis's tol = 0.01")
    max_condition: float = Field(
        1e10, gt=1, le=1e15, description="fits whose scaled normal matrix has a larger condition "
        "estimate are ill-posed: the step falls back (see ``fallback``)")
    fallback: Literal["min_norm", "gradient", "hold"] = Field(
        "min_norm", description="ill-posed quadratic fit (rank-deficient or condition above "
        "max_condition): 'min_norm' steps on the minimum-norm least-squares fit (what "
        "Matlab's pinv gives; the step is still capped), 'gradient' moves max_step_m down "
        "the gradient of a least-squares plane (if that is well posed), 'hold' stays put")
    weighting: Literal["none", "relative"] = Field(
        "none", description="least-squares row weights: none (eq. 2.5) or relative, 1/|F|, "
        "the right weights when the noise is a percentage of the reading")
    history_updates: int = Field(
        8, ge=1, le=1000, description="history/trust_region: how many past updates' "
        "readings to fit (at most 1,000: the point-mass model keeps them all in memory)")
    formation_radius_m: float | None = Field(
        None, gt=0, le=MAX_EXTENT_M,
        description="formation keeping (off when null): each robot aims at the "
        "model's minimiser plus its offset from the team's centroid, the offsets shrunk so "
        "the formation is at most this radius; keeps the readings spread so the fit stays "
        "well posed instead of the team collapsing onto one point")
    update_period_s: float = Field(
        1.0, gt=0, le=MAX_TIME_S,
        description="point-mass model: simulated time one update stands for (s)")
    update_order: Literal["sequential", "simultaneous"] = Field(
        "sequential", description="sequential: robots move one after another within an "
        "update, each using the latest readings (II.A: 'move robot i ... then the next "
        "robot'); simultaneous: all robots fit the same readings, then all move")

    _method, _method_options = named_part(lambda: SEARCH_METHODS, "method", "method_options")
    _model, _model_options = named_part(lambda: SEARCH_MODELS, "model", "model_options")
