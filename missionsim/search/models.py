"""The search-model registry: ``search.model`` -> the form each robot fits to its readings.

``SEARCH_MODELS`` is a :class:`missionsim.registry.Registry` (``key=None``: the scenario
names the model in ``search.model`` and gives a plug-in's options in
``search.model_options``, validated by the model's options model). The factory of a model
builds a :class:`~missionsim.search.fit_models.FitModel` from its validated options and
the ``search`` section (``factory(options, search=<SearchSpec>)``); the point-mass fitter
and the mission's step use only that object:

- ``full``: the general quadratic of eqs. 2.1 / 2.7 (6 / 10 coefficients);
- ``isotropic``: ``a + g.(p-c) + c2/2 |p-c|^2`` (D + 2 coefficients), the exact form of
  1/G = r^2 for a point source in a homogeneous medium;
- ``range``: each reading read as a range to the source, fitted by geometric least squares
  (``cooperative.range_fit``), or trilaterated with ``source_power_known`` (point-mass
  model only: the mission's step fits a quadratic).

The built-ins take no options of their own (``source_power_known`` and
``source_in_pool`` are fields of the ``search`` section, as they always were). A new model
registers ``SEARCH_MODELS.add(name, OptionsModel, factory)`` (see
:mod:`missionsim.registry` for third-party plug-ins).
"""

from __future__ import annotations

from functools import lru_cache

from missionsim.registry import Registry, declare
from missionsim.spec import Spec


class NoModelOptions(Spec):
    """A search model without options of its own."""


def _builtins() -> None:
    declare(SEARCH_MODELS, [
        ("full", NoModelOptions, "missionsim.search.fit_models:full"),
        ("isotropic", NoModelOptions, "missionsim.search.fit_models:isotropic"),
        ("range", NoModelOptions, "missionsim.search.fit_models:range_model"),
    ])


SEARCH_MODELS = Registry("search model", key=None, builtins=_builtins)


def search_model(search):
    """The :class:`~missionsim.search.fit_models.FitModel` of a validated (frozen)
    ``search`` section (built once per section; a section whose options hold lists, which
    cannot be hashed, is built each time)."""
    try:
        return _cached_model(search)
    except TypeError:  # unhashable options (a plug-in's list field)
        return _build_model(search)


def _build_model(search):
    return SEARCH_MODELS.build(SEARCH_MODELS.options(search.model, search.model_options),
                               search.model, search=search)


_cached_model = lru_cache(maxsize=128)(_build_model)


def quadratic_form(search) -> str:
    """The quadratic form (``full`` or ``isotropic``) the cooperative Newton step of
    ``search`` fits (:class:`ValueError` for a model that fits none)."""
    form = search_model(search).quadratic_form
    if form is None:
        raise ValueError(f"search.model {search.model!r} fits no quadratic; the "
                         "quadratic-Newton step needs one")
    return form
