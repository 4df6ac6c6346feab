"""The acoustic channel: airtime, exact arrival times, range, loss, half-duplex, collisions."""

import math

import numpy as np
import pytest
import simpy

from missionsim.comms import Channel, ChannelSpec, ConstantLoss, RangeLoss, make_packet
from missionsim.comms.checker import FakeNode
from missionsim.log import Recorder


@pytest.fixture
def env():
    return simpy.Environment()


def build(env, spec, starts, velocities=None, deaths=None, seed=0):
    velocities = velocities or [(0.0, 0.0, 0.0)] * len(starts)
    deaths = deaths or {}
    nodes = [FakeNode(env, i, spec, s, v, deaths.get(i, math.inf))
             for i, (s, v) in enumerate(zip(starts, velocities, strict=True))]
    rec = Recorder()
    return nodes, Channel(env, spec, nodes, np.random.default_rng(seed), rec), rec


def packet(spec, sender, k=4, seq=0):
    rows = np.arange(4 * k, dtype=float).reshape(k, 4)
    return make_packet(spec, sender=sender, seq=seq, readings=rows,
                       reading_times=np.zeros(k), t_created=0.0)


def send_at(env, channel, t, sender, pkt):
    def proc():
        yield env.timeout(t)
        yield channel.transmit(sender, pkt)
    env.process(proc())


def rows(rec, event):
    df = rec.frame()
    return df[df.event == event].reset_index(drop=True)


# -- airtime --------------------------------------------------------------------------------
def test_micro_modem_rate0_airtime():
    spec = ChannelSpec(preamble_s=0.5)
    assert spec.payload_bytes(4) == 32          # 4 readings x 4 fields x 16 bit
    assert spec.frames(32) == 1
    assert spec.airtime_s(32) == pytest.approx(32 * 8 / 80 + 0.5)   # 3.2 s + preamble
    assert spec.airtime_s(1) == spec.airtime_s(32)                   # padded to a frame


def test_header_splits_into_two_modem_packets():
    spec = ChannelSpec(header_bytes=2, preamble_s=0.5)
    assert spec.payload_bytes(4) == 34
    assert spec.on_air_bytes(34) == 64
    assert spec.airtime_s(34) == pytest.approx(6.4 + 2 * 0.5)
    two = ChannelSpec(header_bytes=2, preamble_s=0.5, frames_per_packet=2)
    assert two.airtime_s(34) == pytest.approx(6.4 + 0.5)


# -- exact timing ---------------------------------------------------------------------------
@pytest.mark.parametrize("range_m", [0.0, 1.0, 437.25, 1500.0, 1999.9])
@pytest.mark.parametrize("t0", [0.0, 3.3, 1234.567])
def test_arrival_is_t0_plus_range_over_c_plus_airtime(env, range_m, t0):
    spec = ChannelSpec()
    direction = np.array([0.6, 0.0, -0.8])
    nodes, ch, rec = build(env, spec, [(10.0, 20.0, -5.0),
                                       np.array([10.0, 20.0, -5.0]) + range_m * direction])
    pkt = packet(spec, 0)
    send_at(env, ch, t0, 0, pkt)
    env.run()
    (t, got), = nodes[1].delivered
    expect = t0 + range_m / spec.sound_speed_mps + spec.airtime_s(pkt.n_bytes)
    assert got is pkt
    assert math.isclose(t, expect, rel_tol=1e-14, abs_tol=1e-12)
    r = rows(rec, "reception").iloc[0]
    assert r.vehicle == 1 and r.sender == 0 and r.bytes == 32
    assert math.isclose(r.delay_s, range_m / 1500.0, rel_tol=1e-14, abs_tol=1e-15)
    b = rows(rec, "broadcast_end").iloc[0]
    assert math.isclose(b.t, t0 + spec.airtime_s(32), rel_tol=1e-14)


