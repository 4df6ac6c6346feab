"""Slotted ALOHA: random access on a common slot grid kept by each node's own clock.

What it does: time is cut into slots of ``slot_s`` seconds by each node's drifting,
resynchronised clock (``missionsim.comms.clock``, as TDMA's). When a node has data pending
(the mission or the channel study calls ``notify_new_data``), it transmits at the next slot
start by its own clock, plus ``guard_s``, with probability ``p`` (else it waits for the
following slot and tries again); while data remain pending it goes on so. ``p = 1`` with
``offered_load: null`` (the canonical protocol for Poisson traffic); with ``offered_load``
G, ``p = min(1, G / n_alive)``, so a team whose nodes always have data offers G packets per
slot (1 is slotted ALOHA's throughput optimum). No node coordinates with another: two
nodes transmitting in the same slot collide. With a slot that holds airtime + the longest
propagation delay + the clock error, packets of different slots never overlap at a
receiver, so with Poisson traffic the throughput is ``S = G e^-G`` packets per slot
(Roberts 1975: the vulnerable period of Abramson's pure ALOHA, ``S = G e^-2G``, halved)
when all packets of one slot overlap at the receiver, i.e. when the senders' delays to it
differ by less than the airtime.

Load check (``feasibility``): the slot must hold guard + airtime + max propagation, and its
spare must absorb twice the worst clock error, as for TDMA.

Parameters (``SlottedAlohaSpec``): ``slot_s``, ``guard_s`` (s), ``clock_skew_s`` (s),
``clock_drift_ppm`` (ppm), ``resync_interval_s`` (s or None), ``offered_load`` (packets
per slot, or None).
"""

from __future__ import annotations

import math

from missionsim.comms.clock import node_clocks, wait_until_local
from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.registry import register
from missionsim.comms.timing import LATE, timeout


@register("slotted_aloha")
class SlottedAloha(ProtocolBase):
    """Transmit at the next slot start (own clock) whenever data are pending."""

    listens_to_data = True

    def __init__(self, spec, **kw):
        super().__init__(spec, **kw)
        self.clocks = node_clocks(spec, self.rng, len(self.nodes), float(self.env.now))
        self._coins = self.rng.spawn(len(self.nodes))
        self._armed = dict.fromkeys(self._index, False)

    def start(self) -> None:
        """Nothing runs until a node has data."""

    def notify_new_data(self, node_id: int, t: float) -> None:
        if not self._armed[node_id]:
            self._armed[node_id] = True
            i = self._index[node_id]
            self.env.process(self._run(self.clocks[i], self.nodes[i], self._coins[i]))

    def _p_transmit(self) -> float:
        if self.spec.offered_load is None:
            return 1.0
        alive = sum(1 for n in self.nodes if n.alive)
        return min(1.0, self.spec.offered_load / max(alive, 1))

    def _run(self, clock, node, coin):
        env, slot, guard = self.env, self.spec.slot_s, self.spec.guard_s
        while node.alive:
            local = env.now + clock.offset(env.now)
            k = max(0, math.ceil((local - guard) / slot - 1e-12))
            alive = yield from wait_until_local(env, clock, k * slot + guard, node,
                                                self.recorder, LATE)
            if not alive:
                break
            p = self._p_transmit()
            if p < 1.0 and coin.random() >= p:
                yield timeout(env, 1e-9 * slot, LATE)  # NOTE: past this slot's start
                continue
            if not (yield from self.send_and_wait(node)):
                break
        self._armed[node.id] = False
