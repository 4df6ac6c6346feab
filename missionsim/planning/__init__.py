"""Manoeuvre planners behind one interface (``plan(start, target, tf) -> Manoeuvre``).

``get_planner(name, **options)`` builds a planner by name, importing its module only
when asked for, so a planner whose module is missing (or whose optional dependency is
not installed) gives a clear error without breaking the others.
"""

from __future__ import annotations

import importlib

from missionsim.planning.base import Manoeuvre, Planner

#: name -> (module, class)
PLANNERS: dict[str, tuple[str, str]] = {
    "straight": ("missionsim.planning.straight", "StraightPlanner"),
    "dpip": ("missionsim.planning.dpip", "DPIPPlanner"),
    "shooting": ("missionsim.planning.shooting", "ShootingPlanner"),
    "genetic": ("missionsim.planning.genetic", "GeneticPlanner"),
}


def get_planner(name: str, **options) -> Planner:
    """A planner instance by registry name ("straight", "dpip", "shooting", "genetic")."""
    try:
        module_name, class_name = PLANNERS[name]
    except KeyError:
        raise KeyError(f"unknown planner {name!r}; known: {sorted(PLANNERS)}") from None
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ImportError(f"planner {name!r} is not available: cannot import {module_name} "
                          f"({exc})") from exc
    cls = getattr(module, class_name, None)
    if cls is None:
        raise ImportError(f"planner {name!r} is not available: {module_name} has no "
                          f"{class_name}")
    return cls(**options)


__all__ = ["Manoeuvre", "Planner", "PLANNERS", "get_planner"]
