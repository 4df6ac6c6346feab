"""ALOHA and event-triggered hold the team's offered load when data are always pending.

The pool light makes every sample positive, so ``notify_new_data`` fires five times a
second per vehicle; these tests feed every node new data each second and check that the
load-scaled spacing (``offered_load``) bounds what the team puts on air, and that without
it (``offered_load: null``) the old behaviour -- a jammed channel -- comes back.
"""

import numpy as np
import pytest

from missionsim.comms import CommsSpec
from missionsim.comms.checker import check_protocol, run_team

DURATION_S = 1800.0


def _busy(protocol: dict, n: int, seed: int = 0):
    return run_team(CommsSpec(protocol=protocol), n_nodes=n, duration_s=DURATION_S,
                    data_period_s=1.0, area_m=300.0, seed=seed)


def _offered_erlang(run) -> float:
    return run.stats["airtime_s"] / DURATION_S


@pytest.mark.parametrize("kind", ["aloha", "event_triggered"])
@pytest.mark.parametrize("n", [4, 12])
def test_offered_load_stays_near_the_target_whatever_the_team_size(kind, n):
    run = _busy({"kind": kind, "offered_load": 0.5}, n)
    load = _offered_erlang(run)
    assert 0.15 < load <= 0.5 * 1.2, f"{kind}, {n} nodes: offered {load:.2f} Erlang"


@pytest.mark.parametrize("kind", ["aloha", "event_triggered"])
def test_without_load_scaling_a_big_team_jams_the_channel(kind):
    scaled = _busy({"kind": kind}, 12)
    fixed = _busy({"kind": kind, "offered_load": None}, 12)
    assert _offered_erlang(fixed) > 2.0 > 0.6 > _offered_erlang(scaled)
    assert fixed.stats["collisions"] > 5 * max(scaled.stats["collisions"], 1)


def test_event_triggered_spacing_is_alive_nodes_times_airtime_over_load():
    n, load = 6, 0.5
    run = _busy({"kind": "event_triggered", "offered_load": load}, n)
    interval = n * CommsSpec().channel.max_airtime_s / load     # 6 x 3.7 / 0.5 = 44.4 s
    df = run.recorder.frame()
    starts = df[df.event == "broadcast_start"]
    for _, t in starts.groupby("vehicle").t:
        assert len(t) > 10 and np.all(np.diff(t.to_numpy()) >= interval - 1e-9)


def test_survivors_speak_more_often_after_failures():
    protocol = {"kind": "event_triggered", "offered_load": 0.5, "backoff_max_s": 0.1}
    run = run_team(CommsSpec(protocol=protocol), n_nodes=6, duration_s=DURATION_S,
                   data_period_s=1.0, area_m=300.0, deaths={3: 0.0, 4: 0.0, 5: 0.0})
    df = run.recorder.frame()
    gaps = np.diff(df[(df.event == "broadcast_start") & (df.vehicle == 0)].t.to_numpy())
    airtime = CommsSpec().channel.max_airtime_s
    assert np.median(gaps) == pytest.approx(3 * airtime / 0.5, abs=0.5)


@pytest.mark.parametrize("kind", ["aloha", "event_triggered"])
def test_the_load_scaled_protocols_pass_the_checker(kind):
    check_protocol(kind, comms=CommsSpec(protocol={"kind": kind, "offered_load": 0.25}),
                   n_nodes=8, duration_s=900.0, seed=5)
