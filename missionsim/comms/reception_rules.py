"""The built-in reception rules (``comms.channel.reception``): one object per rule.

A :class:`ReceptionRule` tells the channel whether it needs the physical link budget
(``physical``: propagation, noise and the SINR of every reception, ``missionsim.comms.
reception``) and, if so, decides each reception from it: :meth:`ReceptionRule.decide`
gets the wanted signal ``S``, the packet's own late multipath ``M``, the segments of
constant interference (durations in s, powers in uPa^2) and the packet's on-air bits, and
returns (received?, packet error probability, worst SINR in dB). A rule that is not
physical (``collision``) leaves the decision to the channel's range cut-off, loss model
and overlap test.
"""

from __future__ import annotations


class ReceptionRule:
    """How the channel decides a reception (see the module docstring)."""

    name = ""
    physical = True

    def decide(self, budget, signal: float, own: float, durations_s: list[float],
               interference: list[float], n_bits: float, rng) -> tuple[bool, float, float]:
        """(received?, PER, worst SINR dB) of one reception, from ``budget`` (a
        ``reception.LinkBudget``); random draws from ``rng`` (the channel's stream)."""
        raise NotImplementedError


class Collision(ReceptionRule):
    """Range cut-off + loss model + any overlap at a receiver loses both (not physical)."""

    name, physical = "collision", False


class Threshold(ReceptionRule):
    """Received iff min SINR over the packet >= ``acoustics.threshold_db``."""

    name = "threshold"

    def decide(self, budget, signal, own, durations_s, interference, n_bits, rng):
        return budget.outcome(signal, own, durations_s, interference, n_bits, rng,
                              "threshold")


class Sinr(ReceptionRule):
    """Lost with probability PER = 1 - prod (1 - Pb(Eb/N0_i))^n_i (the mode's curve)."""

    name = "sinr"

    def decide(self, budget, signal, own, durations_s, interference, n_bits, rng):
        return budget.outcome(signal, own, durations_s, interference, n_bits, rng, "sinr")


def collision(options, *, channel) -> ReceptionRule:
    """Factory of ``reception: collision``."""
    return Collision()


def threshold(options, *, channel) -> ReceptionRule:
    """Factory of ``reception: threshold``."""
    return Threshold()


def sinr(options, *, channel) -> ReceptionRule:
    """Factory of ``reception: sinr``."""
    return Sinr()
