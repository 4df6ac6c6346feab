"""Every protocol passes the shared checker; then each protocol's own timing rules."""

import numpy as np
import pytest
import simpy

from missionsim.comms import (
    Channel,
    ChannelSpec,
    CommsSpec,
    TdmaSpec,
    checker,
    kinds,
    make_protocol,
)
from missionsim.comms.checker import FakeNode, check_protocol, run_team
from missionsim.comms.protocol_base import ProtocolBase
from missionsim.comms.tdma import TdmaSchedule
from missionsim.log import Recorder


def starts_of(rec, vehicle=None):
    df = rec.frame()
    df = df[df.event == "broadcast_start"]
    if vehicle is not None:
        df = df[df.vehicle == vehicle]
    return df.t.to_numpy()


# -- the shared checker ---------------------------------------------------------------------
def test_all_six_protocols_are_registered():
    assert set(kinds()) == {"round_robin", "tdma", "aloha", "slotted_aloha",
                            "event_triggered", "ideal"}


@pytest.mark.parametrize("kind", kinds())
def test_protocol_passes_the_checker(kind):
    stats = check_protocol(kind)
    assert stats["broadcasts"] > 0 and stats["receptions"] > 0


@pytest.mark.parametrize("kind", kinds())
def test_protocol_passes_the_checker_in_a_bigger_lossless_team(kind):
    check_protocol(kind, comms=CommsSpec(protocol={"kind": kind}), n_nodes=9,
                   duration_s=600.0, seed=3)


class _DropsPackets(ProtocolBase):
    """Takes packets and throws them away."""

    def start(self):
        self.env.process(self._run())

    def _run(self):
        while True:
            yield self.env.timeout(self.cycle_s)
            for node in self.nodes:
                if node.alive:
                    node.take_packet(self.env.now)


class _IgnoresDeath(ProtocolBase):
    """Round-robin-like, but asks dead nodes for packets too."""

    def start(self):
        self.env.process(self._run())

    def _run(self):
        k = 0
        while True:
            yield self.env.timeout(self.cycle_s)
            node = self.nodes[k % len(self.nodes)]
            packet = node.take_packet(self.env.now)
            if packet is not None and node.alive:
                self.channel.transmit(node.id, packet)
            k += 1


class _Unseeded(ProtocolBase):
    """Draws its timing from an unseeded generator: not reproducible."""

    def start(self):
        self.env.process(self._run())

    def _run(self):
        wild = np.random.default_rng()
        while True:
            yield self.env.timeout(float(wild.uniform(5, 50)))
            for node in self.nodes:
                if not self.channel.transmitting(node.id):
                    self.send(node)


class _Mute(ProtocolBase):
    def start(self):
        pass


@pytest.mark.parametrize("cls, message", [
    (_DropsPackets, "never transmitted"),
    (_IgnoresDeath, "dead node"),
    (_Unseeded, "different event tables"),
    (_Mute, "never broadcast"),
])
def test_checker_catches_broken_protocols(cls, message):
    broken = type("X", (cls,), {"kind": "round_robin"})  # checked as an object, unregistered
    with pytest.raises(AssertionError, match=message):
        check_protocol(broken)


# -- round robin ----------------------------------------------------------------------------
def _busy_team(comms, n, duration_s, cycle_s=7.0, deaths=None, area_m=300.0):
    return run_team(comms, n_nodes=n, duration_s=duration_s, cycle_s=cycle_s,
                    data_period_s=1.0, deaths=deaths, area_m=area_m)


@pytest.mark.parametrize("n", [1, 3, 10])
def test_round_robin_each_vehicle_broadcasts_every_7n_seconds(n):
    run = _busy_team(CommsSpec(), n, duration_s=7.0 * n * 6 + 1)
    for i in range(n):
        t = starts_of(run.recorder, i)
        expect = (i + 1 + n * np.arange(6)) * 7.0
        np.testing.assert_allclose(t, expect, rtol=1e-12)
    np.testing.assert_allclose(np.diff(starts_of(run.recorder)), 7.0, rtol=1e-9)


