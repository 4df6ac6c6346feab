"""Sweeps: grid expansion, validation before running, determinism across executors and
job counts, resume after an interruption, refusing a foreign folder."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from missionsim import cli
from missionsim.batch import sweep as sw
from missionsim.batch.executors import DaskExecutor, ProcessExecutor, SerialExecutor
from missionsim.batch.runner import run_one
from missionsim.batch.sweep_store import SweepError
from missionsim.errors import ScenarioError

# A small, fast variant (2D, 6 robots 14 m from the source): ~0.1 s a run on its own.
SCENARIO = ("seed: 7\ndims: 2\nteam: {size: 6, start: {kind: corner, center_m: [10, 10, -6]}}\n"
            "errors: {sensor_noise_pct: 5}\nstop: {max_updates: 100}\n")
SETS = ["errors.position_m=0,0.5", "errors.heading_deg=0,10"]
RUNS = 5


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scen") / "base.yaml"
    path.write_text(SCENARIO)
    return path


@pytest.fixture(scope="module")
def reference(scenario_file, tmp_path_factory):
    """The uninterrupted serial sweep, one run per task."""
    out = tmp_path_factory.mktemp("ref") / "out"
    frame = sw.run_sweep(sw.build(scenario_file, SETS, RUNS), out, SerialExecutor(),
                         chunk_size=1)
    return frame


def _table(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns="wall_time_s")


# ------------------------------------------------------------------ grid and --set parsing

def test_split_values_respects_brackets_and_quotes():
    assert sw.split_values("1, 2.5,flip") == ["1", "2.5", "flip"]
    assert sw.split_values("[1, 2],[3, 4]") == ["[1, 2]", "[3, 4]"]
    assert sw.split_values("'a,b',c") == ["'a,b'", "c"]
    a = sw.parse_assignment("team.start.positions_m=[[0, 0]],[[1, 1]]")
    assert a.path == "team.start.positions_m" and a.values == ([[0, 0]], [[1, 1]])


def test_grid_is_the_cartesian_product_first_set_slowest():
    a = [sw.parse_assignment("x=1,2"), sw.parse_assignment("y=a,b,c")]
    points = list(sw.grid(a))
    assert len(points) == 6
    assert points[0] == {"x": 1, "y": "a"} and points[1] == {"x": 1, "y": "b"}
    assert points[3] == {"x": 2, "y": "a"}
    assert list(sw.grid([])) == [{}]
    assert sw.grid_size(a) == 6


@pytest.mark.parametrize("text", ["noequals", "=1,2", "x=1,,2"])
def test_malformed_set_is_a_scenario_error(text):
    with pytest.raises(ScenarioError):
        sw.parse_assignment(text)


def test_every_grid_point_is_validated_and_the_message_names_the_set(scenario_file):
    with pytest.raises(ScenarioError) as info:
        sw.build(scenario_file, ["errors.position_m=0,-1", "team.size=6,8"], 3)
    text = str(info.value)
    assert "errors.position_m" in text and "--set errors.position_m=-1" in text
    assert text.count("\n") == 0  # one problem, reported once for both team sizes
    with pytest.raises(ScenarioError, match="unknown key"):
        sw.build(scenario_file, ["errors.no_such_key=1"], 3)
    with pytest.raises(ScenarioError, match="more than one --set"):
        sw.build(scenario_file, ["seed=1", "seed=2"], 3)


def test_cli_bad_set_fails_before_anything_runs(scenario_file, tmp_path, capsys):
    out = tmp_path / "never"
    code = cli.main(["sweep", str(scenario_file), "--set", "errors.heading_deg=5,500",
                         "--runs", "2", "--out", str(out), "--quiet"])
    assert code == 2
    assert not out.exists()
    err = capsys.readouterr().err
    # the bad value is blamed on the --set that gave it, not on the file's line
    assert err.startswith("--set errors.heading_deg=500: errors.heading_deg: "), err
    assert "less than or equal to 180" in err


# ------------------------------------------------------------------ rows and determinism

def test_batched_chunk_rows_equal_run_one(scenario_file):
    sweep = sw.build(scenario_file, ["errors.position_m=0.5"], 4)
    scenario = sweep.points[0].scenario
    chunk = sw.run_chunk(sw.Chunk(0, (0, 1, 2, 3), scenario, False))
    for run, row in zip(chunk.runs, chunk.rows, strict=True):
        alone, _ = run_one(scenario, run)
        assert set(row) == set(alone)
        assert {k: v for k, v in row.items() if k != "wall_time_s"} == \
               {k: v for k, v in alone.items() if k != "wall_time_s"}


def test_row_schema(reference):
    assert list(reference.columns[:4]) == ["point", "errors.position_m", "errors.heading_deg",
                                           "run"]
    for col in ("seed", "converged", "updates", "sim_time_s", "wall_time_s"):
        assert col in reference.columns
    assert len(reference) == 4 * RUNS
    assert reference.groupby("point").run.apply(list).tolist() == [list(range(RUNS))] * 4
    assert (reference.seed == 7).all()
    by_point = reference.groupby("point").updates.apply(list)
    assert by_point[0] != by_point[3]  # the overrides really reached the runs


def test_sweeping_the_seed_and_mixed_values(scenario_file, tmp_path):
    sweep = sw.build(scenario_file, ["seed=1,2", "search.hessian_repair=flip"], 2)
    frame = sw.run_sweep(sweep, tmp_path / "o")
    assert list(frame.columns).count("seed") == 1
    assert frame.seed.tolist() == [1, 1, 2, 2]
    cells = sw._cells([sw.parse_assignment("x=1,abc,[1, 2]")])["x"]  # one type per column
    assert list(cells.values()) == ["1", "abc", "[1, 2]"]
    assert list(sw._cells([sw.parse_assignment("x=1,2.5")])["x"].values()) == [1, 2.5]


@pytest.mark.parametrize("name", ["serial-chunks-of-4", "processes-2", "dask-local-2",
                                  pytest.param("dask-local-processes-2", marks=pytest.mark.slow)])
def test_same_table_whatever_the_executor(name, scenario_file, reference, tmp_path):
    sweep = sw.build(scenario_file, SETS, RUNS)
    if name.startswith("serial"):
        executor, size = SerialExecutor(), 4
    elif name.startswith("processes"):
        executor, size = ProcessExecutor(2), None
    else:  # threads start fast; the slow case runs the CLI's default, worker processes
        executor, size = DaskExecutor(2, processes="processes" in name), 2
    frame = sw.run_sweep(sweep, tmp_path / "out", executor, chunk_size=size)
    pd.testing.assert_frame_equal(_table(frame), _table(reference))
    on_disk = pd.read_parquet(tmp_path / "out" / "results.parquet")
    pd.testing.assert_frame_equal(_table(on_disk), _table(reference))
    assert len(pd.read_csv(tmp_path / "out" / "results.csv")) == len(reference)


# ------------------------------------------------------------------ resume

class _Stop(Exception):
    pass


def test_resume_after_interruption_redoes_nothing(scenario_file, reference, tmp_path):
    sweep, out = sw.build(scenario_file, SETS, RUNS), tmp_path / "out"
    seen = []

    def interrupt_after_three(result):
        seen.append(result)
        if len(seen) == 3:
            raise _Stop

    with pytest.raises(_Stop):
        sw.run_sweep(sweep, out, SerialExecutor(), chunk_size=2, on_chunk=interrupt_after_three)
    parts = sorted((out / "parts").iterdir())
    assert len(parts) == 3 and not (out / "results.parquet").exists()
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in parts}
    finished = {(r.point, run) for r in seen for run in r.runs}

    redone = []
    frame = sw.run_sweep(sweep, out, SerialExecutor(), chunk_size=2,
                         on_chunk=lambda r: redone.extend((r.point, run) for run in r.runs))
    assert len(finished) == RUNS  # chunks [0, 1], [2, 3], [4] of point 0 were kept
    assert sorted(finished | set(redone)) == [(p, r) for p in range(4) for r in range(RUNS)]
    assert len(redone) == 4 * RUNS - len(finished)
    for p in parts:
        assert (p.stat().st_mtime_ns, p.read_bytes()) == before[p.name]
    pd.testing.assert_frame_equal(_table(frame), _table(reference))
    assert json.loads((out / "sweep.json").read_text())["status"] == "complete"

    again = []
    sw.run_sweep(sweep, out, SerialExecutor(), on_chunk=again.append)
    assert again == []  # a finished sweep reruns nothing


def test_a_killed_write_leaves_no_part_and_is_cleaned(scenario_file, tmp_path):
    sweep, out = sw.build(scenario_file, ["errors.position_m=0"], 2), tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps(sweep.meta()))
    (out / "parts").mkdir()
    stale = out / "parts" / ".p000000_r000000-000001_n2.parquet.123.tmp"
    stale.write_bytes(b"half a file")
    frame = sw.run_sweep(sweep, out, SerialExecutor())
    assert len(frame) == 2 and not stale.exists()


def test_refuses_a_folder_of_another_sweep(scenario_file, tmp_path):
    out = tmp_path / "out"
    sw.run_sweep(sw.build(scenario_file, ["errors.position_m=0"], 2), out)
    for sets, runs in ((["errors.position_m=0"], 3), (["errors.position_m=0,1"], 2),
                       (["errors.heading_deg=0"], 2)):
        with pytest.raises(SweepError, match="different sweep"):
            sw.run_sweep(sw.build(scenario_file, sets, runs), out)
    other = tmp_path / "other.yaml"
    other.write_text(SCENARIO.replace("seed: 7", "seed: 8"))
    with pytest.raises(SweepError, match="scenario_hash"):
        sw.run_sweep(sw.build(other, ["errors.position_m=0"], 2), out)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="not empty"):
        sw.run_sweep(sw.build(scenario_file, ["errors.position_m=0"], 2), junk)


def test_a_folder_of_other_code_is_refused_naming_the_changed_settings(scenario_file,
                                                                      tmp_path):
    """The same sweep on code whose scenarios resolve differently (here: the stored
    point was written by code without one field and with another default) is refused,
    and the message names the first changed point and its settings."""
    import yaml

    out = tmp_path / "out"
    sweep = sw.build(scenario_file, ["errors.position_m=0,1"], 2)
    sw.run_sweep(sweep, out)
    meta = json.loads((out / "sweep.json").read_text())
    meta["point_hashes"][1] = "0" * 16
    meta["version"] = "0.0.old"
    (out / "sweep.json").write_text(json.dumps(meta))
    stored = out / "points" / "p000001.resolved.yaml"
    doc = yaml.safe_load(stored.read_text())
    doc["errors"].pop("heading_deg")
    doc["errors"]["position_m"] = 7.0
    stored.write_text(yaml.safe_dump(doc))
    with pytest.raises(SweepError, match="point_hashes differ") as err:
        sw.run_sweep(sweep, out)
    text = str(err.value)
    assert "point 1 resolves differently" in text and "0.0.old" in text
    assert "errors.heading_deg (new here" in text
    assert "errors.position_m: 7.0 -> 1.0" in text
    assert "not extended by this one" in text
    assert len(pd.read_csv(out / "results.csv")) == 4       # the stored runs untouched


def test_cli_refuses_mismatch_with_exit_2(scenario_file, tmp_path, capsys):
    args = [str(scenario_file), "--set", "errors.position_m=0", "--out", str(tmp_path / "o"),
            "--quiet"]
    assert cli.main(["sweep", *args, "--runs", "2"]) == 0
    assert cli.main(["sweep", *args, "--runs", "3"]) == 2
    assert "different sweep" in capsys.readouterr().err


# ------------------------------------------------------------------ CLI outputs

def test_cli_formats_and_events(scenario_file, tmp_path, capsys):
    out = tmp_path / "o"
    code = cli.main(["sweep", str(scenario_file), "--set", "errors.position_m=0,0.5", "--runs", "3",
                         "--chunk-size", "2", "--out", str(out), "--format", "csv", "--events",
                         "--quiet"])
    assert code == 0
    assert (out / "results.csv").exists() and not (out / "results.parquet").exists()
    events = pd.concat(pd.read_parquet(p) for p in sorted((out / "events").iterdir()))
    keys = set(zip(events.point, events.run, strict=True))
    assert sorted(keys) == [(p, r) for p in (0, 1) for r in range(3)]
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["runs"] == 3 and meta["total_runs"] == 6 and meta["scenario_hash"]
    assert [g["values"] for g in meta["grid"]] == [{"errors.position_m": 0},
                                                   {"errors.position_m": 0.5}]
    assert "6 runs" in capsys.readouterr().out


def test_scheduler_needs_dask(scenario_file, tmp_path):
    code = cli.main(["sweep", str(scenario_file), "--out", str(tmp_path / "o"), "--scheduler",
                         "tcp://127.0.0.1:1", "--quiet"])
    assert code == 2 and not (tmp_path / "o").exists()


def test_dask_workers_with_another_environment_are_refused():
    from missionsim.batch.executors import environment, version_problems

    here = environment()
    assert version_problems(here, {"tcp://a": dict(here)}) == []
    other = dict(here, missionsim="0.0.1")
    lines = version_problems(here, {"tcp://a": dict(here), "tcp://b": other})
    assert len(lines) == 1 and lines[0].startswith("tcp://b: missionsim 0.0.1 (here ")
    # the same version string on other code, or numba's kernels run as Python: refused
    changed = dict(here, source="0" * 16, numba=here["numba"] + "-nojit")
    line, = version_problems(here, {"tcp://c": changed})
    assert f"source {'0' * 16} (here {here['source']})" in line and "-nojit (here" in line


def test_the_source_fingerprint_follows_the_code(tmp_path, monkeypatch):
    """Two copies of the package hash alike; one changed byte of code or of data changes
    the hash; caches written at run time do not."""
    import shutil
    from pathlib import Path

    import missionsim
    from missionsim.batch import executors

    def fingerprint(root):
        monkeypatch.setattr(missionsim, "__file__", str(root / "__init__.py"))
        executors.source_fingerprint.cache_clear()
        try:
            return executors.source_fingerprint()
        finally:
            executors.source_fingerprint.cache_clear()

    here = Path(missionsim.__file__).parent
    copy = tmp_path / "missionsim"
    shutil.copytree(here, copy, ignore=shutil.ignore_patterns("__pycache__", "*.pyc",
                                                               "*.nbi", "*.nbc"))
    same = fingerprint(copy)
    (copy / "__pycache__").mkdir(exist_ok=True)          # caches a run writes do not count
    (copy / "__pycache__" / "rng.cpython-311.pyc").write_bytes(b"cache")
    (copy / "planning" / "steps.solve-1.py311.nbi").write_bytes(b"cache")
    assert fingerprint(copy) == same
    library = copy / "planning" / "data" / "manoeuvres.npz"   # data counts, as code does
    library.write_bytes(library.read_bytes() + b"\0")
    other_data = fingerprint(copy)
    (copy / "rng.py").write_text((copy / "rng.py").read_text() + "\n")
    changed = fingerprint(copy)
    monkeypatch.undo()
    assert same == executors.source_fingerprint() and len(same) == 16
    assert len({same, other_data, changed}) == 3
