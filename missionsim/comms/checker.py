"""The protocol checker: one function every MAC protocol must pass.

``check_protocol(kind)`` builds a small team of :class:`FakeNode` s (straight-line motion,
a reading every few seconds announced with ``notify_new_data``, one node dying mid-run) on
a real :class:`~missionsim.comms.channel.Channel` in a SimPy environment, runs it, and
raises ``AssertionError`` naming the first broken rule:

- the protocol object satisfies ``MacProtocol`` and its ``kind`` is its registry key;
- only alive nodes transmit, and ``take_packet`` is never called on a dead node;
- a node never starts a transmission while its previous one is still on air;
- every transmitted packet is one its sender's ``take_packet`` returned, sent at once and
  exactly once (a taken packet is never dropped: Mylightdata was wiped for it);
- no packet is delivered to its sender, to a dead node, before it was sent, or twice to
  the same receiver; the recorder holds one ``broadcast_start`` per transmission;
- the protocol is live: every node alive for the whole run broadcasts at least once;
- the same seed gives the same event table.

Fake nodes make the check independent of the mission (``missionsim.mission``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import simpy

from missionsim.comms.base import MacProtocol, Packet
from missionsim.comms.channel import Channel, make_packet
from missionsim.comms.registry import make_protocol
from missionsim.comms.spec import ChannelSpec, CommsSpec, ConstantLoss
from missionsim.log import Recorder


class FakeNode:
    """A stand-in vehicle: straight-line motion, a Mylightdata of ``capacity`` rows."""

    def __init__(self, env: simpy.Environment, node_id: int, spec: ChannelSpec,
                 start_m, velocity_mps=(0.0, 0.0, 0.0), death_s: float = math.inf,
                 capacity: int = 4):
        self.env = env
        self.id = int(node_id)
        self.spec = spec
        self.start_m = np.asarray(start_m, dtype=float)
        self.velocity_mps = np.asarray(velocity_mps, dtype=float)
        self.death_s = float(death_s)
        self.capacity = int(capacity)
        self._rows: list[tuple[float, np.ndarray]] = []
        self._seq = 0
        self.taken: list[tuple[float, Packet]] = []
        self.delivered: list[tuple[float, Packet]] = []
        self.violations: list[str] = []

    @property
    def alive(self) -> bool:
        return self.env.now < self.death_s

    def position(self, t: float) -> np.ndarray:
        return self.start_m + self.velocity_mps * t

    def pending(self) -> int:
        return len(self._rows)

    def add_reading(self, t: float, value: float) -> None:
        """Keep the best ``capacity`` readings (highest value), as Mylightdata does."""
        self._rows.append((t, np.array([value, *self.position(t)])))
        self._rows.sort(key=lambda r: -r[1][0])
        del self._rows[self.capacity:]

    def take_packet(self, t: float) -> Packet | None:
        if not self.alive:
            self.violations.append(f"take_packet called on dead node {self.id} at {t:.3f}")
        if not self._rows:
            return None
        times, rows = zip(*self._rows, strict=True)
        packet = make_packet(self.spec, sender=self.id, seq=self._seq, readings=np.array(rows),
                             reading_times=np.array(times), t_created=t)
        self._seq += 1
        self._rows.clear()
        self.taken.append((t, packet))
        return packet

    def deliver(self, packet: Packet, t: float) -> None:
        self.delivered.append((t, packet))


class _SpyChannel(Channel):
    """A channel that remembers every packet handed to it."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.sent: list[tuple[float, int, Packet, float]] = []

    def transmit(self, sender_id, packet):
        self.sent.append((self.env.now, sender_id, packet, self.airtime_s(packet)))
        return super().transmit(sender_id, packet)

    def broadcast_instantly(self, sender_id, packet, delay_s=0.0, drop=()):
        self.sent.append((self.env.now, sender_id, packet, 0.0))
        return super().broadcast_instantly(sender_id, packet, delay_s, drop)


@dataclass
class TeamRun:
    """A finished fake-team run."""

    env: simpy.Environment
    nodes: list[FakeNode]
    channel: _SpyChannel
    protocol: MacProtocol
    recorder: Recorder
    stats: dict = field(default_factory=dict)


def _data_source(env, node: FakeNode, protocol, period_s: float, phase_s: float):
    """The mission's role: a reading every ``period_s``, announced to the protocol."""
    yield env.timeout(phase_s)
    count = 0
    while node.alive:
        count += 1
        node.add_reading(env.now, value=float((count * 7 + node.id * 3) % 11))
        protocol.notify_new_data(node.id, env.now)
        yield env.timeout(period_s)


def run_team(comms: CommsSpec, *, n_nodes: int = 5, duration_s: float = 900.0,
             seed: int = 0, cycle_s: float = 7.0, area_m: float = 1200.0,
             speed_mps: float = 1.0, data_period_s: float = 3.0,
             deaths: dict[int, float] | None = None, factory=None) -> TeamRun:
    """Run ``comms`` on a team of fake nodes (random start and heading within ``area_m``).

    ``factory``: the protocol class (or factory) to run instead of the registered one of
    ``comms.protocol.kind``; it is called as a registered protocol class is.
    """
    env = simpy.Environment()
    layout = np.random.default_rng([seed, 1])
    heading = layout.uniform(0, 2 * np.pi, n_nodes)
    starts = np.c_[layout.uniform(0, area_m, (n_nodes, 2)), np.full(n_nodes, -10.0)]
    vel = speed_mps * np.c_[np.cos(heading), np.sin(heading), np.zeros(n_nodes)]
    deaths = deaths or {}
    nodes = [FakeNode(env, i, comms.channel, starts[i], vel[i], deaths.get(i, math.inf))
             for i in range(n_nodes)]
    recorder = Recorder()
    channel = _SpyChannel(env, comms.channel, nodes, np.random.default_rng([seed, 2]),
                          recorder)
    build = make_protocol if factory is None else factory
    protocol = build(comms.protocol, env=env, nodes=nodes, channel=channel,
                     rng=np.random.default_rng([seed, 3]), recorder=recorder, cycle_s=cycle_s)
    protocol.start()
    for node in nodes:
        env.process(_data_source(env, node, protocol, data_period_s,
                                 phase_s=float(layout.uniform(0, data_period_s))))
    env.run(until=duration_s)
    return TeamRun(env, nodes, channel, protocol, recorder, dict(channel.stats))


