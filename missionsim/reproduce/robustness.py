"""``missionsim reproduce robustness``: Tables I-XX of the thesis, ours beside theirs.

Every one of the 244 cells is run ``--runs`` times (20 in the thesis) with the point-mass
model of II.C; each cell's runs share their seeds across methods and readings (common
random numbers), so differences between methods are not sampling noise of the starts.
The mean and standard deviation are over the *converged* runs; runs that hit the update
limit are counted in ``unconverged`` and never as converged.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from missionsim.analysis.convergence import wilson
from missionsim.pointmass import RunSpec, simulate
from missionsim.reproduce.thesis_data import robustness_cells, tables
from missionsim.scenario import ErrorSpec, Scenario

#: How the thesis's inconsistent pool geometry is read (docs/interpretation.md).
READINGS = {
    "consistent": {
        "corner": {"kind": "corner", "center_m": [25.0, 25.0, -6.0], "radius_m": 1.0},
        "surround": {"kind": "surround", "radius_m": 15.0},
    },
    "printed": {
        "corner": {"kind": "corner", "center_m": [25.0, 25.0, 6.0], "radius_m": 1.0},
        "surround": {"kind": "surround", "radius_m": 15.0, "center_m": [0.0, 0.0, 6.0]},
    },
}

#: Named cooperative methods (the ``search`` section each stands for).
METHODS = {
    "thesis": {},
    "history": {"method": "history", "history_updates": 8},
    "trust_region": {"method": "trust_region", "history_updates": 8},
    "formation": {"method": "history", "history_updates": 8, "model": "isotropic",
                  "weighting": "relative", "formation_radius_m": 2.0},
    "trilateration": {"method": "history", "history_updates": 8, "model": "range",
                      "source_power_known": True, "formation_radius_m": 2.0},
}

#: The team of the Chapter II simulations. II.C says "a team of 10 robots" once and, in the
#: stopping rule of both configurations, "all 12 robots" twice; eq. 2.5's least squares
#: needs more robots than the 10 coefficients of eq. 2.7 (with 10 the fit interpolates
#: every error). ``--team-size 10`` gives the other reading (docs/interpretation.md).
TEAM_SIZE = 12
_ERRORS = ErrorSpec.model_fields
#: How position error enters (``errors.position_model``) and on which axes: the defaults.
POSITION_MODEL = _ERRORS["position_model"].default
POSITION_AXES = _ERRORS["position_axes"].default


@dataclass(frozen=True)
class Reading:
    """One reading of II.C's open decisions (docs/interpretation.md): the geometry
    (``READINGS``), the team size, and where and on which axes position error enters."""

    geometry: str = "consistent"
    team_size: int = TEAM_SIZE
    position_model: str = POSITION_MODEL
    position_axes: str = POSITION_AXES
    confine: bool = False  # pool.confine_pointmass

    def label(self) -> str:
        return (f"{self.geometry} geometry, {self.team_size} robots, position error "
                f"`{self.position_model}` in {self.position_axes}"
                + (", confined to the pool" if self.confine else ""))


BAND = (0.6, 1.6)
COLUMNS = ["table", "config", "noise_pct", "position_m", "heading_deg", "thesis_mean",
           "thesis_std", "mean", "std", "runs", "unconverged", "lower_bound",
           "ratio_to_bound", "straight_bound", "ratio_to_straight"]
#: The reading of II.C's position error read as it is written ("may think it is at
#: position x but is in fact at x + dx"): every fix off by a new error.
PLAIN_MODEL = "fresh"
#: The other reading shown beside the plain one: the error in arriving at the update
#: point (the thesis's words for navigational error, "may not arrive at the update
#: position exactly").
NAVIGATION_MODEL = "arrival"


def contrast(chosen: Reading) -> Reading:
    """The reading shown beside ``chosen`` in every table: the plain one (``fresh``), or,
    when ``chosen`` is the plain one, ``arrival``."""
    model = NAVIGATION_MODEL if chosen.position_model == PLAIN_MODEL else PLAIN_MODEL
    return replace(chosen, position_model=model)


def is_oracle_variant(reading: Reading) -> bool:
    """Whether the reading gives a robot its true position by definition (``regressors``):
    a reference, never evidence about a method."""
    from missionsim.pointmass.positions import POSITION_MODELS

    return POSITION_MODELS[reading.position_model].oracle_variant


def alternates(chosen: Reading) -> dict[str, Reading]:
    """The other readings an out-of-band cell is shown under, each changing one decision
    of ``chosen``."""
    out = {f"{g} geometry": replace(chosen, geometry=g) for g in READINGS
           if g != chosen.geometry}
    other_team = 10 if chosen.team_size != 10 else TEAM_SIZE
    out[f"{other_team} robots"] = replace(chosen, team_size=other_team)
    for model in ("fresh", "common", "arrival"):
        if model != chosen.position_model:
            out[f"{model} position error"] = replace(chosen, position_model=model)
    if chosen.confine:  # the printed geometry starts above the surface: not confinable
        out = {k: v for k, v in out.items() if v.geometry != "printed"}
    return out


def scenario_for(config: str, method: str = "thesis", seed: int = 2003,
                 max_updates: int = 500, reading: Reading = Reading()) -> Scenario:
    return Scenario.model_validate({
        "name": f"robustness-{config}-{reading.geometry}-{method}", "seed": seed,
        "team": {"size": reading.team_size, "start": READINGS[reading.geometry][config]},
        "search": METHODS[method], "stop": {"radius_m": 5.0, "max_updates": max_updates},
        "errors": {"position_model": reading.position_model,
                   "position_axes": reading.position_axes},
        "pool": {"confine_pointmass": reading.confine},
    })


def run_cells(cells: list[dict], runs: int, *, reading: Reading = Reading(),
              method: str = "thesis", seed: int = 2003, max_updates: int = 500,
              progress=None) -> pd.DataFrame:
    """Run every cell ``runs`` times; one row per cell with our statistics."""
    out = []
    for config in ("corner", "surround"):
        chosen = [(i, c) for i, c in enumerate(cells) if c["config"] == config]
        if not chosen:
            continue
        scenario = scenario_for(config, method, seed, max_updates, reading)
        specs = [RunSpec(c["index"] * runs + j, c["noise_pct"], c["position_m"],
                         c["heading_deg"]) for _, c in chosen for j in range(runs)]
        res = simulate(scenario, specs, progress=progress)
        upd = res.updates.reshape(len(chosen), runs)
        conv = res.converged.reshape(len(chosen), runs)
        bound = res.lower_bound.reshape(len(chosen), runs)
        straight = res.straight_bound.reshape(len(chosen), runs)
        for k, (_, cell) in enumerate(chosen):
            ok = upd[k][conv[k]]
            mean = float(ok.mean()) if ok.size else float("nan")
            lb = float(bound[k].mean())
            out.append({**{c: cell[c] for c in COLUMNS[:7]},
                        "mean": mean,
                        "std": float(ok.std(ddof=1)) if ok.size > 1 else float("nan"),
                        "runs": runs, "unconverged": int((~conv[k]).sum()),
                        "lower_bound": lb, "ratio_to_bound": mean / lb if lb else float("nan"),
                        "straight_bound": float(straight[k].mean()),
                        "ratio_to_straight": mean / float(straight[k].mean())
                        if straight[k].mean() else float("nan")})
    frame = pd.DataFrame(out, columns=COLUMNS)
    ok = frame.runs - frame.unconverged  # the converged fraction beside every mean
    frame["converged_frac"] = ok / frame.runs
    bounds = [wilson(int(k), int(n)) for k, n in zip(ok, frame.runs, strict=True)]
    frame["converged_lo"] = [b[0] for b in bounds]
    frame["converged_hi"] = [b[1] for b in bounds]
    order = {(c["table"], c["noise_pct"], c["position_m"], c["heading_deg"]): c["index"]
             for c in cells}
    frame["_o"] = [order[(r.table, r.noise_pct, r.position_m, r.heading_deg)]
                   for r in frame.itertuples()]
    return frame.sort_values("_o").drop(columns="_o").reset_index(drop=True)


@dataclass(frozen=True)
class RobustnessOptions:
    """The options of a Tables I-XX reproduction, shared by the API and
    ``missionsim reproduce robustness`` (checked on construction: ``ValueError``).

    ``runs`` per cell (at least 2: a standard deviation), the cooperative ``method``
    (``METHODS``), the geometry reading (``READINGS``), the root ``seed``, the update
    limit ``max_updates``, ``team_size`` robots, where position error enters
    (``position_model``, on ``position_axes``), ``confine`` to the pool, and whether
    out-of-band cells are re-run under the other reading (``alternate``).
    """

    runs: int = 20
    method: str = "thesis"
    geometry: str = "consistent"
    seed: int = 2003
    max_updates: int = 500
    team_size: int = TEAM_SIZE
    position_model: str = POSITION_MODEL
    position_axes: str = POSITION_AXES
    confine: bool = False
    alternate: bool = True

    def __post_init__(self):
        problems = []
        if not 2 <= self.runs <= 10**6:
            problems.append(f"runs {self.runs}: at least 2 (a standard deviation needs two "
                            "runs), at most 1,000,000")
        if self.method not in METHODS:
            problems.append(f"method {self.method!r}: one of {', '.join(sorted(METHODS))}")
        if self.geometry not in READINGS:
            problems.append(f"geometry {self.geometry!r}: one of {', '.join(READINGS)}")
        if not 0 <= self.seed < 2**63:
            problems.append(f"seed {self.seed}: must be >= 0 and < 2**63")
        if not 1 <= self.max_updates <= 1_000_000:
            problems.append(f"max_updates {self.max_updates}: must be in 1-1,000,000")
        if not 1 <= self.team_size <= 1000:
            problems.append(f"team_size {self.team_size}: must be in 1-1,000")
        if self.confine and self.geometry == "printed":
            problems.append("confine cannot be used with the printed geometry: its starts "
                            "are 6 m above the surface, outside the pool")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def reading(self) -> Reading:
        """The reading of II.C these options choose."""
        return Reading(self.geometry, self.team_size, self.position_model,
                       self.position_axes, self.confine)

    def command(self) -> str:
        """The ``missionsim reproduce robustness`` command line of these options."""
        return (f"missionsim reproduce robustness --runs {self.runs} --method {self.method} "
                f"--reading {self.geometry} --seed {self.seed} --max-updates "
                f"{self.max_updates} --team-size {self.team_size} --position-model "
                f"{self.position_model} --position-axes {self.position_axes}"
                + (" --confine" if self.confine else "")
                + ("" if self.alternate else " --no-alternate"))

    def reproduce(self, quiet: bool = True) -> dict[str, pd.DataFrame]:
        """:func:`reproduce` with these options."""
        return reproduce(self.runs, method=self.method, reading=self.reading,
                         seed=self.seed, max_updates=self.max_updates,
                         alternate=self.alternate, quiet=quiet)


def all_cells() -> list[dict]:
    return [{**c, "index": i} for i, c in enumerate(robustness_cells())]


def reproduce(runs: int = 20, *, method: str = "thesis", reading: Reading = Reading(),
              seed: int = 2003, max_updates: int = 500, alternate: bool = True,
              quiet: bool = False) -> dict[str, pd.DataFrame]:
    """All of Tables I-XX under ``reading`` and under its ``contrast``: the chosen method
    (``main``, ``other``), the thesis's method beside it (``thesis_method``,
    ``other_thesis_method``), and the cells outside the band re-run under each other
    reading (``alternates``, ``alternate``)."""
    cells = all_cells()
    bar = _bar(len(cells) * runs * (2 if method == "thesis" else 4), quiet)
    second = contrast(reading)
    result = {}
    for prefix, rd in (("", reading), ("other_", second)):
        common = {"seed": seed, "max_updates": max_updates, "reading": rd,
                  "progress": bar.update}
        result["other" if prefix else "main"] = run_cells(cells, runs, method=method,
                                                           **common)
        if method != "thesis":
            result[f"{prefix}thesis_method"] = run_cells(cells, runs, method="thesis",
                                                         **common)
    bar.close()
    base = result.get("thesis_method", result["main"])
    if alternate:
        ratio = base["mean"] / base["thesis_mean"]
        outside = base[~ratio.between(*BAND)]
        if len(outside):
            keys = set(zip(outside.table, outside.noise_pct, outside.position_m,
                           outside.heading_deg, strict=True))
            picked = [c for c in cells if (c["table"], c["noise_pct"], c["position_m"],
                                           c["heading_deg"]) in keys]
            parts = []
            for name, other in alternates(reading).items():
                alt = run_cells(picked, runs, reading=other, method="thesis", seed=seed,
                                max_updates=max_updates)
                parts.append(alt.assign(reading=name))
            result["alternate"] = pd.concat(parts, ignore_index=True)
    return result


def _bar(total, quiet):
    from tqdm import tqdm

    return tqdm(total=total, desc="robustness runs", unit="run", disable=quiet, leave=False)


#: The target of an improved method: its mean within this factor of a bound.
LIMIT = 1.15
#: The bounds a method is measured against, and the column of each ratio.
BOUNDS = {"the perfect-information bound": "ratio_to_bound",
          "the straight flight": "ratio_to_straight"}


def against_bounds(frame: pd.DataFrame, max_position_m: float = 1.0) -> dict[str, dict]:
    """For each bound: the cells with position error <= ``max_position_m``, how many have
    a mean within ``LIMIT`` of it, the largest and median ratio there, the largest of all."""
    small = frame[frame.position_m <= max_position_m]
    return {name: {"cells": len(small), "within": int((small[col] <= LIMIT).sum()),
                   "max": float(small[col].max()), "median": float(small[col].median()),
                   "max_all": float(frame[col].max())}
            for name, col in BOUNDS.items()}


def with_thesis_method(frame: pd.DataFrame, thesis: pd.DataFrame | None) -> pd.DataFrame:
    """``frame`` with the thesis's method's mean and ratios beside it (when given)."""
    out = frame.copy()
    if thesis is not None:
        for col in ("mean", "ratio_to_bound", "ratio_to_straight"):
            out[f"thesis_method_{col}"] = thesis[col].to_numpy()
    return out


def thesis_layout() -> dict:
    """The robustness section of the thesis data (for the report's layout)."""
    return tables()["robustness"]


def finite(x) -> bool:
    return x is not None and not (isinstance(x, float) and np.isnan(x))
