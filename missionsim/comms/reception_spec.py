"""The reception-rule registry: ``comms.channel.reception`` -> how a reception is decided.

``RECEPTION`` is a :class:`missionsim.registry.Registry` (``key=None``: the scenario
names the rule in ``channel.reception`` and gives a plug-in's options in
``channel.reception_options``, validated by the rule's options model). A rule's factory
builds a :class:`~missionsim.comms.reception_rules.ReceptionRule` from its validated
options and the channel section (``factory(options, channel=<ChannelSpec>)``); the
channel uses only that object:

- ``collision``: range cut-off, loss model, and any overlap at a receiver loses both;
- ``threshold``: received iff the SINR stays >= ``acoustics.threshold_db`` throughout;
- ``sinr``: lost with the packet error probability of the mode's bit-error curve
  (``missionsim.comms.reception``).

The built-ins take no options of their own (their parameters are the ``acoustics``
section's, as they always were). A new rule registers ``RECEPTION.add(name,
OptionsModel, factory)`` (see :mod:`missionsim.registry` for third-party plug-ins).
"""

from __future__ import annotations

from missionsim.registry import Registry, declare
from missionsim.spec import Spec


class NoReceptionOptions(Spec):
    """A reception rule without options of its own."""


def _builtins() -> None:
    declare(RECEPTION, [
        ("collision", NoReceptionOptions, "missionsim.comms.reception_rules:collision"),
        ("threshold", NoReceptionOptions, "missionsim.comms.reception_rules:threshold"),
        ("sinr", NoReceptionOptions, "missionsim.comms.reception_rules:sinr"),
    ])


RECEPTION = Registry("reception rule", key=None, builtins=_builtins)


def reception_rule(channel):
    """The :class:`~missionsim.comms.reception_rules.ReceptionRule` of a validated
    ``channel`` section."""
    return RECEPTION.build(RECEPTION.options(channel.reception, channel.reception_options),
                           channel.reception, channel=channel)
