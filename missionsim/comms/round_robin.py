"""The thesis's round robin (III.E, Fig. 11).

What it does: the mission's cycle is ``cycle_s`` seconds (7 s in the thesis: a 2 s
positioning window, then 5 s of sampling at 5 Hz). At the end of cycle ``k`` (time
``(k + 1) * cycle_s``) the owner, node ``k mod N`` in the order of the node ids, takes its
packet (``take_packet``: Mylightdata, wiped) and broadcasts it. Each vehicle therefore
broadcasts every ``N * cycle_s`` seconds: "any robot can only broadcast every 7 N seconds".
The broadcast wakes with the ``LATE`` priority, so it sees every sample taken at the
instant the cycle ends. On air, the broadcast overlaps the next cycle's positioning and
sampling: the modem and the light sensor are separate (``docs/comms.md``).

Vehicle failure: a dead owner's turn stays silent (recorded as ``slot_silent``, reason
``dead``); the turns are not re-dealt, so the others still wait ``N * cycle_s`` between
their broadcasts. An owner with nothing to send is silent too (reason ``no_data``). An
owner whose previous broadcast is still on air (possible only if the airtime exceeds
``N * cycle_s``) skips its turn, recorded as ``tx_skipped``.

Parameters: none of its own; ``cycle_s`` (s) comes from the mission. Whether one cycle
holds one broadcast is ``feasibility.cycle_slot_problem``.
"""

from __future__ import annotations

import math

from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.registry import register
from missionsim.comms.timing import LATE, timeout


@register("round_robin")
class RoundRobin(ProtocolBase):
    """Owner of cycle k = node k mod N, broadcasting at the cycle's end."""

    def owner(self, cycle_index: int):
        """The node that broadcasts at the end of cycle ``cycle_index``."""
        return self.nodes[cycle_index % len(self.nodes)]

    def start(self) -> None:
        self.env.process(self._run())

    def _run(self):
        k = math.floor(self.env.now / self.cycle_s + 1e-9)
        while any(n.alive for n in self.nodes):
            yield timeout(self.env, (k + 1) * self.cycle_s - self.env.now, LATE)
            self.send(self.owner(k), slot=True)
            k += 1
