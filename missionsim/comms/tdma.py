"""Decentralized TDMA, in the manner of Goby's MAC manager (slots from a shared reference
time, resynchronised after clock skew; GobySoft goby3 MAC manager).

What it does: time is cut into slots of ``slot_s`` seconds, ``slots_per_cycle`` per TDMA
cycle (default: one per vehicle). Slot ``j`` of every cycle belongs to node ``j mod N``
(node order by id), so with ``slots_per_cycle = 2N`` each node owns two slots. No node
polls another: each finds its slots from its own clock (``missionsim.comms.clock``), which
drifts (``clock_drift_ppm``) and is resynchronised every ``resync_interval_s`` (at each
positioning fix) to within ``clock_skew_s``; each node's clock draws from its own generator
spawned from the protocol's. A node transmits when its own clock reads its slot's start
plus ``guard_s``, sending its packet (``take_packet``) if it has one; a resync that makes
its clock jump past that instant makes it transmit at the resync. Each resync is recorded
as ``clock_sync`` (``error_s`` just before, ``offset_s`` just after). A slot must hold
``guard_s`` + airtime + the longest propagation delay, and its spare must absorb twice the
worst clock error between resyncs; a scenario whose slot cannot is rejected at load
(``feasibility``), with the numbers.

Vehicle failure: a dead node's slots stay silent (its first missed slot is recorded as
``slot_silent``, reason ``dead``); the plan is fixed and nobody takes the slots over, as in
a decentralized TDMA whose cycle is not re-planned.

Parameters (``TdmaSpec``): ``slot_s`` (s), ``slots_per_cycle`` (-), ``guard_s`` (s),
``clock_skew_s`` (s), ``clock_drift_ppm`` (ppm), ``resync_interval_s`` (s or None). The
mission's ``cycle_s`` is not used: TDMA keeps its own cycle of ``slot_s * slots_per_cycle``
seconds.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from missionsim.comms.clock import node_clocks, wait_until_local
from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.registry import register
from missionsim.comms.timing import LATE


class TdmaSchedule:
    """The slot plan: which node owns which slot, and when each transmits."""

    def __init__(self, slot_s: float, n_nodes: int, slots_per_cycle: int | None = None,
                 guard_s: float = 0.0):
        self.slot_s = float(slot_s)
        self.n_nodes = int(n_nodes)
        self.slots_per_cycle = int(slots_per_cycle or n_nodes)
        if self.slots_per_cycle < self.n_nodes:
            raise ValueError(f"tdma: {self.slots_per_cycle} slots per cycle leave some of "
                             f"the {self.n_nodes} vehicles without a slot")
        self.guard_s = float(guard_s)
        self.cycle_s = self.slot_s * self.slots_per_cycle

    def owner(self, slot_index: int) -> int:
        """Node index owning slot ``slot_index`` of the cycle."""
        return slot_index % self.n_nodes

    def slots_of(self, node_index: int) -> list[int]:
        """Slot indices (within a cycle) owned by ``node_index``."""
        return [j for j in range(self.slots_per_cycle) if self.owner(j) == node_index]

    def tx_times(self, node_index: int, t_from: float = 0.0,
                 clock_offset_s: float = 0.0) -> Iterator[float]:
        """True times (s) at which ``node_index`` transmits, from ``t_from`` on.

        The node's clock reads ``t + clock_offset_s``; it transmits when that reads a slot
        start + guard.
        """
        mine = self.slots_of(node_index)
        k = max(0, math.floor((t_from + clock_offset_s) / self.cycle_s) - 1)
        while True:
            for j in mine:
                t = k * self.cycle_s + j * self.slot_s + self.guard_s - clock_offset_s
                if t >= t_from:
                    yield t
            k += 1

    def local_targets(self, node_index: int, local_from: float) -> Iterator[float]:
        """Local clock readings (s) at which ``node_index`` transmits, from ``local_from``."""
        mine = self.slots_of(node_index)
        k = max(0, math.floor(local_from / self.cycle_s) - 1)
        while True:
            for j in mine:
                t = k * self.cycle_s + j * self.slot_s + self.guard_s
                if t >= local_from:
                    yield t
            k += 1

    def plan(self, n_cycles: int) -> list[tuple[int, float]]:
        """(node index, transmit time) of every slot in the first ``n_cycles`` (no skew)."""
        return [(self.owner(j), k * self.cycle_s + j * self.slot_s + self.guard_s)
                for k in range(n_cycles) for j in range(self.slots_per_cycle)]


@register("tdma")
class Tdma(ProtocolBase):
    """Each node transmits in its own slots, found from its own (skewed) clock."""

    def __init__(self, spec, **kw):
        super().__init__(spec, **kw)
        self.schedule = TdmaSchedule(spec.slot_s, len(self.nodes), spec.slots_per_cycle,
                                     spec.guard_s)
        self.clocks = node_clocks(spec, self.rng, len(self.nodes), float(self.env.now))

    @property
    def clock_offsets_s(self) -> np.ndarray:
        """Each node's clock offset (s) now."""
        return np.array([c.offset(self.env.now) for c in self.clocks])

    def start(self) -> None:
        for i, node in enumerate(self.nodes):
            self.env.process(self._run(i, node))

    def _run(self, i: int, node):
        clock, env = self.clocks[i], self.env
        for target in self.schedule.local_targets(i, env.now + clock.offset(env.now)):
            alive = yield from wait_until_local(env, clock, target, node, self.recorder, LATE)
            if not alive:
                return
            self.send(node, slot=True)
            if not node.alive:
                return
