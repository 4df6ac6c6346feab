"""Random cooperative steps: the distribution the planner must always solve.

A step of the cooperative search (ch. VIII) starts wherever the vehicle is, with any
heading, and ends at the next estimate of the source. The distribution drawn here:

* start: position anywhere (the problem is translation invariant), heading uniform in
  [-pi, pi), pitch uniform in [-0.5, 0.5] rad (a step starts at the final pitch of the
  one before, which this distribution bounds to that interval);
* final position: the start plus a direction uniform on the sphere times a radius
  uniform in [0.3, 1.5] m; final pitch uniform in [-0.5, 0.5] rad (final heading free);
* tf: with equal chances the integration-time rule's (eqs. 8.2-8.3, :mod:`timing`),
  1, 2 or 3 s;
* N: integer uniform in [10, 50].

"Restricted to feasible problems" is decided by the reference
(:func:`missionsim.planning.optimality.reference_optimum`): a drawn step that no
reference start solves under the speed bound is left out by the caller, never moved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from missionsim.planning.timing import integration_time

RADIUS_M = (0.3, 1.5)
PITCH_RAD = (-0.5, 0.5)
NODES = (10, 50)
TIMES_S = ("rule", 1.0, 2.0, 3.0)


@dataclass(frozen=True)
class Step:
    """One manoeuvre problem: start and target states [alpha, beta, x, y, z], tf, N."""

    start: np.ndarray
    target: np.ndarray
    tf: float
    nodes: int

    def label(self) -> str:
        s, t = self.start, self.target
        return (f"start [{s[0]:.4f}, {s[1]:.4f}], offset [{t[2] - s[2]:.4f}, "
                f"{t[3] - s[3]:.4f}, {t[4] - s[4]:.4f}], pitch {t[1]:.4f}, tf {self.tf:g}, "
                f"N {self.nodes}")


def step_from(heading, pitch, offset, final_pitch, tf, nodes, origin=(0.0, 0.0, 0.0)) -> Step:
    """A step from its parts; ``tf`` a number or "rule" (the integration-time rule)."""
    start = np.array([heading, pitch, *origin], float)
    target = np.array([0.0, final_pitch, *(np.asarray(origin, float)
                                            + np.asarray(offset, float))])
    tf = integration_time(start, target) if tf == "rule" else float(tf)
    return Step(start, target, tf, int(nodes))


def random_step(rng: np.random.Generator, radius_m=RADIUS_M) -> Step:
    """One step drawn from the distribution above (``radius_m``: the range of the
    offset's length, m; the target distribution's by default, e.g. (0.01, 0.1) for the
    short steps of a search near the source)."""
    direction = rng.normal(size=3)
    direction /= max(np.linalg.norm(direction), 1e-300)
    radius = rng.uniform(*radius_m)
    return step_from(rng.uniform(-np.pi, np.pi), rng.uniform(*PITCH_RAD), radius * direction,
                     rng.uniform(*PITCH_RAD), TIMES_S[int(rng.integers(len(TIMES_S)))],
                     int(rng.integers(NODES[0], NODES[1] + 1)), rng.uniform(-50, 50, size=3))


def random_steps(rng: np.random.Generator, n: int, radius_m=RADIUS_M) -> list[Step]:
    lo, hi = (float(r) for r in radius_m)
    if not (0.0 <= lo <= hi and np.isfinite(hi)):
        raise ValueError(f"radius_m must be 0 <= low <= high (finite), got {radius_m!r}")
    return [random_step(rng, (lo, hi)) for _ in range(n)]
