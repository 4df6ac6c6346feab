"""The modem registry: ``comms.channel.modem`` -> the modem's table of modes.

``MODEMS`` is a :class:`missionsim.registry.Registry` (``key=None``: the scenario names
the modem in ``channel.modem``, default ``micro_modem``, and gives a plug-in's options in
``channel.modem_options``). A modem's factory returns its mode table, ``{rate:
ModemMode}`` (``factory(options)``); ``channel.modem_rate`` picks one of its rates, which
sets the bit rate, framing, band and bit-error curve (``missionsim.comms.modem.modes``).

Built in: ``micro_modem``, the WHOI Micro-Modem's rates 0-5. A new modem registers
``MODEMS.add(name, OptionsModel, factory)`` (see :mod:`missionsim.registry` for
third-party plug-ins); its modes' ``ber_curve`` must be a curve of
``missionsim.comms.modem.ber``.
"""

from __future__ import annotations

from missionsim.registry import Registry, declare
from missionsim.spec import Spec


class NoModemOptions(Spec):
    """A modem without options of its own."""


def _micro_modem(options) -> dict:
    from missionsim.comms.modem.modes import MICRO_MODEM

    return dict(MICRO_MODEM)


def _builtins() -> None:
    declare(MODEMS, [("micro_modem", NoModemOptions, _micro_modem)])


MODEMS = Registry("modem", key=None, builtins=_builtins)


def modem_table(name: str, options=None) -> dict:
    """The mode table ``{rate: ModemMode}`` of modem ``name`` with ``options``."""
    return MODEMS.build(MODEMS.options(name, options), name)
