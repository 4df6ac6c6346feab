"""Noticing that the cooperative search has gone wrong, and re-acquiring the source.

The thesis's rules (III.E) take every step the fit gives, for as long as the run lasts.
When the readings a vehicle fits stop changing (Optdata keeps the best readings ever
heard, so once the team has left the place where they were taken nothing new enters),
the step is the same every cycle, and it can lead away from the source and into a wall
(``missionsim.analysis.failures``; docs/mission.md). The measures here use only what the
vehicle knows: its believed positions, its own readings, what it received, and its fit's
status.

- **Refusing a degenerate fit** (``refuse_ill_posed``): an update whose fit is not well
  posed (too few readings, or a condition estimate above ``search.max_condition``) takes
  no step, instead of the ``search.fallback`` step (the thesis's pseudo-inverse).
- **The trust radius on the measured objective** (``trust_radius``): after each step the
  vehicle compares its best own reading of the window after the step, ``m_k`` (objective
  value, lower is better), with the one before, ``m_{k-1}``. The measured ratio
  ``rho = (m_{k-1} - m_k) / m_{k-1}`` confirms progress when ``rho >= -progress_tol``;
  then the radius doubles (up to ``search.max_step_m``), otherwise it halves (down to
  ``max_step_m / 16``). Every step is capped at the radius. This is the trust-region
  test with the predicted decrease replaced by "not worse within the noise": the model
  of a stale fit predicts a decrease wherever it points, so only fresh readings can
  refuse its step.
- **The detector** (``progress_cycles`` = K): re-acquire when, K updates in a row, (a)
  the window's best own reading was worse than the previous window's by more than
  ``progress_tol`` (relative; the steps keep getting worse), or there was no positive own
  reading although there had been one in the phase; or (b) the step was clipped at the
  water box; or (c) the fit was refused. Before its first own positive reading in the
  phase (a vehicle that switched on received readings) only (b) and (c) count. A step
  counts as clipped when the water box took more than half its length: a vehicle sliding
  along the floor towards the source keeps most of its step and is making progress. Why
  "worse than the previous window" and not "worse than the best so far": near the source
  the team jostles within a few metres, and a reading twice the best one (1.5 m against
  2 m from the light) is no sign of a lost search: measured on runs 0-9 of the five pool
  scenarios (with ``memory.ttl_s: 140``), "worse than the best by 10 %" re-acquired 21-149
  times per ten runs, "worse than the previous window" 5-20 times. K values in a row
  each worse than the one before happen by chance with probability 1 / (K+1)! for
  exchangeable noise (3e-8 for K = 10).
- **Re-acquisition** (``pattern``): ``spiral`` flies an expanding square (legs s, s, 2s,
  2s, 3s, ...; s = ``spiral_spacing_m``, default the lawnmower's lane spacing) centred on
  the believed position of the best reading in the vehicle's Optdata, at its own depth,
  clipped into the search area, then resumes its lawnmower; ``exhaustive`` resumes the
  lawnmower at once. Optdata is emptied (its rows are what misled the fit), and the
  vehicle switches back to the cooperative phase by the same rule as from the exhaustive
  search (the first insertion after which the fit is well posed).

- **The wall** (``boundary_steps`` = B): a vehicle whose last B steps were all clipped at
  the water box, by any amount, stops pushing into it. If the window after its last step
  was far from the best reading it holds (worse than ``boundary_ratio`` times it, or no
  positive reading at all), it is against a wall away from the best place known: a stale
  fit's constant step, or a fit whose minimiser lies outside the water; it re-acquires
  (reason ``boundary``), and the expanding square starts at that best reading. Otherwise
  it is at the best place known, with the source beyond the wall (a beacon on the seabed
  below the clearance): it holds station for one update (a zero step) and resumes. Either
  way no vehicle takes more than B clipped steps in a row without leaving the wall, so
  with B <= 9 no run can end with a vehicle's last 10 steps all clipped and no
  re-acquisition among them (the classifier's ``pinned``). Why "any amount" here when the
  detector's ``clipped`` needs more than half: sliding along the floor is progress, and
  is stopped only when it goes on for B steps far from the best reading.

- **A fit without a minimum** (``indefinite_fit: best_reading``): when the fitted Hessian
  needed the repair (``search.hessian_repair``), the model has no minimum near the data
  and its repaired step extrapolates: once a team has found the source its Optdata holds
  readings within the sensor noise of each other, the fit's curvature is noise (negative
  in the ocean search's run 8) and the step leads away, where no new reading is good
  enough to enter. A vehicle more than ``search.max_step_m`` from the best reading it
  holds steps towards that reading's believed position instead; within one step it takes
  the repaired step (a local probe whose readings can improve the fit).
  Two refinements: ``leash_alpha`` (off by default; ``missionsim.mission.downhill``) lets
  the repaired step of the isotropic model go when Optdata's readings show a significant
  slope along it and no curvature, and the vehicle is within their extent (the approach,
  far from the source, where a negative curvature estimate is noise and the step is
  steepest descent: docs/mission.md, the leash on the approach); with ``leash_step:
  plane`` the released step is the readings' plane's steepest descent, the unresolved
  negative curvature dropped instead of extrapolated (its repaired step at ``x0``,
  ``-(g + c2 x0)``, pushes away from the readings in proportion to the distance), and
  from beyond the readings' extent it needs the slope at the vehicle
  (``downhill.plane_descent``);
  ``probe_remeasure`` (off by default; on in the bundled pool files) lets the
  probe's own readings enter Optdata as re-measurements: under the best-k rule alone a
  fresh reading at the best place is worse than the luckiest draws held there, so the
  probe could never improve the fit (the 4-AUV drop zone's run 34 on the ideal channel
  swung between the two points until the stale-fit rule gave the fit up).
- **The fit on the span of the readings** (``subspace_fit``, ``excitation_m``;
  ``missionsim.search.subspace``): a fit that is not well posed is made on the span its
  readings determine and the step goes parallel to it, plus an excitation of +e, -2e,
  +e along the least observable direction; the readings of the window after an
  excitation step enter Optdata as re-measurements (``Optdata.remeasure``), since the
  best-k rule would refuse them.

- **A stale fit** (``stale_s``, ``stale_clock``): re-acquire (reason ``stale``) at an
  update at which no row, own or received, has *entered* the vehicle's Optdata for more
  than ``stale_s`` (``stale_clock: entered``, the default; ``measured``: the age of
  Optdata's most recently measured reading, the rule as first landed, which also fires on
  rows that enter late because the channel delayed them). Under the best-k rule this is what
  a fit contradicted by fresh readings looks like: a full Optdata keeps the lowest of all
  the readings it is offered, so when the team has gathered in one small patch its rows
  are the patch's most favourable noise draws (a winner's curse: in the ocean's ideal
  channel, 0.96-0.99 of the place's r^2 under 3 % noise), the fit's minimiser lies among
  them, and every fresh reading there is worse than the worst row: none can enter and tell
  the fit it is wrong. The progress detector misses it (a vehicle holding at the frozen
  minimiser, or swinging between two points, measures exchangeable noise, never K worse
  windows in a row), and so do the wall rule (no wall) and the indefinite-fit rule (its
  probe's readings are refused by the same best-k rule). Unlike ``memory.ttl_s`` (an age
  since measured) nothing is forgotten while rows are still entering: on the ``entered``
  clock a fit is given up only after ``stale_s`` without an insertion (whether the rows
  that did enter improved it is not judged). ``stale_clock: entered_mean`` (opt-in) reads
  the mean, over Optdata's rows, of the time since each entered: the best-k rule keeps
  the luckiest old rows while fresh ones still churn through its worst places, and a
  trickle of entries resets the ``entered`` clock but hardly moves the mean. Under large
  position errors (1.6 m) the general quadratic fitted to such rows held pool teams 5-9 m
  from the light with rows entering every few seconds and the rows' mean age past
  ``stale_s`` (docs/mission.md, the mission fuzzer). The mean entry age is never below the
  ``entered`` clock's age, so this clock fires whenever that one does, and earlier.

All off by default (``progress_cycles: null``, ``refuse_ill_posed: false``,
``trust_radius: false``, ``boundary_steps: null``, ``subspace_fit: false``,
``indefinite_fit: repair``, ``stale_s: null``): the thesis's rules, with events identical
to the code before these measures existed.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from missionsim.registry import Registry, declare
from missionsim.spec import FieldError, Spec

MIN_RADIUS_FRACTION = 1.0 / 16.0
#: the improved rules of the bundled pool scenarios, as ``--set`` overrides: what to add to a
#: scenario that keeps the thesis's rules (``scenarios/thesis/*``) to compare like with like
IMPROVED_RULES = {"mission.recovery.progress_cycles": 15, "mission.recovery.boundary_steps": 8,
                  "mission.recovery.subspace_fit": True,
                  "mission.recovery.indefinite_fit": "best_reading",
                  "mission.recovery.stale_s": 280.0, "mission.recovery.probe_remeasure": True}


class RecoverySpec(Spec):
    """When a cooperative vehicle gives up its fit and re-acquires the source."""

    kind: Literal["reacquire"] = Field(
        "reacquire", description="the recovery policy (registry RECOVERY_POLICIES): "
        "'reacquire' = the measures below, each off by default (then the thesis's rules); "
        "'thesis' = the thesis's rules with no options")
    refuse_ill_posed: bool = Field(
        False, description="an update whose fit is not well posed takes no step (instead of "
        "search.fallback's step); counts towards the detector")
    trust_radius: bool = Field(
        False, description="cap each step at a radius that halves when the window after "
        "the previous step measured worse (by more than progress_tol) and doubles, up to "
        "search.max_step_m, when it did not")
    progress_cycles: int | None = Field(
        None, ge=1, le=1_000_000, description="re-acquire after this many updates in a row "
        "of no progress (own best reading worse than the previous window's by more than "
        "progress_tol, or none after some), clipped steps, or refused fits; null = never "
        "(the thesis)")
    progress_tol: float = Field(
        0.0, ge=0, le=1e6, description="relative tolerance of the progress tests (objective "
        "values: 0.1 = a reading up to 10 % worse than the previous window's counts as no worse)")
    pattern: Literal["spiral", "exhaustive"] = Field(
        "spiral", description="re-acquisition: an expanding square about the best reading "
        "held, then the lawnmower ('spiral'), or the lawnmower at once ('exhaustive')")
    spiral_spacing_m: float | None = Field(
        None, gt=0, le=1e6, description="leg spacing of the expanding square (m); null = "
        "mission.exhaustive.spacing_m")
    boundary_steps: int | None = Field(
        None, ge=1, le=1_000_000, description="after this many updates in a row whose step "
        "was clipped at the water box (by any amount) the vehicle stops pushing: it "
        "re-acquires when the window after the last step was worse than boundary_ratio x "
        "the best reading it holds (or had no reading), else holds station for one update; "
        "null = never (the thesis). At most 9 means no vehicle's last 10 steps are all "
        "clipped without a re-acquisition")
    boundary_ratio: float = Field(
        2.0, ge=1, le=1e12, description="boundary_steps: 'far from the best place known' "
        "means a window best worse than the best held reading by more than (ratio - 1) "
        "times its magnitude (objective values: 2 = twice the best 1/G, 1.41x its range)")
    indefinite_fit: Literal["repair", "best_reading"] = Field(
        "repair", description="a fit with no minimum (its Hessian needed search."
        "hessian_repair): 'repair' steps on the repaired model (the thesis); "
        "'best_reading' steps towards the best reading held when the vehicle is more than "
        "search.max_step_m from it, so a stale fit cannot lead it away")
    leash_alpha: float = Field(
        0.0, ge=0, lt=0.5, description="indefinite_fit: best_reading, isotropic model: "
        "the leash lets the repaired (steepest-descent) step go when Optdata's readings "
        "show the objective falling along it and resolve no curvature, from within the "
        "readings' extent (leverage hull; the weighted least-squares plane's slope at "
        "Scheffe's simultaneous level for a direction chosen from the readings, partial F "
        "test of the curvature term, both at this level, e.g. 0.01: "
        "missionsim.mission.downhill); with leash_step: plane the curvature test is "
        "dropped and the step is the plane's own; 0 = never, the default (the leash as "
        "first defined)")
    leash_step: Literal["repaired", "plane"] = Field(
        "repaired", description="leash_alpha: the step the release takes: 'repaired' = the "
        "repaired model's (steepest descent at the vehicle, -(g + c2 x0)), released from "
        "within the readings' extent only (the rule as first revised); 'plane' = the "
        "weighted least-squares plane's steepest descent -g, a step of search.max_step_m "
        "(less only where the trust radius cuts it), "
        "released when the plane falls along -g and the vehicle is within the readings' "
        "extent or the isotropic fit's slope at the vehicle along -g is significant (both "
        "at leash_alpha; missionsim.mission.downhill.plane_descent): the unresolved "
        "negative curvature is dropped, not extrapolated. At leash_alpha 0 nothing is "
        "released, whatever the step (0 turns the release off)")
    probe_remeasure: bool = Field(
        False, description="indefinite_fit: best_reading: the window after a repaired step "
        "taken within one step of the best reading (a probe) offers the vehicle's own "
        "readings to Optdata as re-measurements (Optdata.remeasure: they replace the worst "
        "row), as after an excitation step; false = the best-k rule (the rule as first "
        "defined), the default: on in the bundled pool files, off in the ocean files, where "
        "it made paired runs slower and left runs pinned (docs/mission.md, the probe's "
        "readings)")
    subspace_fit: bool = Field(
        False, description="where the fit of Optdata is not well posed, fit it on the span "
        "its readings determine (missionsim.search.subspace) and step parallel to it; the "
        "phase switch then needs a well-posed fit on a span of dimension >= dims - 1")
    excitation_m: float | None = Field(
        None, ge=0, le=1e6, description="subspace_fit: the step also moves this far along "
        "the least observable direction, in the pattern +e, -2e, +e (three levels, so "
        "the vehicle's own readings make it observable); null = search.max_step_m / 4, "
        "0 = none")
    stale_s: float | None = Field(
        None, gt=0, le=1e8, description="re-acquire (reason 'stale') at an update whose "
        "Optdata's newest row is older than this (s) on the clock stale_clock; null = never "
        "(the thesis)")
    stale_clock: Literal["entered", "measured", "entered_mean"] = Field(
        "entered", description="stale_s's clock: 'entered' = the time since a row (own or "
        "received) last entered this vehicle's Optdata (a fit nothing enters any more); "
        "'measured' = the age of Optdata's most recently measured reading (sample times "
        "carried in the packets: a late-arriving reading is already old when it enters); "
        "'entered_mean' = the mean over Optdata's rows of the time since each entered (a "
        "fit held by old rows while fresh ones churn through its worst places)")

    @model_validator(mode="after")
    def _leash_alpha_needs_the_leash(self) -> RecoverySpec:
        if self.leash_alpha > 0.0 and self.indefinite_fit != "best_reading":
            raise FieldError("leash_alpha", f"{self.leash_alpha:g} releases the leash of "
                             "indefinite_fit: best_reading, but indefinite_fit is "
                             f"{self.indefinite_fit!r} (no leash to release: every repaired "
                             "step is taken): set indefinite_fit: best_reading, or "
                             "leash_alpha: 0")
        return self


class ThesisRecoverySpec(Spec):
    """The thesis's rules (III.E): every step the fit gives is taken, for the whole run."""

    kind: Literal["thesis"] = Field("thesis", description="the recovery policy")
    # every measure of ``RecoverySpec`` off, fixed (not scenario options)
    refuse_ill_posed: ClassVar[bool] = False
    trust_radius: ClassVar[bool] = False
    progress_cycles: ClassVar[None] = None
    progress_tol: ClassVar[float] = 0.0
    pattern: ClassVar[str] = "spiral"
    spiral_spacing_m: ClassVar[None] = None
    boundary_steps: ClassVar[None] = None
    boundary_ratio: ClassVar[float] = 2.0
    indefinite_fit: ClassVar[str] = "repair"
    leash_alpha: ClassVar[float] = 0.0
    leash_step: ClassVar[str] = "repaired"
    probe_remeasure: ClassVar[bool] = False
    subspace_fit: ClassVar[bool] = False
    excitation_m: ClassVar[None] = None
    stale_s: ClassVar[None] = None
    stale_clock: ClassVar[str] = "entered"


