"""Pure ALOHA: random access, no coordination, collisions happen.

What it does: when a node's data become pending (the mission calls ``notify_new_data``),
the node waits an exponentially distributed delay of mean ``mean_delay_s`` (from the
protocol's generator) and broadcasts its packet (``take_packet``). When the broadcast
ends and more data are pending, it draws a new delay and repeats; otherwise it waits for
the next notification. Nobody listens before talking, so broadcasts that overlap at a
receiver collide there (the channel decides); a node never starts while its own previous
broadcast is on air.

Vehicle failure: a dead node stops; nothing else changes (there is no schedule to
disturb), and the channel is simply quieter.

Parameters (``AlohaSpec``): ``mean_delay_s`` (s).
"""

from __future__ import annotations

from missionsim.comms._protocol import ProtocolBase
from missionsim.comms._timing import LATE, timeout
from missionsim.comms.registry import register


@register("aloha")
class Aloha(ProtocolBase):
    """Transmit after a random exponential delay whenever data are pending."""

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
            wait = float(self.rng.exponential(self.spec.mean_delay_s))
            t = max(self.env.now + wait, self.channel.tx_end_s(node.id))
            yield timeout(self.env, t - self.env.now, LATE)
            done = self.send(node)
            if done is None:
                break
            yield done
            if node.pending() == 0:
                break
        self._armed[node.id] = False
