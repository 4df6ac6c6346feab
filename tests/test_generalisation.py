"""The generalisation check's sampler: every draw is a valid scenario within its ranges,
depends only on (seed, index), and its command reproduces exactly its overrides."""

from __future__ import annotations

import runpy
import shlex
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from missionsim.batch import variants as vs
from missionsim.cli.run import parse_sets

ROOT = Path(__file__).resolve().parents[1]


GEN = SimpleNamespace(**runpy.run_path(str(ROOT / "benchmarks" / "generalisation.py")))


@pytest.mark.parametrize("family", list(vs.FAMILIES))
def test_draws_validate_and_stay_in_range(family):
    sizes, protocols = set(), set()
    for i in range(40):
        v = vs.draw(family, 7, i)
        s = GEN.scenario_of(v)  # the normal loader: an invalid draw raises
        assert not v.base.startswith("thesis/")
        assert vs.TEAM_SIZE[0] <= s.team.size <= vs.TEAM_SIZE[1]
        low = np.array(s.team.start.low_m)
        high = np.array(s.team.start.high_m)
        assert (low >= np.array(s.pool.low_m)).all() and (high <= np.array(s.pool.high_m)).all()
        src = np.array(s.source.position_m)
        assert (src >= np.array(s.pool.low_m)).all() and (src <= np.array(s.pool.high_m)).all()
        if family == "ocean":
            rng = np.linalg.norm((low + high) / 2 - src)
            assert vs.OCEAN_RANGE_M[0] - 1 <= rng <= vs.OCEAN_RANGE_M[1] + 1
            assert src[2] == s.pool.low_m[2]  # the beacon on the seabed
        loss = s.mission.comms.channel.loss
        if v.drawn["protocol"] == "ideal":
            assert v.drawn["loss"] == 0.0
        else:
            assert 0.0 <= loss.probability <= 0.2
        assert s.mission.comms.protocol.kind == v.drawn["protocol"]
        sizes.add(s.team.size)
        protocols.add(v.drawn["protocol"])
    assert len(sizes) > 10 and protocols == set(vs.PROTOCOLS)


def test_a_draw_depends_only_on_seed_and_index():
    a = vs.draw("ocean", 3, 5)
    assert a.overrides == vs.draw("ocean", 3, 5).overrides
    assert a.overrides != vs.draw("ocean", 3, 6).overrides
    assert a.overrides != vs.draw("ocean", 4, 5).overrides
    assert a.overrides != vs.draw("pool", 3, 5).overrides


def test_wider_ranges_are_honoured():
    r = vs.Ranges(team_size=(50, 60), ocean_range_m=(9000.0, 10000.0), protocols=("tdma",))
    for i in range(10):
        v = vs.draw("ocean", 1, i, r)
        assert 50 <= v.drawn["team_size"] <= 60 and 9000 - 1 <= v.drawn["range_m"] <= 10001
        assert v.drawn["protocol"] == "tdma"
    with pytest.raises(ValueError, match="no ocean geometry"):
        vs.draw("ocean", 1, 0, vs.Ranges(ocean_range_m=(20_000.0, 21_000.0)))


def test_the_command_reproduces_the_overrides():
    v = vs.draw("pool", 2, 3)
    words = shlex.split(GEN.command(v))
    assert words[:4] == ["python", "-m", "missionsim", "run"]
    assert words[4] == f"scenarios/{v.base}"
    sets = [w for prev, w in zip(words, words[1:], strict=False) if prev == "--set"]
    values, _ = parse_sets(sets)
    assert values == GEN.overrides(v)


#: the widened ocean check of docs/mission.md ("Generalisation"), seed 2
WIDE_OCEAN = vs.Ranges(team_size=(3, 20), loss=(0.2, 0.4), ocean_range_m=(8000.0, 10500.0))


@pytest.mark.slow
def test_a_straggler_cut_by_the_time_limit_is_slow(tmp_path):
    """Widened ocean variant 5 of seed 2 (15 AUVs, TDMA, 36 % loss, 9.9 km): the team is at
    the beacon but its farthest vehicle is still swimming in when the 14,400 s limit
    stops the run. Its last readings are old (the vehicles at the beacon take no new
    rows), which the classifier once called a stale fit; it is slow, still closing in."""
    from missionsim.batch import rate_store

    v = vs.draw("ocean", 2, 5, WIDE_OCEAN)
    assert v.drawn["team_size"] == 15 and v.drawn["protocol"] == "tdma"
    rec = rate_store.measure(rate_store.RunTask(str(tmp_path), GEN.scenario_of(v), 0))
    assert not rec["converged"] and rec["pinned_vehicles"] == 0
    assert rec["cause"] == "slow" and {"closing", "stale_fit"} <= set(rec["flags"])
    assert 50.0 < rec["end_distance_m"] < 1000.0


def test_report_only_refuses_runs_stored_for_another_draw(tmp_path, capsys):
    """A folder filled with seed 1's draws is not reported as seed 2's variants: the
    stored row's scenario digest must be the variant's own, or the command exits 2."""
    from missionsim.batch import rate_store

    v = vs.draw("pool", 1, 0, vs.Ranges())
    rate_store.open_row(GEN.folder_of(tmp_path, v),
                        {"digest": GEN.scenario_of(v).digest(), "variant": 0})
    args = ["--out", str(tmp_path), "--variants", "1", "--families", "pool", "--report-only"]
    assert GEN.main([*args, "--seed", "1"]) == 0          # its own draw: reported
    capsys.readouterr()
    assert GEN.main([*args, "--seed", "2"]) == 2
    assert "holds another row (scenario digest" in capsys.readouterr().err