class Progress:
    """One vehicle's detector state (see the module docstring)."""

    __slots__ = ("spec", "max_step_m", "radius_m", "best", "last", "worse", "clipped",
                 "refused", "walled", "window")

    def __init__(self, spec: RecoverySpec, max_step_m: float):
        self.spec = spec
        self.max_step_m = float(max_step_m)
        self.reset()

    def reset(self) -> None:
        """A fresh cooperative phase: no reference reading, full radius, no streaks."""
        self.radius_m = self.max_step_m
        self.best = math.inf
        self.last = math.nan
        self.window = math.inf
        self.worse = self.clipped = self.refused = self.walled = 0

    def observe(self, window_best: float) -> None:
        """The best own objective value of the window that just ended (inf: none)."""
        tol = self.spec.progress_tol
        self.window = window_best
        if math.isfinite(window_best):
            if math.isfinite(self.last) and window_best > self.last * (1.0 + tol):
                self.worse += 1
            else:
                self.worse = 0
            if self.spec.trust_radius and math.isfinite(self.last):
                if window_best > self.last * (1.0 + tol):
                    self.radius_m = max(self.radius_m * 0.5,
                                        self.max_step_m * MIN_RADIUS_FRACTION)
                else:
                    self.radius_m = min(self.radius_m * 2.0, self.max_step_m)
            self.best = min(self.best, window_best)
            self.last = window_best
        elif math.isfinite(self.best):
            self.worse += 1
            self.last = math.nan

    def step_outcome(self, clipped: bool, refused: bool, walled: bool = False) -> None:
        """The step just taken: ``clipped`` = the wall took more than half of it,
        ``walled`` = it was clipped at all, ``refused`` = its fit was refused."""
        self.clipped = self.clipped + 1 if clipped else 0
        self.refused = self.refused + 1 if refused else 0
        self.walled = self.walled + 1 if walled else 0

    def at_wall(self, held_best: float | None) -> str:
        """What a vehicle whose last ``boundary_steps`` steps were all clipped does now:
        'reacquire' when its last window was far from the best reading it holds
        (``held_best``, objective value; or had no reading), else 'hold'; '' when the
        rule is off or the streak is shorter."""
        b = self.spec.boundary_steps
        if b is None or self.walled < b:
            return ""
        w = self.window
        if not math.isfinite(w):
            return "reacquire"
        if held_best is not None and w - held_best > (self.spec.boundary_ratio - 1.0) \
                * abs(held_best):
            return "reacquire"
        return "hold"

    def stale(self, measured_age_s: float, entered_age_s: float,
              mean_entered_age_s: float = math.nan) -> bool:
        """Whether the fit is stale: the age on the clock ``stale_clock`` is more than
        ``stale_s`` (False when the rule is off, or the age is NaN). ``measured_age_s``:
        the age of Optdata's most recently measured reading; ``entered_age_s``: the time
        since a row last entered Optdata; ``mean_entered_age_s``: the mean over Optdata's
        rows of the time since each entered (never below ``entered_age_s``). The caller
        asks only when Optdata holds rows."""
        s = self.spec.stale_s
        if s is None:
            return False
        age = {"entered": entered_age_s, "measured": measured_age_s,
               "entered_mean": mean_entered_age_s}[self.spec.stale_clock]
        return age > s

    def give_up(self) -> str:
        """Why the vehicle should re-acquire now ('' = it should not)."""
        k = self.spec.progress_cycles
        if k is None:
            return ""
        for name in ("worse", "clipped", "refused"):
            if getattr(self, name) >= k:
                return {"worse": "no_progress", "clipped": "clipped",
                        "refused": "refused_fit"}[name]
        return ""