def test_first_bit_arrives_at_range_over_c(env):
    spec = ChannelSpec()
    nodes, ch, _ = build(env, spec, [(0, 0, 0), (750.0, 0, 0)])
    seen = {}

    def probe(t):
        yield env.timeout(t)
        seen[t] = ch.busy(1)

    send_at(env, ch, 1.0, 0, packet(spec, 0))
    for t in (1.49, 1.51, 1.0 + 0.5 + 3.69, 1.0 + 0.5 + 3.71):
        env.process(probe(t))
    env.run()
    assert seen == {1.49: False, 1.51: True, 1.0 + 0.5 + 3.69: True, 1.0 + 0.5 + 3.71: False}


def test_range_is_taken_at_the_start_of_the_broadcast(env):
    spec = ChannelSpec()
    nodes, ch, _ = build(env, spec, [(0, 0, 0), (300.0, 0, 0)],
                         velocities=[(0, 0, 0), (50.0, 0, 0)])
    send_at(env, ch, 2.0, 0, packet(spec, 0))
    env.run()
    (t, _), = nodes[1].delivered
    assert math.isclose(t, 2.0 + (300.0 + 100.0) / 1500.0 + 3.7, rel_tol=1e-14)


def test_transmit_event_fires_when_the_sender_stops(env):
    spec = ChannelSpec()
    nodes, ch, _ = build(env, spec, [(0, 0, 0), (10.0, 0, 0)])
    out = {}

    def proc():
        yield env.timeout(5.0)
        tx = yield ch.transmit(0, packet(spec, 0))
        out["t"], out["tx"] = env.now, tx

    env.process(proc())
    env.run()
    assert out["t"] == pytest.approx(8.7) and out["tx"].airtime_s == pytest.approx(3.7)
    assert out["tx"].n_receivers == 1


# -- range, loss ----------------------------------------------------------------------------
def test_nothing_arrives_beyond_max_range(env):
    spec = ChannelSpec(max_range_m=1000.0)
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (999.0, 0, 0), (1001.0, 0, 0)])
    send_at(env, ch, 0.0, 0, packet(spec, 0))
    env.run()
    assert len(nodes[1].delivered) == 1 and nodes[2].delivered == []
    assert set(rec.frame().vehicle[rec.frame().event != "broadcast_start"]) <= {0, 1}


def test_constant_loss_rate_and_own_generator(env):
    spec = ChannelSpec(loss=ConstantLoss(probability=0.3))
    starts = [(0, 0, 0)] + [(100.0 * i, 0, 0) for i in range(1, 11)]
    nodes, ch, rec = build(env, spec, starts, seed=42)

    def proc():
        for s in range(200):
            yield ch.transmit(0, packet(spec, 0, seq=s))
            yield env.timeout(10.0)

    env.process(proc())
    env.run()
    lost = rows(rec, "loss")
    assert set(lost.reason) == {"channel"}
    assert len(lost) + len(rows(rec, "reception")) == 2000
    assert 0.26 < len(lost) / 2000 < 0.34


def test_range_loss_model():
    loss = RangeLoss(p_near=0.1, p_far=0.9, exponent=1.0)
    np.testing.assert_allclose(loss.probability_at(np.array([0.0, 500.0, 1000.0]), 1000.0),
                               [0.1, 0.5, 0.9])


def test_burst_loss_drops_everything(env):
    spec = ChannelSpec()
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (10.0, 0, 0)])
    ch.set_burst_loss(1.0)
    send_at(env, ch, 0.0, 0, packet(spec, 0))
    env.run()
    assert nodes[1].delivered == [] and rows(rec, "loss").reason.tolist() == ["channel"]


# -- half-duplex, collisions ----------------------------------------------------------------
@pytest.mark.parametrize("half_duplex", [True, False])
def test_receiver_that_starts_transmitting_loses_the_packet(env, half_duplex):
    spec = ChannelSpec(half_duplex=half_duplex, collisions=False)
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (1500.0, 0, 0)])
    send_at(env, ch, 0.0, 0, packet(spec, 0))           # reaches 1 during [1.0, 4.7)
    send_at(env, ch, 3.0, 1, packet(spec, 1))           # 1 talks during [3.0, 6.7)
    env.run()
    if half_duplex:
        assert nodes[1].delivered == []
        # 0 hears 1's packet during [4.0, 7.7), after its own broadcast ended at 3.7
        assert len(nodes[0].delivered) == 1
        assert rows(rec, "loss").reason.tolist() == ["half_duplex"]
    else:
        assert len(nodes[1].delivered) == 1 and len(nodes[0].delivered) == 1


