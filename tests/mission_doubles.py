"""Test doubles for the mission tests: a scenario with a ``mission`` section and a
straight-line planner, used only until the lead's Scenario.mission and the ``straight``
planner land (then the real ones are used)."""

from __future__ import annotations

import types

import numpy as np

from missionsim.mission.spec import MissionSpec
from missionsim.planning.base import Manoeuvre
from missionsim.scenario import Scenario


class LinePlanner:
    """Straight line at ``speed_mps``, 11 nodes; the final heading set to the target's."""

    name = "line"

    def __init__(self, speed_mps: float = 1.0):
        self.speed_mps = speed_mps

    def plan(self, start, target, tf):
        start, target = np.asarray(start, float), np.asarray(target, float)
        dist = float(np.linalg.norm(target[2:] - start[2:]))
        dur = dist / self.speed_mps
        s = np.linspace(0.0, 1.0, 11)[:, None]
        states = start + s * (target - start)
        states[:, 0] = target[0]
        controls = np.tile([0.0, 0.0, self.speed_mps], (11, 1))
        return Manoeuvre(times=s[:, 0] * dur, states=states, controls=controls, cost=0.0,
                         iterations=0, constraint_error=0.0, converged=True, method="line")


def planner():
    try:
        from missionsim.planning import get_planner

        return get_planner("straight")
    except ImportError:
        return LinePlanner()


def scenario(mission: dict | None = None, **kw):
    """A validated Scenario with ``model: mission`` and the given mission section."""
    mission_spec = MissionSpec.model_validate(mission or {})
    kw.setdefault("model", "mission")
    if "mission" in Scenario.model_fields:
        return Scenario.model_validate({**kw, "mission": mission_spec.model_dump()})
    base = Scenario.model_validate(kw)
    fields = {name: getattr(base, name) for name in Scenario.model_fields}
    return types.SimpleNamespace(**fields, mission=mission_spec)