def test_round_robin_dead_owner_slot_stays_silent():
    run = _busy_team(CommsSpec(), 4, duration_s=7.0 * 4 * 5 + 1, deaths={2: 50.0})
    t2 = starts_of(run.recorder, 2)
    assert t2.tolist() == pytest.approx([21.0, 49.0])
    df = run.recorder.frame()
    silent = df[(df.event == "slot_silent") & (df.vehicle == 2)]
    assert silent.t.tolist() == pytest.approx([77.0, 105.0, 133.0])
    assert set(silent.reason) == {"dead"}
    for i in (0, 1, 3):
        np.testing.assert_allclose(np.diff(starts_of(run.recorder, i)), 28.0, rtol=1e-9)


def test_round_robin_cycle_end_sees_the_sample_taken_at_that_instant():
    env, spec = simpy.Environment(), ChannelSpec()
    nodes = [FakeNode(env, i, spec, (10.0 * i, 0, 0)) for i in range(2)]
    rec = Recorder()
    ch = Channel(env, spec, nodes, np.random.default_rng(0), rec)
    proto = make_protocol(CommsSpec().protocol, env=env, nodes=nodes, channel=ch,
                          rng=np.random.default_rng(1), recorder=rec, cycle_s=7.0)
    proto.start()                     # started first: its wake-up at 7.0 is LATE anyway

    def sampler():
        yield env.timeout(7.0)
        nodes[0].add_reading(env.now, 5.0)

    env.process(sampler())
    env.run(until=8.0)
    (t, packet), = nodes[0].taken
    assert t == 7.0 and packet.reading_times.tolist() == [7.0]


# -- tdma -----------------------------------------------------------------------------------
def _intervals_disjoint(intervals):
    intervals = sorted(intervals)
    return all(a_end <= b_start + 1e-9
               for (_, a_end), (b_start, _) in zip(intervals, intervals[1:], strict=False))


@pytest.mark.parametrize("guard_s", [0.0, 0.5])
def test_no_two_transmissions_overlap_in_a_tdma_slot_plan(guard_s):
    channel = ChannelSpec()
    slot = channel.max_airtime_s + channel.max_delay_s + guard_s      # the tightest slot
    comms = CommsSpec(channel=channel, protocol={"kind": "tdma", "slot_s": slot,
                                                 "guard_s": guard_s, "clock_drift_ppm": 0})
    plan = TdmaSchedule(slot, 6, None, guard_s).plan(5)
    # each broadcast occupies the medium from its start until its last bit reaches the
    # farthest possible receiver
    window = [(t, t + channel.max_airtime_s + channel.max_delay_s) for _, t in plan]
    assert _intervals_disjoint(window)
    assert [i for i, _ in plan[:6]] == list(range(6))
    # and in the simulation: a team spread over the whole range hears no collision
    run = _busy_team(comms, 6, duration_s=10 * 6 * slot, area_m=1400.0)
    assert run.stats["collisions"] == 0 and run.stats["losses"] == 0
    planned = {round(t, 9) for _, t in TdmaSchedule(slot, 6, None, guard_s).plan(10)}
    sent = {round(t, 9) for t in starts_of(run.recorder)}
    assert sent <= planned and len(sent) >= 59    # at t = 0 node 0 may have no data yet


def test_tdma_transmits_at_own_slot_start_plus_guard_on_a_skewed_clock():
    # a constant offset: no drift, never resynchronised (the offset drawn at t = 0 stays)
    comms = CommsSpec(protocol={"kind": "tdma", "slot_s": 8.0, "guard_s": 0.6,
                                "clock_skew_s": 0.3, "slots_per_cycle": 5,
                                "clock_drift_ppm": 0, "resync_interval_s": None})
    run = _busy_team(comms, 4, duration_s=200.0, area_m=1000.0)
    offsets = run.protocol.clock_offsets_s
    assert np.all(np.abs(offsets) <= 0.3) and np.ptp(offsets) > 0
    for i in range(1, 4):
        t = starts_of(run.recorder, i)
        k = np.arange(len(t))
        np.testing.assert_allclose(t, k * 40.0 + i * 8.0 + 0.6 - offsets[i], rtol=1e-12)
    # 5 slots, 4 nodes: slots 0 and 4 both belong to node 0
    t0 = starts_of(run.recorder, 0)
    expect0 = np.sort(np.r_[np.arange(5) * 40.0, np.arange(5) * 40.0 + 32.0])
    np.testing.assert_allclose(t0, expect0 + 0.6 - offsets[0], rtol=1e-12)
    assert run.stats["collisions"] == 0                 # skew 0.3 <= guard / 2


