"""The simple default planner: turn to face the target, then swim straight at a set speed.

Phase 1 turns heading and pitch on the spot (u3 = 0) at the set turn rate until the
nose points at the target; phase 2 swims the distance at ``speed_m_s``; phase 3 pitches
on the spot to the target's pitch (the thesis's manoeuvres end level, beta = 0). The
states follow eq. 5.23 exactly (the phases are solved in closed form), so the
manoeuvre is a valid ``Manoeuvre`` the mission can execute; it is not optimal and it
ignores the forward-motion bound while turning. Its duration is
turn time + distance / speed + pitch time; the requested ``tf`` is not used.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from missionsim.planning.base import Manoeuvre


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


@dataclass
class StraightPlanner:
    """Turn-then-straight planner. ``nodes_per_phase`` nodes sample each phase."""

    speed_m_s: float = 1.0
    turn_rate_rad_s: float = 1.0
    pitch_rate_rad_s: float = 1.0
    nodes_per_phase: int = 5
    name: str = "straight"

    def __post_init__(self):
        for label in ("speed_m_s", "turn_rate_rad_s", "pitch_rate_rad_s"):
            value = getattr(self, label)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be finite and > 0, got {value}")
        if self.nodes_per_phase < 2:
            raise ValueError("nodes_per_phase must be >= 2")

    def plan(self, start, target, tf: float | None = None) -> Manoeuvre:
        t0 = time.perf_counter()
        start = np.asarray(start, dtype=float).reshape(5)
        target = np.asarray(target, dtype=float).reshape(5)
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(target[1:]))):
            raise ValueError("start and target pitch/position must be finite")
        delta = target[2:5] - start[2:5]
        dist = float(np.linalg.norm(delta))
        if dist > 0:
            heading = float(np.arctan2(delta[1], delta[0]))
            pitch = float(-np.arcsin(np.clip(delta[2] / dist, -1.0, 1.0)))  # z' = -u3 sin b
        else:
            heading, pitch = float(start[0]), float(start[1])
        if np.hypot(delta[0], delta[1]) < 1e-12 * max(dist, 1.0):
            heading = float(start[0])  # straight up or down: keep the heading
        d_alpha = _wrap(heading - start[0])
        d_beta1 = pitch - start[1]
        d_beta2 = target[1] - pitch
        t_turn = max(abs(d_alpha) / self.turn_rate_rad_s, abs(d_beta1) / self.pitch_rate_rad_s)
        t_swim = dist / self.speed_m_s
        t_pitch = abs(d_beta2) / self.pitch_rate_rad_s
        phases = [(t_turn, (d_alpha, d_beta1, 0.0)), (t_swim, (0.0, 0.0, dist)),
                  (t_pitch, (0.0, d_beta2, 0.0))]
        times, states, controls = [0.0], [start.copy()], []
        for duration, (da, db, dp) in phases:
            if duration <= 0:
                continue
            u = np.array([da / duration, db / duration, dp / duration])
            q0, tstart = states[-1].copy(), times[-1]
            for s in np.linspace(0, 1, self.nodes_per_phase)[1:]:
                q = q0.copy()
                q[0] += da * s
                q[1] += db * s
                q[2:5] += dp * s * np.array([np.cos(q0[0]) * np.cos(q0[1]),
                                             np.sin(q0[0]) * np.cos(q0[1]), -np.sin(q0[1])])
                times.append(tstart + s * duration)
                states.append(q)
                controls.append(u)
        if not controls:  # already there
            times.append(0.0)
            states.append(start.copy())
            controls.append(np.zeros(3))
        times, states, controls = np.array(times), np.array(states), np.array(controls)
        dt = np.diff(times)
        cost = float(np.sum(dt * np.sum(controls**2, axis=1)))
        error = float(np.max(np.abs(states[-1, 1:5] - target[1:5])))
        return Manoeuvre(times=times, states=states, controls=controls, cost=cost,
                         iterations=0, constraint_error=error, converged=True,
                         reason="closed form: turn, swim straight, pitch", method=self.name,
                         seconds=time.perf_counter() - t0,
                         info={"turn_s": t_turn, "swim_s": t_swim, "pitch_s": t_pitch})
