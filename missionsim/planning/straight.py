"""The simple default planner: turn to face the target, then swim straight at a set speed.

Phase 1 turns heading and pitch on the spot (u3 = 0) at the set turn rate until the
nose points at the target; phase 2 swims the distance at ``speed_m_s``; phase 3 pitches
on the spot to the target's pitch (the thesis's manoeuvres end level, beta = 0). The
states follow eq. 5.23 exactly (the phases are solved in closed form), so the
manoeuvre is a valid ``Manoeuvre`` the mission can execute; it is not optimal and it
ignores the forward-motion bound while turning. Its duration is
turn time + distance / speed + pitch time; the requested ``tf`` is not used.

NOTE (speed): the mission plans one manoeuvre per vehicle per cycle, so ``plan`` works on
plain Python floats (the node fractions are precomputed once) and builds each output
array with a single ``np.array`` call on a flat list. The arithmetic is the same, operation for
operation, as the earlier numpy version, so the nodes are bit-identical; only ``cost``,
now summed in closed form per phase (|u|^2 * duration), may differ in the last bits.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from missionsim.planning.base import Manoeuvre

_TWO_PI = 2.0 * math.pi


def _wrap(angle: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle + math.pi) % _TWO_PI - math.pi


@dataclass
class StraightPlanner:
    """Turn-then-straight planner. ``nodes_per_phase`` nodes sample each phase."""

    speed_m_s: float = 1.0
    turn_rate_rad_s: float = 1.0
    pitch_rate_rad_s: float = 1.0
    nodes_per_phase: int = 5
    name: str = "straight"
    _fractions: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for label in ("speed_m_s", "turn_rate_rad_s", "pitch_rate_rad_s"):
            value = getattr(self, label)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be finite and > 0, got {value}")
        if self.nodes_per_phase < 2:
            raise ValueError("nodes_per_phase must be >= 2")
        div = self.nodes_per_phase - 1
        step = 1.0 / div  # the fractions of np.linspace(0, 1, n)[1:], exactly
        self._fractions = tuple(i * step for i in range(1, div)) + (1.0,)

    def plan(self, start, target, tf: float | None = None) -> Manoeuvre:
        t0 = time.perf_counter()
        q = np.asarray(start, dtype=float).reshape(5).tolist()
        goal = np.asarray(target, dtype=float).reshape(5).tolist()
        if not (all(map(math.isfinite, q)) and all(map(math.isfinite, goal[1:]))):
            raise ValueError("start and target pitch/position must be finite")
        heading, pitch, dist = self._aim(q, goal)
        d_alpha = _wrap(heading - q[0])
        d_beta1 = pitch - q[1]
        d_beta2 = goal[1] - pitch
        t_turn = max(abs(d_alpha) / self.turn_rate_rad_s, abs(d_beta1) / self.pitch_rate_rad_s)
        t_swim = dist / self.speed_m_s
        t_pitch = abs(d_beta2) / self.pitch_rate_rad_s
        times, states, controls, cost = self._nodes(
            q, ((t_turn, d_alpha, d_beta1, 0.0), (t_swim, 0.0, 0.0, dist),
                (t_pitch, 0.0, d_beta2, 0.0)))
        last = states[-5:]
        error = max(abs(last[k] - goal[k]) for k in range(1, 5))
        return Manoeuvre(times=np.array(times), states=np.array(states).reshape(-1, 5),
                         controls=np.array(controls).reshape(-1, 3), cost=cost,
                         iterations=0, constraint_error=error, converged=True,
                         reason="closed form: turn, swim straight, pitch", method=self.name,
                         seconds=time.perf_counter() - t0,
                         info={"turn_s": t_turn, "swim_s": t_swim, "pitch_s": t_pitch})

    @staticmethod
    def _aim(q: list[float], goal: list[float]) -> tuple[float, float, float]:
        """(heading, pitch, distance) of the straight line to the target (eq. 5.23 signs)."""
        dx, dy, dz = goal[2] - q[2], goal[3] - q[3], goal[4] - q[4]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if dist > 0:
            heading = math.atan2(dy, dx)
            pitch = -math.asin(min(max(dz / dist, -1.0), 1.0))  # z' = -u3 sin b
        else:
            heading, pitch = q[0], q[1]
        # NOTE: np.hypot (C libm), not math.hypot, whose rounding differs in the last bit
        if np.hypot(dx, dy) < 1e-12 * max(dist, 1.0):
            heading = q[0]  # straight up or down: keep the heading
        return heading, pitch, dist

    def _nodes(self, q: list[float], phases):
        """Node times, states and piecewise-constant controls (flat lists, row after row)
        of the phases, and the cost."""
        times, states, controls, cost = [0.0], list(q), [], 0.0
        t = 0.0
        fractions = self._fractions
        for duration, da, db, dp in phases:
            if duration <= 0:
                continue
            u = [da / duration, db / duration, dp / duration]
            cost += (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * duration
            a0, b0, x0, y0, z0 = q
            cb = math.cos(b0)
            ex, ey, ez = math.cos(a0) * cb, math.sin(a0) * cb, -math.sin(b0)
            for s in fractions:
                ds = dp * s
                q = [a0 + da * s, b0 + db * s, x0 + ds * ex, y0 + ds * ey, z0 + ds * ez]
                states += q
            times += [t + s * duration for s in fractions]
            controls += u * len(fractions)
            t = times[-1]
        if not controls:  # already there
            times.append(0.0)
            states += q
            controls += [0.0, 0.0, 0.0]
        return times, states, controls, cost
