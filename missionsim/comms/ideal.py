"""The ideal link: instant, lossless, all-to-all; the reference for latency.

It is the reference against which latency is measured (every reading reaches everyone at
once), not an upper bound on search speed: at ocean scale a channel that delivers fewer
rows can be faster (``docs/latency_study.md``, "Why the ideal channel is beaten at ocean
scale"; thinned to a delivery probability of 0.375-0.875 the pinger search is fastest:
"The delivery volume at which the ocean search is fastest").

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

**Thinning** (an ablation of the reference, off by default): with ``keep_probability`` =
q < 1 each delivery of a packet sent at or after ``thin_from_s`` is kept with probability
q (drawn from the protocol's random stream) and otherwise dropped, recorded as a ``loss``
row with reason ``thinned``. Every kept delivery is still instant (or ``delay_s`` late), so
the channel sends a vehicle fewer rows without making them older. ``thinning:
reception`` draws once per receiver (each vehicle gets its own random share, so their
Optdata differ); ``packet`` draws once per packet for all its receivers (every vehicle
still holds the same received rows). Before ``thin_from_s`` nothing is drawn, so a run is
the reference's run, event for event, until then. It separates how *many* shared rows
the fit is offered from how *old* they are.

Vehicle failure: a dead node stops sending and receiving; the others are unaffected.

Parameters (``IdealSpec``): ``delay_s`` (s, 0), ``keep_probability`` (-, 1),
``thinning`` (``reception``), ``thin_from_s`` (s, 0).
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
            drop = self._thinned(node.id)
            if drop:  # the reference's call is unchanged without a thinning
                self.channel.broadcast_instantly(node.id, packet, self.spec.delay_s,
                                                 drop=drop)
            else:
                self.channel.broadcast_instantly(node.id, packet, self.spec.delay_s)

    def _thinned(self, sender_id: int) -> frozenset[int]:
        """The receivers (ids) that lose this packet to the thinning; none without it.

        One uniform draw per alive receiver in id order (``reception``) or one for the
        packet (``packet``); a delivery is kept when its draw is below ``keep_probability``.
        """
        spec = self.spec
        if spec.keep_probability >= 1.0 or self.env.now < spec.thin_from_s:
            return frozenset()
        others = [n.id for n in self.nodes if n.id != sender_id and n.alive]
        if spec.thinning == "packet":
            return frozenset(others) if self.rng.random() >= spec.keep_probability \
                else frozenset()
        draws = self.rng.random(len(others))
        return frozenset(i for i, u in zip(others, draws.tolist(), strict=True)
                         if u >= spec.keep_probability)

    def _cycle_ends(self):
        k = int(self.env.now // self.cycle_s)
        while any(n.alive for n in self.nodes):
            yield timeout(self.env, (k + 1) * self.cycle_s - self.env.now, LATE)
            for node in self.nodes:
                if node.alive and node.pending() > 0:
                    self._flush(node)
            k += 1
