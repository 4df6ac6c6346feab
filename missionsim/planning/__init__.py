"""Manoeuvre planners behind one interface (``plan(start, target, tf) -> Manoeuvre``).

``PLANNERS`` is a :class:`missionsim.registry.Registry` (``key=None``: a scenario names
the planner in ``mission.planner`` and gives its options in ``mission.planner_options``,
validated by the planner's options model, ``missionsim.planning.options``).
``get_planner(name, **options)`` validates the options and builds the planner, importing
its module only then. A new planner::

    PLANNERS.add("my_planner", MyPlannerOptions, lambda options, **context: MyPlanner(...))

(from a ``missionsim.plugins`` entry point for a third-party package; see
:mod:`missionsim.registry`).
"""

from __future__ import annotations

from missionsim.planning.base import Manoeuvre, Planner
from missionsim.registry import Registry, declare


def _builtins() -> None:
    from missionsim.planning import options as o

    declare(PLANNERS, [
        ("straight", o.StraightOptions, o.constructor("missionsim.planning.straight:"
                                                      "StraightPlanner")),
        ("dpip", o.DPIPOptions, o.constructor("missionsim.planning.dpip_batch:"
                                              "BatchDPIPPlanner")),
        ("shooting", o.ShootingOptions,
         o.constructor("missionsim.planning.shooting:ShootingPlanner")),
        ("genetic", o.GeneticOptions, o.constructor("missionsim.planning.genetic:"
                                                    "GeneticPlanner")),
    ])


PLANNERS = Registry("planner", key=None, builtins=_builtins)


def get_planner(name: str, **options) -> Planner:
    """A planner by registry name ("straight", "dpip", "shooting", "genetic").

    ``options`` are validated by the planner's options model (a pydantic
    ``ValidationError``, a ``ValueError``, for a bad one); an unknown name raises
    :class:`~missionsim.registry.RegistryError` (a ``KeyError``) listing the known ones.
    """
    return PLANNERS.build(PLANNERS.options(name, options), name)


__all__ = ["Manoeuvre", "Planner", "PLANNERS", "get_planner"]
