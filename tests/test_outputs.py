"""Outputs: modes follow the umask, JSON is strict, a run folder is whole or absent and
keeps its resolved scenario."""

from __future__ import annotations

import json
import math
import os
import stat

import numpy as np
import pandas as pd
import pytest

from missionsim import cli, io
from missionsim import scenario as sc
from missionsim.batch import runner

POOL = "scenarios/thesis/pool_light_round_robin.yaml"
CORNER = "scenarios/thesis/corner.yaml"


@pytest.fixture
def umask():
    """Set the process umask for one test, then restore it."""
    saved = os.umask(0o022)
    os.umask(saved)

    def set_to(mask):
        os.umask(mask)

    yield set_to
    os.umask(saved)


def _mode(path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _strict(text: str):
    """Parse JSON refusing NaN and infinities (RFC 8259)."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077])
def test_files_and_run_folders_honour_the_umask(tmp_path, umask, mask):
    umask(mask)
    target = tmp_path / "sub" / "t.json"
    io.write_json(target, {"a": 1})
    io.write_parquet(tmp_path / "t.parquet", pd.DataFrame({"a": [1]}))
    with io.atomic_dir(tmp_path / "run") as tmp:
        io.write_text(tmp / "x.txt", "x")
    assert _mode(target) == 0o666 & ~mask
    assert _mode(tmp_path / "t.parquet") == 0o666 & ~mask
    assert _mode(tmp_path / "sub") == 0o777 & ~mask
    assert _mode(tmp_path / "run") == 0o777 & ~mask
    assert _mode(tmp_path / "run" / "x.txt") == 0o666 & ~mask


def test_json_is_strict_with_null_for_missing_values(tmp_path):
    obj = {"nan": math.nan, "inf": -math.inf, "np": np.float64("nan"), "i": np.int64(3),
           "arr": np.array([1.0, np.nan]), "nested": [{"x": (math.inf, 2.5)}], "na": pd.NA,
           "ok": 1.5, "flag": np.bool_(True)}
    io.write_json(tmp_path / "s.json", obj)
    got = _strict((tmp_path / "s.json").read_text())
    assert got == {"nan": None, "inf": None, "np": None, "i": 3, "arr": [1.0, None],
                   "nested": [{"x": [None, 2.5]}], "na": None, "ok": 1.5, "flag": True}
    assert io.dumps({"x": float("nan")}) == '{"x": null}'


def test_a_mission_that_does_not_converge_writes_strict_json(tmp_path):
    out = tmp_path / "short"
    assert cli.main(["run", POOL, "--out", str(out), "--set", "stop.max_time_s=5"]) == 0
    summary = _strict((out / "summary.json").read_text())
    assert summary["converged"] is False
    assert summary["t_converged_s"] is None and summary["info_age_mean_s"] is None


def test_the_resolved_scenario_is_saved_and_loads_back_identical(tmp_path):
    out = tmp_path / "run"
    assert cli.main(["run", CORNER, "--out", str(out), "--set", "errors.position_m=0.4",
                     "--seed", "11"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["events.parquet",
                                                     "scenario.resolved.yaml", "summary.json"]
    resolved = sc.load(out / "scenario.resolved.yaml")
    wanted = sc.load(CORNER, {"errors.position_m": 0.4, "seed": 11})
    assert resolved == wanted
    summary = _strict((out / "summary.json").read_text())
    assert summary["scenario_hash"] == resolved.digest() and summary["seed"] == 11
    text = (out / "scenario.resolved.yaml").read_text()
    assert "max_condition" in text  # defaults the file never named are filled in


def test_a_failed_run_folder_write_leaves_nothing(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), io.atomic_dir(out) as tmp:
        io.write_text(tmp / "events.parquet", "half")
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []


def test_a_rerun_replaces_an_earlier_run_whole(tmp_path):
    scen = sc.load(CORNER)
    row, events = runner.run_one(scen, 0, events=True)
    out = tmp_path / "run"
    runner.write_run(out, scen, row, events, ("parquet", "csv"))
    (out / "trajectories.png").write_bytes(b"old figure")
    other = sc.load(CORNER, {"seed": 5})
    row2, events2 = runner.run_one(other, 0, events=True)
    runner.write_run(out, other, row2, events2)
    assert sorted(p.name for p in out.iterdir()) == ["events.parquet",
                                                     "scenario.resolved.yaml", "summary.json"]
    assert _strict((out / "summary.json").read_text())["seed"] == 5
    pd.testing.assert_frame_equal(pd.read_parquet(out / "events.parquet"), events2)
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporaries left


def test_abandoned_temporaries_of_dead_processes_are_removed(tmp_path):
    dead = tmp_path / ".run.999999999-abcd1234.tmp"  # no such pid
    dead.mkdir()
    mine = tmp_path / f".run.{os.getpid()}-abcd1234.tmp"  # a live process's: kept
    mine.mkdir()
    with io.atomic_dir(tmp_path / "run") as tmp:
        io.write_text(tmp / "summary.json", "{}")
    assert not dead.exists() and mine.exists()


@pytest.mark.parametrize("case", ["foreign", "file", "under_file"])
def test_run_refuses_an_unusable_out_before_simulating(tmp_path, capsys, case):
    out = tmp_path / "out"
    if case == "foreign":
        out.mkdir()
        (out / "notes.txt").write_text("mine")
    elif case == "file":
        out.write_text("a file")
    else:
        (tmp_path / "f").write_text("a file")
        out = tmp_path / "f" / "out"
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert cli.main(["run", CORNER, "--out", str(out)]) == 2
    assert "--out" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_a_resumable_folder_is_whole_or_absent_and_an_interrupted_one_resumes(tmp_path,
                                                                               umask):
    umask(0o022)
    out = tmp_path / "study"
    work = tmp_path / ".study.partial"
    with pytest.raises(RuntimeError):
        with io.resumable_dir(out) as folder:
            assert folder == work
            io.write_text(folder / "first.txt", "1")
            raise RuntimeError("killed")
    assert not out.exists() and (work / "first.txt").read_text() == "1"  # kept to resume
    with io.resumable_dir(out) as folder:
        assert (folder / "first.txt").exists()  # the same command continues from it
        io.write_text(folder / "second.txt", "2")
    assert sorted(p.name for p in out.iterdir()) == ["first.txt", "second.txt"]
    assert not work.exists() and _mode(out) == 0o755
    # a finished folder is resumed from (its work reused), then whole again
    with io.resumable_dir(out, replaceable=io.holds("second.txt")) as folder:
        assert not out.exists() and (folder / "second.txt").exists()
    assert (out / "first.txt").exists()
    # a rerun that fails before changing anything leaves the finished folder where it was
    with pytest.raises(RuntimeError):
        with io.resumable_dir(out, replaceable=io.holds("second.txt")):
            raise RuntimeError("another study's sweep: refused")
    assert sorted(p.name for p in out.iterdir()) == ["first.txt", "second.txt"]
    assert not work.exists()
    # nothing written: no work folder is left behind
    with pytest.raises(ValueError):
        with io.resumable_dir(tmp_path / "bad"):
            raise ValueError("bad input")
    assert not (tmp_path / "bad").exists() and not (tmp_path / ".bad.partial").exists()
    # a folder of something else is refused before anything is written
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(io.OutputError, match="not empty"):
        with io.resumable_dir(tmp_path / "other"):
            pass
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def _no_temporaries(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(".")]


def test_a_reproduction_that_fails_midway_leaves_no_folder(tmp_path, monkeypatch, capsys):
    from missionsim.reproduce import planning_tables

    out = tmp_path / "planning"
    argv = ["reproduce", "planning", "--out", str(out), "--tables", "XXIV", "--quick",
            "--max-rows", "1", "--no-figures", "--quiet"]

    def broken(*args, **kwargs):
        raise RuntimeError("the report could not be drawn")

    real = planning_tables.render_report
    monkeypatch.setattr(planning_tables, "render_report", broken)
    with pytest.raises(RuntimeError):
        cli.main(argv)
    assert not out.exists() and _no_temporaries(tmp_path) == []  # planning.csv not left
    monkeypatch.setattr(planning_tables, "render_report", real)
    assert cli.main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == ["planning.csv", "report.md"]
    first = (out / "report.md").read_text()
    assert cli.main(argv) == 0  # an earlier reproduction is replaced whole
    assert (out / "report.md").read_text() == first and _no_temporaries(tmp_path) == []
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "data.txt").write_text("keep")
    assert cli.main([*argv[:2], "--out", str(tmp_path / "mine"), *argv[4:]]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["data.txt"]


def test_an_interrupted_study_leaves_no_folder_and_resumes(tmp_path, monkeypatch, capsys):
    from missionsim.studies import dose_response

    out = tmp_path / "dose"
    argv = ["study", "dose", "--out", str(out), "--runs", "1", "--delays", "0",
            "--executor", "serial", "--jobs", "1", "--quiet"]
    real = dose_response.fit_table

    def broken(*args, **kwargs):
        raise KeyboardInterrupt  # a kill after the runs, before the tables

    monkeypatch.setattr(dose_response, "fit_table", broken)
    assert cli.main(argv) == 130
    assert not out.exists()
    work = tmp_path / ".dose.partial"
    assert (work / "sweep").is_dir()  # the finished runs are kept
    monkeypatch.setattr(dose_response, "fit_table", real)
    assert cli.main(argv) == 0
    assert not work.exists()
    done = {"sweep", "runs.csv", "dose_response.csv", "fit.csv", "dose_response.png"}
    assert done <= {p.name for p in out.iterdir()}
    capsys.readouterr()
    # another study into the same folder is refused, and the finished one stays as it was
    other = [*argv[:7], "70", *argv[8:]]
    assert cli.main(other) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"missionsim study dose: --out: {out / 'sweep'}: holds a "
                          "different sweep"), err
    assert done <= {p.name for p in out.iterdir()} and not work.exists()
