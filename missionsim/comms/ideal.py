"""The ideal link: instant, lossless, all-to-all; the bound no real protocol reaches.

What it does: as soon as a node has new data (``notify_new_data``; the packet is taken at
the end of that instant, so the mission's own bookkeeping finishes first) and again at
the end of every mission cycle (``cycle_s``, in case data were not notified), every alive
node with pending data hands its packet to ``Channel.broadcast_instantly``, which delivers
it at once to every other alive node, bypassing range, airtime, loss, half-duplex and
collisions, but still recording ``broadcast_start``, ``broadcast_end`` and one
``reception`` per receiver (delay 0).

With ``delay_s`` = d > 0 every packet is delivered d seconds after it was taken (to the
nodes alive then), still without loss: the injected-latency channel of the dose-response
study (``reception`` rows at the delivery time with ``delay_s`` = d).

Vehicle failure: a dead node stops sending and receiving; the others are unaffected.

Parameters (``IdealSpec``): ``delay_s`` (s, 0).
"""

from __future__ import annotations

from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.registry import register
from missionsim.comms.timing import LATE, call_at, timeout


@register("ideal")
class Ideal(ProtocolBase):
    """Share every packet instantly with everyone."""

    listens_to_data = True

    def __init__(self, spec, **kw):
        super().__init__(spec, **kw)
        self._queued = dict.fromkeys(self._index, False)

    def start(self) -> None:
        self.env.process(self._cycle_ends())

    def notify_new_data(self, node_id: int, t: float) -> None:
        if not self._queued[node_id]:
            self._queued[node_id] = True
            call_at(self.env, 0.0, LATE, self._flush_event, self.nodes[self._index[node_id]])

    def _flush_event(self, event) -> None:
        self._flush(event.value)

    def _flush(self, node) -> None:
        self._queued[node.id] = False
        if not node.alive:
            return
        packet = node.take_packet(self.env.now)
        if packet is not None:
            self.channel.broadcast_instantly(node.id, packet, self.spec.delay_s)

    def _cycle_ends(self):
        k = int(self.env.now // self.cycle_s)
        while any(n.alive for n in self.nodes):
            yield timeout(self.env, (k + 1) * self.cycle_s - self.env.now, LATE)
            for node in self.nodes:
                if node.alive and node.pending() > 0:
                    self._flush(node)
            k += 1
