"""The search-method registry: ``search.method`` -> what the cooperative step fits and how.

``SEARCH_METHODS`` is a :class:`missionsim.registry.Registry` (``key=None``: the scenario
names the method in ``search.method``; its options are the ``search`` section's own fields,
``history_updates`` and the rest). The factory of a method builds a :class:`SearchMethod`
from the validated ``search`` section; the step uses only that:

- ``thesis``: the readings of the current update only (II.A, eq. 2.5);
- ``history``: the readings of the last ``history_updates`` updates;
- ``trust_region``: ``history`` with the Hessian regularised so the step stays in a ball
  of radius ``max_step_m`` (``missionsim.search.newton``).

A new method registers ``SEARCH_METHODS.add(name, OptionsModel, factory)`` with a factory
``factory(options, search=<SearchSpec>) -> SearchMethod`` (see :mod:`missionsim.registry`
for third-party plug-ins).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from missionsim.registry import Registry, declare
from missionsim.spec import Spec


@dataclass(frozen=True)
class SearchMethod:
    """What one cooperative update fits, and how its step is taken."""

    name: str
    updates_kept: int  # updates whose readings are fitted (1: the current one only)
    trust_region: bool = False  # regularised step inside a ball of max_step_m


class NoOptions(Spec):
    """A method whose options are the ``search`` section's shared fields."""


def _thesis(options, *, search) -> SearchMethod:
    return SearchMethod("thesis", 1)


def _history(options, *, search) -> SearchMethod:
    return SearchMethod("history", search.history_updates)


def _trust_region(options, *, search) -> SearchMethod:
    return SearchMethod("trust_region", search.history_updates, trust_region=True)


def _builtins() -> None:
    declare(SEARCH_METHODS, [("thesis", NoOptions, _thesis), ("history", NoOptions, _history),
                             ("trust_region", NoOptions, _trust_region)])


SEARCH_METHODS = Registry("search method", key=None, builtins=_builtins)


def search_method(search) -> SearchMethod:
    """The :class:`SearchMethod` of a validated (frozen) ``search`` section (built once per
    section; a section whose options hold lists, which cannot be hashed, each time)."""
    try:
        return _cached_method(search)
    except TypeError:  # unhashable options (a plug-in's list field)
        return _build_method(search)


def _build_method(search) -> SearchMethod:
    return SEARCH_METHODS.build(SEARCH_METHODS.options(search.method, search.method_options),
                                search.method, search=search)


_cached_method = lru_cache(maxsize=128)(_build_method)
