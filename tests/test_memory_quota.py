"""Optdata's own-reading quota (``mission.memory.own_rows``): hand-worked cases, a naive
reference, invariants, and the rule as the mission applies it under every protocol."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionsim import scenario as scenarios
from missionsim.errors import ScenarioError
from missionsim.log import Recorder
from missionsim.memory import MemorySpec, Optdata, make_row
from missionsim.mission import simulate_mission


def row(v, x):
    return make_row(v, (float(x), 0.0, 0.0))


def held(opt):
    """The held rows as sorted (value, x, own)."""
    return sorted((r[0], r[1], o) for r, o in zip(opt.rows, opt.own, strict=True))


class NaiveOptdata:
    """The rule from its definition, by whole-set selection: of the held rows and the
    offered one, keep the best min(q, own) own rows and the best of the rest; the one left
    out is the worst of the rest (the offered row on a tie, else the first held row)."""

    def __init__(self, capacity, q, cell=0.25):
        self.capacity, self.q, self.cell = capacity, q, cell
        self.rows = []  # [value, x, own, sample time]

    def key(self, x):
        return math.floor(x / self.cell)

    def offer(self, value, x, own, forced=False, t=0.0):
        """-> (inserted, evicted (value, x, own) or None)."""
        if not math.isfinite(value):
            return False, None
        for r in self.rows:
            if self.key(r[1]) == self.key(x):
                if value < r[0]:
                    old = tuple(r[:3])
                    r[:] = [value, x, own, t]
                    return True, old
                return False, None
        if len(self.rows) < self.capacity:
            self.rows.append([value, x, own, t])
            return True, None
        # candidates (value, newcomer?, index): the newcomer loses ties, held rows by index
        pool = [(r[0], 0, i, r[2]) for i, r in enumerate(self.rows)]
        pool.append((value, 1, len(self.rows), own))
        reserve = {p[2] for p in sorted(p for p in pool if p[3])[: self.q]}
        rest = [p for p in pool if p[2] not in reserve]
        if forced or len(self.rows) in reserve:
            rest = [p for p in rest if not p[1]] or pool[:-1]
        drop = max(rest, key=lambda p: (p[0], p[1], -p[2]))
        if drop[1]:
            return False, None
        old = tuple(self.rows[drop[2]][:3])
        self.rows[drop[2]] = [value, x, own, t]
        return True, old

    def expire(self, t_min):
        self.rows = [r for r in self.rows if r[3] >= t_min]

    def held(self):
        return sorted(tuple(r[:3]) for r in self.rows)


def test_hand_worked_sequence_capacity_4_quota_2():
    opt = Optdata(4, own_rows=2)
    for i, v in enumerate([1.0, 2.0, 3.0, 4.0]):
        assert opt.offer(row(v, i), t=0.0).inserted  # received rows fill it
    # own rows enter while fewer than 2 are held, whatever their value: out go 4, then 3
    got = opt.offer(row(9.0, 10), t=1.0, own=True)
    assert got.inserted and got.evicted == row(4.0, 3)
    got = opt.offer(row(8.0, 11), t=2.0, own=True)
    assert got.inserted and got.evicted == row(3.0, 2)
    assert held(opt) == [(1.0, 0, False), (2.0, 1, False), (8.0, 11, True), (9.0, 10, True)]
    # a received row never pushes out a reserved own row: out goes the worst received, 2
    got = opt.offer(row(0.5, 20), t=3.0)
    assert got.evicted == row(2.0, 1)
    assert not opt.offer(row(7.5, 21), t=3.5).inserted  # better than the own 8 and 9: no
    # the quota is full: an own row must beat the reserve's worst (8 -> 9 is pushed out)
    assert not opt.offer(row(10.0, 12), t=4.0, own=True).inserted
    got = opt.offer(row(7.0, 13), t=5.0, own=True)
    assert got.inserted and got.evicted == row(9.0, 10)
    # own rows better than received ones: the reserve holds the best two own, an own row
    # outside it competes with the received rows
    opt.offer(row(0.05, 14), t=6.0, own=True)  # reserve {0.05, 7}, out goes 8
    opt.offer(row(0.2, 15), t=7.0, own=True)  # reserve {0.05, 0.2}, out goes 7
    got = opt.offer(row(0.3, 16), t=8.0, own=True)  # out of the reserve: beats received 1
    assert got.evicted == row(1.0, 0) and opt.own_count == 3
    assert opt.offer(row(0.25, 22), t=9.0).evicted == row(0.5, 20)  # the worst of the rest
    got = opt.offer(row(0.1, 23), t=10.0)  # received: pushes out the unreserved own 0.3
    assert got.evicted == row(0.3, 16)
    assert held(opt) == [(0.05, 14, True), (0.1, 23, False), (0.2, 15, True),
                         (0.25, 22, False)]
    opt.check()


def test_without_a_quota_the_rule_is_best_k():
    a, b = Optdata(3), Optdata(3, own_rows=0)
    for k, (v, own) in enumerate([(5, 1), (3, 0), (4, 1), (6, 1), (1, 0), (2, 1), (4, 0)]):
        ra = a.offer(row(float(v), k), t=k, own=bool(own))
        rb = b.offer(row(float(v), k), t=k)
        assert ra == rb
    assert [r[0] for r in a.rows] == [r[0] for r in b.rows] and sorted(
        r[0] for r in a.rows) == [1.0, 2.0, 3.0]


def test_the_whole_of_optdata_reserved():
    opt = Optdata(2, own_rows=2)
    opt.offer(row(1.0, 0), t=0)
    opt.offer(row(2.0, 1), t=0)
    assert opt.offer(row(9.0, 2), t=1, own=True).evicted == row(2.0, 1)
    assert opt.offer(row(8.0, 3), t=2, own=True).evicted == row(1.0, 0)
    assert not opt.offer(row(0.1, 4), t=3).inserted  # no received row can enter
    got = opt.remeasure(row(9.5, 5), t=4)  # forced in: pushes out the worst own row
    assert got.inserted and got.evicted == row(9.0, 2)


def test_repeats_are_blind_to_origin_and_remeasurements_keep_the_reserve():
    opt = Optdata(3, own_rows=1)
    opt.offer(row(5.0, 0), t=0, own=True)
    opt.offer(row(1.0, 1), t=0)
    opt.offer(row(2.0, 2), t=0)
    got = opt.offer(row(4.0, 0.1), t=1)  # the same 0.25 m cell, better: replaces the own row
    assert got.evicted == row(5.0, 0) and opt.own_count == 0
    assert opt.offer(row(9.0, 3), t=2, own=True).evicted == row(4.0, 0.1)  # quota open
    # a better own re-measurement takes the reserve: the own 9 is now the worst of the rest
    assert opt.remeasure(row(7.0, 4), t=3).evicted == row(9.0, 3)
    # a worse one is forced in, but the reserved own 7 (the worst held) stays: out goes 2
    got = opt.remeasure(row(9.5, 5), t=4)
    assert got.evicted == row(2.0, 2) and held(opt) == [(1.0, 1, False), (7.0, 4, True),
                                                         (9.5, 5, True)]
    opt.check()


def test_the_fast_reject_of_offer_spares_an_own_row_while_the_quota_is_open():
    opt = Optdata(2, own_rows=1)
    opt.offer(row(1.0, 0), t=0)
    opt.offer(row(2.0, 1), t=0)
    assert opt.worst_value == 2.0
    assert not opt.offer(row(3.0, 2), t=1).inserted  # received, worse than the worst
    assert opt.offer(row(3.0, 2), t=1, own=True).inserted  # own, quota open
    assert not opt.offer(row(4.0, 3), t=2, own=True).inserted  # quota full now


OPS = st.lists(st.tuples(st.sampled_from([0.0, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, math.inf]),
                         st.integers(0, 9), st.booleans(), st.integers(0, 19)),
               max_size=80)


@settings(max_examples=300, deadline=None)
@given(cap=st.integers(1, 6), q_frac=st.floats(0, 1), ops=OPS)
def test_the_quota_agrees_with_a_naive_reference_and_keeps_its_invariants(cap, q_frac, ops):
    q = int(round(q_frac * cap))
    opt, ref = Optdata(cap, repeat_cell_m=1.0, own_rows=q), NaiveOptdata(cap, q, 1.0)
    for value, x, own, what in ops:
        if what == 0:  # a re-acquisition empties Optdata
            opt.clear()
            ref.rows = []
            continue
        forced = what == 1 and own
        own_before, n_before = opt.own_count, len(opt)
        repeat = any(math.floor(r[1]) == x for r in opt.rows)
        r = row(value, x + 0.5)
        got = opt.remeasure(r, t=0.0) if forced else opt.offer(r, t=0.0, own=own)
        want = ref.offer(value, x + 0.5, own, forced)
        assert got.inserted == want[0]
        assert (got.evicted is None) == (want[1] is None)
        if want[1] is not None:
            assert (got.evicted[0], got.evicted[1]) == want[1][:2]
        assert held(opt) == ref.held()
        opt.check()  # capacity, no repeats, index, worst value, own count
        if repeat or not math.isfinite(value):
            continue
        if not own:  # a received row never takes the own rows below the quota
            assert opt.own_count >= min(q, own_before)
        elif own_before < q:  # an own reading enters while the quota is open
            assert got.inserted and opt.own_count == own_before + 1
            assert len(opt) == min(cap, n_before + 1)


def test_load_errors_name_the_field():
    with pytest.raises(ScenarioError, match=r"own_rows: 21 rows do not fit Optdata"):
        scenarios.validate({"model": "mission", "mission": {"memory": {"own_rows": 21}}})
    with pytest.raises(ScenarioError, match="own_rows"):
        scenarios.validate({"model": "mission", "mission": {"memory": {"own_rows": -1}}})
    with pytest.raises(ScenarioError, match="own_rows: unknown key"):
        scenarios.validate({"model": "mission", "mission": {"memory": {
            "kind": "thesis", "own_rows": 2}}})
    assert MemorySpec().own_rows == 0  # off: the thesis's rule
    with pytest.raises(ValueError, match="own_rows"):
        Optdata(3, own_rows=4)


def test_a_bad_quota_in_a_file_is_reported_at_its_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("model: mission\nmission:\n  memory:\n    optdata_rows: 8\n"
                    "    own_rows: 9\n")
    with pytest.raises(ScenarioError, match=r"bad.yaml:5: mission.memory.own_rows: 9 rows"):
        scenarios.load(path)


# -- the quota in the mission, under every protocol -------------------------------------
PROTOCOLS = {"round_robin": {"kind": "round_robin"},
             "tdma": {"kind": "tdma", "slot_s": 7.0, "guard_s": 0.5},
             "aloha": {"kind": "aloha"},
             "slotted_aloha": {"kind": "slotted_aloha"},
             "event_triggered": {"kind": "event_triggered"},
             "ideal": {"kind": "ideal"}}


def mission_log(protocol: dict, own_rows: int, ttl_s: float | None = None):
    sc = scenarios.validate({
        "model": "mission", "seed": 11,
        "team": {"size": 4, "start": {"kind": "surround"}},
        "errors": {"sensor_noise_pct": 3.0, "position_m": 0.2, "heading_deg": 10.0},
        "stop": {"radius_m": 0.001, "max_time_s": 200.0},
        "mission": {"log_samples": True, "log_buffers": True,
                    "memory": {"optdata_rows": 12, "own_rows": own_rows, "ttl_s": ttl_s},
                    "comms": {"protocol": protocol}}})
    rec = Recorder(0)
    simulate_mission(sc, 0, rec)
    return rec.frame()


class NaiveOptdata3(NaiveOptdata):
    """The naive rule on 3D positions (the mission's rows)."""

    def key(self, p):
        return tuple(math.floor(c / self.cell) for c in p)


def replay(ev, vid, cap, q, ttl_s=None):
    """Vehicle ``vid``'s Optdata from its log, through the naive rule: its positive
    samples offered as own rows and its Scratch rows as received, in the order logged, and
    (``ttl_s``) the rows measured more than ``ttl_s`` before a fix dropped at the fix.
    Returns the insertions and evictions the rule makes, those logged, and whether a
    received row ever took the own rows below the quota (False is the rule)."""
    ref = NaiveOptdata3(cap, q)
    want, logged, broken = [], [], False
    for r in ev[ev.vehicle == vid].itertuples(index=False):
        if r.event == "sample" and r.detected:
            own, t_row = True, r.t
        elif r.event == "scratch_load":
            own, t_row = False, r.t_sampled_s
        else:
            if r.event in ("buffer_insert", "buffer_evict") and r.buffer == "optdata":
                logged.append((r.event, r.value, r.x, r.y, r.z))
            elif r.event == "fix" and ttl_s is not None:
                ref.expire(r.t - ttl_s)
            continue
        own_before = sum(1 for h in ref.rows if h[2])
        ok, old = ref.offer(r.value, (r.x, r.y, r.z), own, t=t_row)
        if ok:
            want.append(("buffer_insert", r.value, r.x, r.y, r.z))
            if old is not None:
                want.append(("buffer_evict", old[0], *old[1]))
                repeat = ref.key(old[1]) == ref.key((r.x, r.y, r.z))
                own_after = sum(1 for h in ref.rows if h[2])
                broken |= not own and not repeat and own_after < min(q, own_before)
    return want, logged, broken


@pytest.mark.parametrize("ttl_s", [None, 20.0])
@pytest.mark.parametrize("name", list(PROTOCOLS))
def test_the_mission_applies_the_quota_under_every_protocol(name, ttl_s):
    """Every vehicle's logged Optdata is the rule's, offer for offer, in both phases (the
    exhaustive phase's collected rows and the cooperative phase's inlined fast reject;
    with a time to live the own rows fall below the quota in the cooperative phase, where
    the fast reject must let an own reading in whatever its value)."""
    q, cap = 4, 12
    ev = mission_log(PROTOCOLS[name], q, ttl_s)
    n_vehicles = int(ev.vehicle.max()) + 1
    held_own = 0
    for vid in range(n_vehicles):
        want, logged, broken = replay(ev, vid, cap, q, ttl_s)
        assert logged == want and len(logged) > 50 and not broken
        held_own += own_rows_at_end(ev, vid)
    if ttl_s is None:  # the quota binds: more own rows held at the end than without it
        base = mission_log(PROTOCOLS[name], 0)
        base_own = sum(own_rows_at_end(base, vid) for vid in range(n_vehicles))
        assert held_own >= q * n_vehicles and held_own > base_own


def own_rows_at_end(ev, vid):
    """Own rows in vehicle ``vid``'s Optdata at the end, rebuilt from its log."""
    rows = {}
    for r in ev[(ev.vehicle == vid) & (ev.buffer == "optdata")].itertuples(index=False):
        k = (r.value, r.x, r.y, r.z)
        if r.event == "buffer_insert":
            rows[k] = rows.get(k, []) + [r.origin == vid]
        else:
            rows[k].pop(0)
            if not rows[k]:
                del rows[k]
    return int(np.sum([sum(v) for v in rows.values()]))


def test_every_protocol_kind_is_among_those_checked():
    from missionsim.comms.spec import PROTOCOLS as KINDS

    assert sorted(PROTOCOLS) == KINDS.names()


def test_an_unused_quota_leaves_the_dump_and_the_digest_as_before():
    off = scenarios.validate({"model": "mission"})
    assert "own_rows" not in off.model_dump(mode="json")["mission"]["memory"]
    on = scenarios.validate({"model": "mission", "mission": {"memory": {"own_rows": 3}}})
    dumped = on.model_dump(mode="json")
    assert dumped["mission"]["memory"]["own_rows"] == 3 and on.digest() != off.digest()
    assert scenarios.validate(dumped).mission.memory.own_rows == 3  # round trip
