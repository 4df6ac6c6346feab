"""The vehicle's speed bounds for planners that cannot impose them as constraints.

Costate shooting (V.D) and the genetic algorithm (VI.E) search the initial multipliers of
the unconstrained Hamiltonian system, so their controls come from stationarity alone and
no bound on u3 enters the search. They keep the vehicle's top speed u3 <= u_max
(``VehicleSpec.max_speed_mps``, an estimate: :mod:`missionsim.vehicle.params`) in two
ways, both here: a problem that no control within the bound can solve (the straight-line
distance exceeds u_max tf) is reported infeasible before any search, and a manoeuvre whose
speed exceeds u_max anywhere on its dense time grid is never reported converged.
"""

from __future__ import annotations

import numpy as np

from missionsim.planning.base import Manoeuvre


def check_top_speed(u3_max) -> float | None:
    """``u3_max`` as a float (m/s), or None (no top speed: the thesis's own problem)."""
    if u3_max is None:
        return None
    if isinstance(u3_max, bool) or not isinstance(u3_max, (int, float, np.floating)) \
            or not np.isfinite(u3_max) or u3_max <= 0:
        raise ValueError(f"u3_max must be a finite speed > 0 m/s or None, got {u3_max!r}")
    return float(u3_max)


def unreachable(start, target, tf: float, u3_max: float | None) -> str:
    """Why the target is provably out of reach at top speed ``u3_max`` in ``tf``, or ''.

    Any path from start to target is at least as long as the straight line, and the
    vehicle covers at most u_max tf in ``tf`` seconds.
    """
    if u3_max is None:
        return ""
    dist = float(np.linalg.norm(np.asarray(target[2:5], float) - np.asarray(start[2:5], float)))
    if dist > u3_max * tf * (1.0 + 1e-12):
        return (f"unreachable: distance {dist:.3g} m exceeds max speed {u3_max:g} m/s x "
                f"tf {tf:g} s")
    return ""


def over_speed(u3: np.ndarray, u3_max: float | None) -> str:
    """'' if every speed sample is within ``u3_max``, else the reason a plan fails."""
    if u3_max is None or u3.size == 0:
        return ""
    top = float(np.max(u3))
    return (f"; exceeds the speed bound (max u3 = {top:.3f} > {u3_max:g} m/s)"
            if top > u3_max else "")


def infeasible_manoeuvre(start, tf: float, nodes: int, reason: str, method: str,
                         seconds: float) -> Manoeuvre:
    """The not-converged answer to an unreachable problem: rest at the start, no work."""
    times = np.linspace(0.0, tf, nodes)
    states = np.tile(np.asarray(start, float), (nodes, 1))
    return Manoeuvre(times=times, states=states, controls=np.zeros((nodes, 3)), cost=0.0,
                     iterations=0, constraint_error=float("inf"), converged=False,
                     reason=reason, method=method, seconds=seconds,
                     info={"infeasible": True})
