"""What every built-in protocol shares: its inputs and the one way to send a packet.

Public: a plug-in protocol may subclass :class:`ProtocolBase`; the mission asks
:func:`listens_to_data` whether to pass it the new-data hint.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
import simpy

from missionsim.comms.base import Node


class ProtocolBase(ABC):
    """Holds a protocol's inputs; ``send(node)`` is the only path to the channel."""

    kind = ""
    #: Does ``notify_new_data`` matter to this protocol? A mission may skip the calls if not.
    listens_to_data = False

    def __init__(self, spec, *, env: simpy.Environment, nodes: Sequence[Node], channel,
                 rng: np.random.Generator, recorder, cycle_s: float = 7.0):
        if cycle_s <= 0:
            raise ValueError(f"cycle_s must be > 0, got {cycle_s}")
        self.spec = spec
        self.env = env
        self.nodes = sorted(nodes, key=lambda n: n.id)
        self.channel = channel
        self.rng = rng
        self.recorder = recorder
        self.cycle_s = float(cycle_s)
        self._index = {n.id: i for i, n in enumerate(self.nodes)}

    @abstractmethod
    def start(self) -> None:
        """Launch the protocol's SimPy processes (each protocol defines its schedule)."""

    def notify_new_data(self, node_id: int, t: float) -> None:
        """Default: a protocol on a fixed schedule ignores the hint."""
        return None  # noqa: B027 (a deliberate no-op default, not an abstract method)

    def load_interval_s(self, offered_load: float | None) -> float:
        """The per-node spacing (s) that holds the team's offered load at ``offered_load``.

        Offered load G (Erlang) = alive nodes x packet airtime / per-node interval, so the
        interval is ``n_alive * T / G`` with T the largest packet's airtime
        (``ChannelSpec.max_airtime_s``); 0 when ``offered_load`` is None. Counting only the
        alive nodes lets the survivors speak more often after a failure.
        """
        if offered_load is None:
            return 0.0
        alive = sum(1 for n in self.nodes if n.alive)
        return alive * self.channel.spec.max_airtime_s / offered_load

    def send(self, node: Node, *, slot: bool = False) -> simpy.Event | None:
        """Take ``node``'s packet and broadcast it; None if it cannot or has nothing.

        A dead node, or one whose previous transmission is still on air (recorded as
        ``tx_skipped``, reason ``busy``), sends nothing; ``take_packet`` is not called then.
        With ``slot=True`` (a scheduled turn) a turn that stays silent is recorded as
        ``slot_silent`` with reason ``dead``, ``busy`` or ``no_data``.
        """
        reason = None
        if not node.alive:
            reason = "dead"
        elif self.channel.transmitting(node.id):
            reason = "busy"
            self.recorder.emit(self.env.now, node.id, "tx_skipped", reason="busy",
                               busy_until_s=self.channel.tx_end_s(node.id))
        else:
            packet = node.take_packet(self.env.now)
            if packet is not None:
                return self.channel.transmit(node.id, packet)
            reason = "no_data"
        if slot:
            self.recorder.emit(self.env.now, node.id, "slot_silent", reason=reason)
        return None

    def send_and_wait(self, node: Node):
        """SimPy generator: broadcast ``node``'s packet (``send``) and wait until it is off
        the air; returns True if more data are pending then, False if nothing was sent or
        nothing is left."""
        done = self.send(node)
        if done is None:
            return False
        yield done
        return node.pending() > 0


def listens_to_data(protocol) -> bool:
    """Does ``protocol`` act on ``notify_new_data``? A subclass of :class:`ProtocolBase`
    listens if it overrides the method (the base ignores the hint); any other protocol
    says so with a ``listens_to_data`` attribute, and is assumed to listen without one
    (``missionsim.comms.base``)."""
    if isinstance(protocol, ProtocolBase):
        return type(protocol).notify_new_data is not ProtocolBase.notify_new_data
    return bool(getattr(protocol, "listens_to_data", True))
