"""``missionsim reproduce planning``: transcription, outputs and a fast smoke run."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from missionsim.cli import main
from missionsim.experiments import planning_tables as pt

REFERENCE = Path("/work/shared/reference/thesis_tables.yaml")


@pytest.mark.skipif(not REFERENCE.exists(), reason="shared thesis reference not present")
def test_transcribed_numbers_match_the_shared_reference():
    ref = yaml.safe_load(REFERENCE.read_text())
    xxiv = ref["shooting"]["XXIV_combined_turn"]
    assert [tuple(r["final_xyz"]) for r in xxiv] == [r[0] for r in pt.TABLE_XXIV]
    assert [tuple(r["costates"]) for r in xxiv] == [r[1] for r in pt.TABLE_XXIV]
    for row in ref["genetic"]["XXVI_population"]:
        cells = pt.TABLE_XXVI[row["population"]]
        for traj in ("straight", "left", "right"):
            assert cells[traj] == (row[traj]["error"], row[traj]["time"])
    for row in ref["genetic"]["XXVII_crossover_points"]:
        assert pt.TABLE_XXVII[row["points"]] == (row["time_mean"], row["time_std"],
                                                 row["error_mean"], row["error_std"])
    dpip = [r for t in ("XXVIII_one_axis", "XXIX_two_axes", "XXX_three_axes")
            for r in ref["dpip"][t]]
    assert [(tuple(r["final"]), r["nodes"], r["tf"], r["iterations"], r["error"]) for r in dpip] \
        == [row[1:] for row in pt.TABLE_DPIP]


def test_cli_smoke_run_writes_csv_and_report(tmp_path):
    out = tmp_path / "planning"
    rc = main(["reproduce", "planning", "--out", str(out), "--quick", "--max-rows", "1",
               "--tables", "XXIV,XXVII", "--random-trials", "1", "--no-progress"])
    assert rc == 0
    frame = pd.read_csv(out / "planning.csv")
    assert list(frame.columns) == ["table", "case", "quantity", "thesis", "ours", "note"]
    xxiv = frame[(frame.table == "XXIV") & frame.quantity.str.startswith("l_")]
    assert len(xxiv) == 5
    np.testing.assert_allclose(xxiv.ours, xxiv.thesis, atol=0.2)  # first row of Table XXIV
    assert set(frame.table) == {"XXIV", "XXVII"}
    report = (out / "report.md").read_text()
    assert "Table XXIV" in report and "Table XXVII" in report and "Table XXVI " not in report


def test_same_seed_same_ga_numbers(tmp_path):
    cfg = pt.settings(quick=True, repeats=1, random_trials=1) | {"max_generations": 15}
    a, _ = pt.table_xxvii(cfg, seed=3, max_rows=1)
    b, _ = pt.table_xxvii(cfg, seed=3, max_rows=1)
    err = [line["ours"] for line in a if line["quantity"] == "error_mean"]
    assert err == [line["ours"] for line in b if line["quantity"] == "error_mean"]


def test_unknown_table_is_an_error(tmp_path, capsys):
    assert main(["reproduce", "planning", "--out", str(tmp_path), "--tables", "XL"]) == 2
    assert not (tmp_path / "planning.csv").exists()


def test_dpip_rows_report_missing_planner_or_run(monkeypatch):
    monkeypatch.setattr(pt, "load_dpip", lambda: None)
    lines, report = pt.table_dpip({}, 0, max_rows=2)
    assert len(report) == 2 and all(r["m"] is None for r in report)
    assert all(np.isnan(line["ours"]) for line in lines)
    assert "not available" in pt.render_report({"DPIP": report}, pt.settings(True, 1, 1), 0)
