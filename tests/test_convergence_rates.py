"""The convergence-rate benchmark: its rows, its per-run store (a kill loses nothing), the
pinned test on every run, and its table (the rate with its Wilson interval beside the
time, failures counted)."""

import importlib.util
import json
import sys
from pathlib import Path

import pandas as pd
import yaml

from missionsim import io
from missionsim.batch import rate_store

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("convergence_rates",
                                              ROOT / "benchmarks" / "convergence_rates.py")
bench = importlib.util.module_from_spec(spec)
sys.modules["convergence_rates"] = bench  # its dataclasses look their module up
spec.loader.exec_module(bench)

TINY = {
    "name": "tiny-pool", "model": "mission", "seed": 7,
    "pool": {"low_m": [-10.0, -10.0, -6.0], "high_m": [10.0, 10.0, 0.0]},
    "team": {"size": 4, "start": {"kind": "random", "low_m": [-8.0, -8.0, -5.0],
                                  "high_m": [-4.0, -4.0, -1.0]}},
    "source": {"kind": "light", "position_m": [2.0, -1.0, -3.0], "threshold": 1.0 / 36.0},
    "errors": {"sensor_noise_pct": 1.0, "position_m": 0.1, "position_axes": "xyz",
               "heading_deg": 2.0},
    "stop": {"radius_m": 3.0, "max_updates": 1000, "max_time_s": 600.0},
    "mission": {"recovery": {"progress_cycles": 15},
                "exhaustive": {"spacing_m": 2.0, "speed_mps": 1.0},
                "comms": {"protocol": {"kind": "round_robin"}}},
}


def test_rows_ideal_is_one_lossless_row_and_baseline_doubles():
    rows = bench.rows(["protocols/pool_tdma.yaml", "protocols/pool_ideal.yaml"],
                      ["own", "ideal", "tdma"], [0.0, 0.2], baseline=True)
    tdma = [r for r in rows if r.scenario == "protocols/pool_tdma.yaml"]
    # own (= tdma, listed once) x 2 losses x 2 rules + ideal x 1 x 2 rules
    assert [(r.protocol, r.loss, r.rules) for r in tdma] == [
        ("own", 0.0, "own"), ("own", 0.0, "thesis"), ("own", 0.2, "own"),
        ("own", 0.2, "thesis"), ("ideal", None, "own"), ("ideal", None, "thesis")]
    ideal = [r for r in rows if r.scenario == "protocols/pool_ideal.yaml"]
    assert [(r.protocol, r.loss) for r in ideal] == [
        ("own", None), ("own", None), ("tdma", 0.0), ("tdma", 0.0), ("tdma", 0.2),
        ("tdma", 0.2)]


def test_rules_thesis_alone_gives_only_the_twins_and_its_command_reproduces_them():
    rows = bench.rows(["ocean/pinger_search.yaml"], ["own", "ideal"], [0.2],
                      rules=("thesis",))
    assert [(r.protocol, r.loss, r.rules) for r in rows] == [
        ("own", 0.2, "thesis"), ("ideal", None, "thesis")]
    cmd = bench.command(rows[0], 100, "sinr")
    assert cmd.endswith("--scenarios ocean/pinger_search.yaml --losses 0.2 --rules thesis")
    assert bench.rows(["ocean/pinger_search.yaml"], ["own"], [0.2], baseline=True) == \
        bench.rows(["ocean/pinger_search.yaml"], ["own"], [0.2], rules=("own", "thesis"))


def test_overrides_select_the_rules_reception_protocol_and_loss():
    row = bench.Row("thesis/pool_light_round_robin.yaml", "tdma", 0.2, "own")
    sc = bench.scenario_of(row, "sinr")
    assert sc.mission.recovery.progress_cycles == 15
    assert sc.mission.comms.channel.reception == "sinr"
    assert sc.mission.comms.protocol.kind == "tdma"
    assert sc.mission.comms.channel.loss.probability == 0.2
    thesis = bench.scenario_of(bench.Row("ocean/pinger_search.yaml", "own", 0.0, "thesis"),
                               "sinr")
    assert thesis.mission.recovery.progress_cycles is None  # the file selects 20
    assert thesis.mission.memory.ttl_s is None
    near = bench.Row("drop/ocean_drop_near.yaml", "own", 0.2, "thesis")
    assert bench.scenario_of(near, "sinr").mission.step_bounds == "clip"  # the file: solve
    assert bench.scenario_of(bench.Row(near.scenario, "own", 0.2, "own"),
                             "sinr").mission.step_bounds == "solve"
    own = bench.scenario_of(bench.Row("ocean/pinger_search.yaml", "own", 0.0, "own"), "sinr")
    assert own.mission.recovery.progress_cycles == 20


def _hand_log(clipped_last: int, flown: float = 0.1) -> pd.DataFrame:
    """Vehicle 0 makes 12 updates of 1 m steps; the last ``clipped_last`` of them are
    clipped to ``flown`` m."""
    rows = []
    for u in range(12):
        rows.append({"t": 10.0 * u, "vehicle": 0, "event": "update", "update": u,
                     "status": 0, "age_mean_s": 5.0, "step_x": 0.6, "step_y": 0.8,
                     "step_z": 0.0})
        if u >= 12 - clipped_last:
            rows.append({"t": 10.0 * u, "vehicle": 0, "event": "step_clipped", "update": u,
                         "step_x": flown, "step_y": 0.0, "step_z": 0.0})
        rows.append({"t": 10.0 * u, "vehicle": 0, "event": "fix", "true_x": 0.0,
                     "true_y": 0.0, "true_z": -3.0})
    return pd.DataFrame(rows)


