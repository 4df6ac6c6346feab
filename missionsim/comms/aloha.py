"""Pure ALOHA: random access, no coordination, collisions happen.

What it does: when a node's data become pending (the mission calls ``notify_new_data``),
the node waits an exponentially distributed delay (from the protocol's generator) and
broadcasts its packet (``take_packet``). The delay's mean is
``max(mean_delay_s, n_alive * T / offered_load)`` with ``T`` the channel's largest-packet
airtime (``ProtocolBase.load_interval_s``): with data always pending (the pool light makes every
sample positive) a fixed mean lets N nodes offer ``N * T / (T + mean)`` Erlang, about 3.5
for 10 nodes at 80 bps, far past pure ALOHA's optimum of 0.5 where nothing gets through;
scaling the mean with the alive team keeps the offered load at ``offered_load``. When the broadcast
ends and more data are pending, it draws a new delay and repeats; otherwise it waits for
the next notification. Nobody listens before talking, so broadcasts that overlap at a
receiver collide there (the channel decides); a node never starts while its own previous
broadcast is on air.

Vehicle failure: a dead node stops; nothing else changes (there is no schedule to
disturb), and the channel is simply quieter.

Parameters (``AlohaSpec``): ``mean_delay_s`` (s), ``offered_load`` (Erlang, or None for
the fixed mean alone).
"""

from __future__ import annotations

from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.registry import register
from missionsim.comms.timing import LATE, timeout


@register("aloha")
class Aloha(ProtocolBase):
    """Transmit after a random exponential delay whenever data are pending."""

    listens_to_data = True

    def __init__(self, spec, **kw):
        super().__init__(spec, **kw)
        self._armed = dict.fromkeys(self._index, False)

    def start(self) -> None:
        """Nothing runs until a node has data."""

    def notify_new_data(self, node_id: int, t: float) -> None:
        if not self._armed[node_id]:
            self._armed[node_id] = True
            self.env.process(self._run(self.nodes[self._index[node_id]]))

    def _run(self, node):
        while node.alive:
            mean = max(self.spec.mean_delay_s, self.load_interval_s(self.spec.offered_load))
            wait = float(self.rng.exponential(mean))
            t = max(self.env.now + wait, self.channel.tx_end_s(node.id))
            yield timeout(self.env, t - self.env.now, LATE)
            if not (yield from self.send_and_wait(node)):
                break
        self._armed[node.id] = False