def test_tdma_large_skew_is_rejected_at_load_and_would_collide():
    bad = {"kind": "tdma", "slot_s": 5.1, "guard_s": 0.05, "clock_skew_s": 1.5}
    with pytest.raises(ValueError,
                       match=r"twice the worst clock error 2 x 1.50014 s .* = 8.0336 s"):
        CommsSpec(protocol=bad)
    # what the check prevents: bypassing it, the same plan collides
    comms = CommsSpec.model_construct(channel=ChannelSpec(), protocol=TdmaSpec(**bad))
    run = _busy_team(comms, 6, duration_s=600.0, area_m=1400.0)
    assert run.stats["collisions"] + run.stats["losses"] > 0


def test_tdma_needs_a_slot_per_vehicle():
    with pytest.raises(ValueError, match="without a slot"):
        TdmaSchedule(10.0, 5, slots_per_cycle=4)


# -- aloha, event-triggered, ideal ----------------------------------------------------------
def test_aloha_collides_under_load():
    run = run_team(CommsSpec(protocol={"kind": "aloha", "mean_delay_s": 5.0}), n_nodes=6,
                   duration_s=1800.0, data_period_s=30.0, area_m=300.0)
    assert run.stats["collisions"] > 0 and run.stats["receptions"] > 0


def test_event_triggered_keeps_min_interval_and_senses_the_carrier(monkeypatch):
    comms = CommsSpec(protocol={"kind": "event_triggered", "min_interval_s": 12.0,
                                "max_defers": 10_000})
    busy_at_start = []
    original = checker._SpyChannel.transmit

    def spy(self, sender_id, packet):
        busy_at_start.append(self.busy(sender_id))
        return original(self, sender_id, packet)

    monkeypatch.setattr(checker._SpyChannel, "transmit", spy)
    run = _busy_team(comms, 8, duration_s=900.0)
    assert busy_at_start and not any(busy_at_start)
    for i in range(8):
        assert np.all(np.diff(starts_of(run.recorder, i)) >= 12.0 - 1e-9)
    assert run.recorder.count("tx_deferred") > 0


def test_ideal_delivers_to_everyone_at_once():
    run = run_team(CommsSpec(protocol={"kind": "ideal"}), n_nodes=6, duration_s=100.0,
                   area_m=5e4, deaths={5: 0.0})
    assert run.stats["losses"] == run.stats["collisions"] == 0
    for t, sender, packet, _ in run.channel.sent:
        assert t == packet.t_created == max(packet.reading_times)   # sent when sampled
        for node in run.nodes[:5]:
            if node.id != sender:
                assert any(p is packet and tt == t for tt, p in node.delivered)
    assert run.nodes[5].delivered == []


def test_protocols_build_from_the_registry_with_their_kind():
    env, spec = simpy.Environment(), ChannelSpec()
    nodes = [FakeNode(env, i, spec, (0, 0, 0)) for i in range(3)]
    for kind in kinds():
        proto = make_protocol(CommsSpec(protocol={"kind": kind}).protocol, env=env,
                              nodes=nodes, channel=None, rng=np.random.default_rng(0),
                              recorder=Recorder(), cycle_s=7.0)
        assert proto.kind == kind
        assert proto.listens_to_data == (kind in {"aloha", "slotted_aloha", "event_triggered",
                                                 "ideal"})
    with pytest.raises(KeyError, match="unknown protocol kind"):
        make_protocol(type("S", (), {"kind": "smoke_signals"})(), env=env, nodes=nodes,
                      channel=None, rng=None, recorder=None)


def test_ideal_with_injected_delay_delivers_everything_exactly_late():
    comms = CommsSpec(protocol={"kind": "ideal", "delay_s": 14.0})
    run = run_team(comms, n_nodes=4, duration_s=300.0, data_period_s=5.0)
    df = run.recorder.frame()
    starts = df[df.event == "broadcast_start"].set_index(["vehicle", "seq"]).t
    rec = df[df.event == "reception"]
    assert len(rec) > 0 and (rec.delay_s == 14.0).all()
    sent = starts.loc[list(zip(rec.sender.astype(int), rec.seq.astype(int), strict=True))]
    np.testing.assert_allclose(rec.t.to_numpy() - sent.to_numpy(), 14.0)
    # every broadcast that had 14 s to arrive reached the other three nodes
    early = starts[starts <= 300.0 - 14.0]
    assert len(rec[rec.t <= 300.0]) >= 3 * len(early)
    assert run.stats["losses"] == 0 and run.stats["collisions"] == 0
