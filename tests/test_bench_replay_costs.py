"""bench_mission.py's cost comparison of a replayed set against another commit's."""

import numpy as np
import pytest

from benchmarks.bench_mission import compare_costs


def test_compare_costs_counts_plans_dearer_and_cheaper_beyond_1e_6(tmp_path):
    saved = tmp_path / "old.npz"
    np.savez(saved, cost=np.array([1.0, 2.0, 4.0, 8.0]),
             converged=np.array([True, True, True, False]))
    # +5e-6 (dearer), +5e-7 (within), -2.5e-2 (cheaper), equal
    new = np.array([1.000005, 2.000001, 3.9, 8.0])
    line = compare_costs(new, np.array([True, True, True, True]), str(saved))
    assert "dearer > 1e-6 relative 1 (largest +5.00e-06)" in line
    assert "cheaper 1 (largest -2.50e-02)" in line
    assert "converged 4 / 4 (saved 3)" in line
    assert "of 3 converged in both" in line and "newly converged 1" in line


def test_a_plan_that_stopped_converging_is_lost_not_cheaper(tmp_path):
    saved = tmp_path / "old.npz"
    np.savez(saved, cost=np.array([2.0, 3.0]), converged=np.array([True, True]))
    line = compare_costs(np.array([1.0, 3.0]), np.array([False, True]), str(saved))
    assert "cheaper 0 (largest +0.00e+00)" in line
    assert "no longer converged 1, newly converged 0" in line
    assert "converged 1 / 2 (saved 2)" in line


def test_compare_costs_refuses_another_set(tmp_path):
    saved = tmp_path / "old.npz"
    np.savez(saved, cost=np.ones(3), converged=np.ones(3, bool))
    with pytest.raises(SystemExit, match="3 plans saved, 2 replayed"):
        compare_costs(np.ones(2), np.ones(2, bool), str(saved))