def expanding_square(center, spacing_m: float, low_xy, high_xy) -> np.ndarray:
    """Waypoints (K, D) of an expanding square about ``center`` (D = 2 or 3), clipped
    into the area ``low_xy``-``high_xy``; z stays at the centre's.

    Legs of length s, s, 2s, 2s, 3s, ... turning left (east, north, west, south, ...), until
    the square's half-width exceeds the area's largest extent from the centre.
    """
    c = np.asarray(center, float)
    low, high = np.asarray(low_xy, float), np.asarray(high_xy, float)
    reach = float(np.max(np.maximum(np.abs(c[:2] - low), np.abs(high - c[:2]))))
    dirs = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
    p = c.copy()
    points = []
    k = 0
    while True:
        length = spacing_m * (k // 2 + 1)
        if length / 2.0 > reach + spacing_m:
            break
        d = dirs[k % 4]
        p = p.copy()
        p[0] += d[0] * length
        p[1] += d[1] * length
        q = p.copy()
        q[:2] = np.minimum(np.maximum(q[:2], low), high)
        if not points or np.any(np.abs(q - points[-1]) > 1e-9):
            points.append(q)
        k += 1
    return np.array(points).reshape(-1, len(c))


def _progress(spec, *, max_step_m: float) -> Progress:
    return Progress(spec, max_step_m)


def _builtins() -> None:
    declare(RECOVERY_POLICIES, [("reacquire", RecoverySpec, _progress),
                                ("thesis", ThesisRecoverySpec, _progress)])


#: The recovery-policy registry (``mission.recovery``, chosen by ``kind``; a section
#: without one is ``reacquire``, whose defaults are the thesis's rules, so scenarios
#: written before the registry load unchanged). A factory
#: ``factory(options, max_step_m=...)`` builds one vehicle's policy state, a
#: :class:`Progress` (or a subclass): the vehicle calls its ``observe``,
#: ``step_outcome``, ``give_up``, ``at_wall`` and ``radius_m``, and reads the options'
#: fields named in ``RecoverySpec`` (a policy without some of them gives them as class
#: attributes, as ``ThesisRecoverySpec`` does). A plug-in::
#:
#:     RECOVERY_POLICIES.add("mine", MySpec, lambda spec, *, max_step_m: MyProgress(...))
RECOVERY_POLICIES = Registry("recovery policy", key="kind", builtins=_builtins,
                             default="reacquire")
RecoveryPolicy = RECOVERY_POLICIES.field()