def test_packet_arriving_while_transmitting_is_lost(env):
    spec = ChannelSpec(collisions=False)
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (1500.0, 0, 0)])
    send_at(env, ch, 0.5, 1, packet(spec, 1))           # 1 talks during [0.5, 4.2)
    send_at(env, ch, 0.0, 0, packet(spec, 0))           # reaches 1 at 1.0: while it talks
    env.run()
    assert nodes[1].delivered == [] and len(nodes[0].delivered) == 0   # 0 talks till 3.7
    assert rows(rec, "loss").reason.tolist() == ["half_duplex", "half_duplex"]


@pytest.mark.parametrize("collisions", [True, False])
def test_overlapping_receptions_collide(env, collisions):
    spec = ChannelSpec(collisions=collisions)
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (750.0, 0, 0), (-600.0, 0, 0)])
    send_at(env, ch, 0.0, 1, packet(spec, 1))
    send_at(env, ch, 1.0, 2, packet(spec, 2))
    env.run()
    got = {p.sender for _, p in nodes[0].delivered}
    if collisions:
        assert got == set() and len(rows(rec, "collision").query("vehicle == 0")) == 2
    else:
        assert got == {1, 2}


def test_back_to_back_receptions_do_not_collide(env):
    spec = ChannelSpec()
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (1500.0, 0, 0), (0, 0, 0)])
    air = spec.airtime_s(32)
    send_at(env, ch, 0.0, 1, packet(spec, 1))            # at node 0: [1.0, 1.0 + air)
    send_at(env, ch, 1.0 + air, 2, packet(spec, 2))      # at node 0: [1.0 + air, ...)
    env.run()
    assert {p.sender for _, p in nodes[0].delivered} == {1, 2}
    assert rows(rec, "collision").empty


# -- failures and misuse --------------------------------------------------------------------
def test_dead_nodes_neither_receive_nor_send(env):
    spec = ChannelSpec()
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (10.0, 0, 0), (1500.0, 0, 0)],
                           deaths={1: 0.0, 2: 2.0})
    send_at(env, ch, 0.0, 0, packet(spec, 0))            # 2 dies mid-reception
    env.run()
    assert nodes[1].delivered == [] and nodes[2].delivered == []
    assert rows(rec, "reception").empty and rows(rec, "loss").empty
    with pytest.raises(RuntimeError, match="dead"):
        ch.transmit(1, packet(spec, 1))


def test_misuse_is_refused(env):
    spec = ChannelSpec()
    nodes, ch, _ = build(env, spec, [(0, 0, 0), (10.0, 0, 0)])
    ch.transmit(0, packet(spec, 0))
    with pytest.raises(RuntimeError, match="still transmitting"):
        ch.transmit(0, packet(spec, 0, seq=1))
    with pytest.raises(ValueError, match="handed to sender"):
        ch.transmit(1, packet(spec, 0))
    small = packet(spec, 1).__class__(sender=1, seq=0, readings=np.zeros((4, 4)),
                                      t_created=0.0, reading_times=np.zeros(4), n_bytes=3)
    with pytest.raises(ValueError, match="n_bytes"):
        ch.transmit(1, small)
    with pytest.raises(ValueError, match="readings_per_packet"):
        ch.transmit(1, packet(spec, 1, k=5))


def test_broadcast_instantly_reaches_every_alive_node(env):
    spec = ChannelSpec(max_range_m=10.0, loss=ConstantLoss(probability=1.0))
    nodes, ch, rec = build(env, spec, [(0, 0, 0), (5e3, 0, 0), (9e3, 0, 0)],
                           deaths={2: 0.0})
    pkt = packet(spec, 0)
    ch.broadcast_instantly(0, pkt)
    assert nodes[1].delivered == [(0.0, pkt)] and nodes[2].delivered == []
    assert rows(rec, "reception").delay_s.tolist() == [0.0]
    assert rec.count("broadcast_start") == rec.count("broadcast_end") == 1
