"""The planner interface every manoeuvre planner implements.

A planner turns a start state and a target into a :class:`Manoeuvre`: the node times,
states, controls and the solver's bookkeeping. The mission executes a manoeuvre as a
timed event of its duration (``times[-1] - times[0]``) and never looks inside the solver.

States follow eq. 5.23 of the thesis: ``[alpha, beta, x, y, z]`` (heading, positive
left; pitch, positive up; inertial position in m). Controls are ``[u1, u2, u3]``:
heading rate (rad/s), pitch rate (rad/s) and forward speed (m/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Manoeuvre:
    """A planned manoeuvre: what a planner returns and what the mission executes.

    ``times`` has shape (N,), ``states`` (N, 5), ``controls`` (N, 3) for node-valued
    controls or (N-1, 3) for piecewise-constant ones; ``cost`` is the objective
    (integral of u'Ru); ``iterations`` the solver's outer iterations; ``constraint_error``
    the largest violation of the final conditions and path inequalities; ``converged``
    whether the solver met its tolerance; ``reason`` a short human-readable why.
    """

    times: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    cost: float
    iterations: int
    constraint_error: float
    converged: bool
    reason: str = ""
    method: str = ""
    seconds: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """How long the manoeuvre takes to fly (s)."""
        return float(self.times[-1] - self.times[0])

    @property
    def final_state(self) -> np.ndarray:
        return self.states[-1]

    def to_dict(self) -> dict:
        """Plain-JSON form (lists, floats), as printed by ``missionsim plan --json``."""
        return {
            "method": self.method,
            "cost": float(self.cost),
            "iterations": int(self.iterations),
            "error": float(self.constraint_error),
            "converged": bool(self.converged),
            "reason": self.reason,
            "seconds": float(self.seconds),
            "times": np.asarray(self.times).tolist(),
            "states": np.asarray(self.states).tolist(),
            "controls": np.asarray(self.controls).tolist(),
        }


@runtime_checkable
class Planner(Protocol):
    """``plan(start, target, tf) -> Manoeuvre``.

    ``start`` is a full state ``[alpha, beta, x, y, z]``; ``target`` is the final state
    in the same layout (the planner decides which components it constrains: the
    thesis's problem leaves the final heading free); ``tf`` the final time in s.
    """

    name: str

    def plan(self, start: np.ndarray, target: np.ndarray, tf: float) -> Manoeuvre: ...