def _fail(msg: str) -> None:
    raise AssertionError(msg)


def _check_transmissions(run: TeamRun) -> None:
    by_id = {n.id: n for n in run.nodes}
    taken = {id(p): (t, n.id) for n in run.nodes for t, p in n.taken}
    seen: set[int] = set()
    last_end: dict[int, float] = {}
    for t, sender, packet, air in run.channel.sent:
        node = by_id[sender]
        if t >= node.death_s:
            _fail(f"dead node {sender} transmitted at {t:.3f} s (died {node.death_s:.3f} s)")
        if id(packet) not in taken or taken[id(packet)] != (t, sender):
            _fail(f"node {sender} sent at {t:.3f} s a packet its take_packet did not just "
                  "return")
        if id(packet) in seen:
            _fail(f"packet {sender}/{packet.seq} transmitted twice")
        seen.add(id(packet))
        if t < last_end.get(sender, -math.inf) - 1e-9:
            _fail(f"node {sender} started at {t:.3f} s while its previous transmission "
                  f"was on air until {last_end[sender]:.3f} s")
        last_end[sender] = t + air
    for node in run.nodes:
        if node.violations:
            _fail(node.violations[0])
    if len(seen) != len(taken):
        _fail(f"{len(taken) - len(seen)} packets were taken (Mylightdata wiped) but never "
              "transmitted")
    if run.recorder.count("broadcast_start") != len(run.channel.sent):
        _fail("the recorder's broadcast_start rows do not match the transmissions")


def _check_deliveries(run: TeamRun) -> None:
    sent_at = {id(p): t for t, _, p, _ in run.channel.sent}
    for node in run.nodes:
        got: set[int] = set()
        for t, packet in node.delivered:
            if packet.sender == node.id:
                _fail(f"node {node.id} received its own packet {packet.seq}")
            if id(packet) in got:
                _fail(f"node {node.id} received packet {packet.sender}/{packet.seq} twice")
            got.add(id(packet))
            if id(packet) not in sent_at or t < sent_at[id(packet)]:
                _fail(f"node {node.id} received a packet before it was sent")
            if t >= node.death_s:
                _fail(f"dead node {node.id} received a packet at {t:.3f} s")


def _check_liveness(run: TeamRun, duration_s: float) -> None:
    senders = {s for _, s, _, _ in run.channel.sent}
    for node in run.nodes:
        if node.death_s >= duration_s and node.id not in senders:
            _fail(f"node {node.id} never broadcast in {duration_s:g} s")


def check_protocol(protocol, *, options=None, comms: CommsSpec | None = None,
                   n_nodes: int = 5, duration_s: float = 900.0, seed: int = 0) -> dict:
    """Assert the MAC contract for a protocol; return the channel's counters.

    ``protocol`` is a registered kind (``"tdma"``) or a protocol object: a class (or
    factory) called as the registry calls one, ``cls(spec, env=..., nodes=..., ...)``,
    so a protocol can be checked before it is registered. Its spec is ``options`` (an
    options model instance whose ``kind`` is the protocol's), by default the registered
    options of ``protocol.kind``. ``comms`` overrides the default: the protocol's
    defaults over a Micro-Modem rate-0 channel with 10 % constant loss. Node 1 dies at a
    third of the run.
    """
    factory = None
    if isinstance(protocol, str):
        kind = protocol
    else:
        factory = protocol
        kind = options.kind if options is not None else getattr(protocol, "kind", None)
        if not isinstance(kind, str):
            _fail(f"{protocol!r} has no kind: give options=<its options model instance>")
    if comms is None:
        spec = options if options is not None else {"kind": kind}
        comms = CommsSpec(channel=ChannelSpec(loss=ConstantLoss(probability=0.1)),
                          protocol=spec)
    if comms.protocol.kind != kind:
        _fail(f"comms.protocol.kind {comms.protocol.kind!r} is not {kind!r}")
    deaths = {1: duration_s / 3} if n_nodes > 2 else {}
    runs = [run_team(comms, n_nodes=n_nodes, duration_s=duration_s, seed=seed, deaths=deaths,
                     factory=factory) for _ in range(2)]
    run = runs[0]
    if not isinstance(run.protocol, MacProtocol) or run.protocol.kind != kind:
        _fail(f"protocol for {kind!r} does not satisfy MacProtocol with kind {kind!r}")
    _check_transmissions(run)
    _check_deliveries(run)
    _check_liveness(run, duration_s)
    a, b = (r.recorder.frame() for r in runs)
    if not a.equals(b):
        _fail(f"protocol {kind!r}: the same seed gave different event tables")
    return run.stats