def test_the_pinned_test_is_made_on_converged_runs_too():
    sc = bench.scenario_of(bench.Row("protocols/pool_tdma.yaml", "own", 0.0, "own"), "sinr")
    summary = {"converged": True, "t_converged_s": 120.0, "team_size": 1}
    assert rate_store.evidence(summary, _hand_log(10), sc)["pinned_vehicles"] == 1
    assert rate_store.evidence(summary, _hand_log(9), sc)["pinned_vehicles"] == 0
    failed = rate_store.evidence({**summary, "converged": False}, _hand_log(10), sc)
    assert failed["pinned_vehicles"] == 1 and "pinned" in failed["flags"]
    # blocked: the wall took more than half of each of the last 10 steps (0.1 of 1 m);
    # a vehicle sliding along it (0.6 of 1 m flown) is pinned but not blocked
    assert rate_store.evidence(summary, _hand_log(10), sc)["blocked_vehicles"] == 1
    assert rate_store.evidence(summary, _hand_log(10, 0.6), sc)["blocked_vehicles"] == 0
    assert rate_store.evidence(summary, _hand_log(10, 0.6), sc)["pinned_vehicles"] == 1


def test_the_bounded_test_is_made_and_stored_on_converged_runs_too():
    sc = bench.scenario_of(bench.Row("protocols/pool_tdma.yaml", "own", 0.0, "own"), "sinr")
    summary = {"converged": True, "t_converged_s": 120.0, "team_size": 1}
    log = _hand_log(0)
    bounded = log[log.event == "update"].assign(event="step_bounded")
    ev = rate_store.evidence(summary, pd.concat([log, bounded], ignore_index=True), sc)
    assert ev["bounded_vehicles"] == 1 and ev["pinned_vehicles"] == 0
    last9 = bounded[bounded["update"] >= 3]
    assert rate_store.evidence(summary, pd.concat([log, last9]), sc)["bounded_vehicles"] == 0


def test_records_without_the_bounded_count_are_reported_as_unknown(tmp_path):
    rec = {"run": 0, "summary": {}, "converged": True, "t_converged_s": 100.0,
           "pinned_vehicles": 0, "cause": "", "flags": [], "wall_time_s": 1.0}
    (tmp_path / "runs").mkdir()
    io.write_json(rate_store.run_path(tmp_path, 0), rec)  # a record of the older format
    row = bench.Row("protocols/pool_tdma.yaml", "own", 0.0, "own")
    t = bench.row_table(row, tmp_path, None, False)
    assert t["bounded_runs"] is None and "| - |" in bench.markdown([t])
    io.write_json(rate_store.run_path(tmp_path, 1), {**rec, "run": 1, "bounded_vehicles": 2})
    t = bench.row_table(row, tmp_path, None, False)
    assert t["bounded_runs"] is None  # one record without it: unknown, not 1
    io.write_json(rate_store.run_path(tmp_path, 0), {**rec, "bounded_vehicles": 0})
    assert bench.row_table(row, tmp_path, None, False)["bounded_runs"] == 1


def test_measure_stores_each_run_resumes_and_reports_the_rate(tmp_path, capsys):
    file = tmp_path / "tiny.yaml"
    file.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "rates"
    argv = ["--out", str(out), "--runs", "2", "--scenarios", str(file), "--losses", "0.2",
            "--reception", "collision"]
    assert bench.main(argv) == 0
    folder = out / bench.Row(str(file), "own", 0.2, "own").label
    assert rate_store.done_runs(folder) == {0, 1}
    rec = json.loads(rate_store.run_path(folder, 1).read_text())
    assert rec["summary"]["run"] == 1 and "pinned_vehicles" in rec
    # an interrupted run leaves its events without its JSON: it is not counted, and the
    # rerun (with more runs) computes it and only the missing ones
    rate_store.run_path(folder, 1).unlink()
    stamp = rate_store.run_path(folder, 0).stat().st_mtime_ns
    assert rate_store.done_runs(folder) == {0}
    assert bench.main([*argv[:3], "3", *argv[4:]]) == 0
    assert rate_store.done_runs(folder) == {0, 1, 2}
    assert rate_store.run_path(folder, 0).stat().st_mtime_ns == stamp
    text = (out / "convergence.md").read_text()
    table = pd.read_csv(out / "convergence.csv")
    r = table.iloc[0]
    assert r.runs == 3 and 0 <= r.rate_lo <= r.rate <= r.rate_hi <= 1
    assert f"{int(r.converged)} / 3 (" in text and "Targets:" in text
    assert "NOT MET" in text  # 3 runs < 100
    assert r.run_ids == "0-2"


def test_a_row_folder_of_another_scenario_is_refused(tmp_path):
    rate_store.open_row(tmp_path / "r", {"digest": "a"})
    rate_store.open_row(tmp_path / "r", {"digest": "a"})
    try:
        rate_store.open_row(tmp_path / "r", {"digest": "b"})
    except ValueError as exc:
        assert "another row" in str(exc)
    else:
        raise AssertionError("a different row was accepted")
