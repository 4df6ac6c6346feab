"""Event-triggered broadcasting: the "looser" protocol III.E suggests.

What it does: a node broadcasts when it has new good data (the mission calls
``notify_new_data`` when Mylightdata gains a reading), after a random backoff drawn
uniformly in ``[0, backoff_max_s]`` and no sooner than
``max(min_interval_s, n_alive * T / offered_load)`` after its previous broadcast started
(T: the channel's largest-packet airtime; ``ProtocolBase.load_interval_s``).
The load-scaled part is what keeps the "looser" protocol from jamming the channel when
every sample is positive: a fixed 7 s interval lets 10 nodes at 80 bps offer
10 x 3.7 / 7 = 5.3 Erlang, and 40 nodes 21; with ``offered_load`` the team offers at most
that load whatever its size. With ``carrier_sense`` it listens first: while it hears a reception in
progress it defers again by a fresh random backoff (recorded as ``tx_deferred``), at most
``max_defers`` times, then transmits anyway. After a broadcast, if data are pending again,
it repeats; otherwise it waits for the next notification. Carrier sensing cannot see a
packet that has not arrived yet (propagation is slow), so collisions remain possible.

Vehicle failure: a dead node stops; the others are unaffected, and since nobody waits for
a turn the team loses no time.

Parameters (``EventTriggeredSpec``): ``backoff_max_s`` (s), ``min_interval_s`` (s),
``offered_load`` (Erlang or None), ``carrier_sense`` (bool), ``max_defers`` (-).
"""

from __future__ import annotations

import numpy as np

from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.registry import register
from missionsim.comms.timing import LATE, timeout


@register("event_triggered")
class EventTriggered(ProtocolBase):
    """Broadcast on new data, with random backoff, carrier sensing and a minimum interval."""

    listens_to_data = True

    def __init__(self, spec, **kw):
        super().__init__(spec, **kw)
        self._armed = dict.fromkeys(self._index, False)
        self._last_start = dict.fromkeys(self._index, -np.inf)

    def start(self) -> None:
        """Nothing runs until a node has data."""

    def notify_new_data(self, node_id: int, t: float) -> None:
        if not self._armed[node_id]:
            self._armed[node_id] = True
            self.env.process(self._run(self.nodes[self._index[node_id]]))

    def _backoff(self) -> float:
        return float(self.rng.uniform(0.0, self.spec.backoff_max_s))

    def _run(self, node):
        spec = self.spec
        while node.alive:
            interval = max(spec.min_interval_s, self.load_interval_s(spec.offered_load))
            t = max(self.env.now + self._backoff(),
                    self._last_start[node.id] + interval,
                    self.channel.tx_end_s(node.id))
            yield timeout(self.env, t - self.env.now, LATE)
            defers = 0
            while spec.carrier_sense and defers < spec.max_defers and \
                    self.channel.busy(node.id):
                defers += 1
                self.recorder.emit(self.env.now, node.id, "tx_deferred", defers=defers)
                yield timeout(self.env, self._backoff(), LATE)
            done = self.send(node)
            if done is None:
                break
            self._last_start[node.id] = self.env.now
            yield done
            if node.pending() == 0:
                break
        self._armed[node.id] = False
