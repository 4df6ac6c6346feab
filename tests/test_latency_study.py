

def test_simulated_runs_counts_each_ideal_run_once():
    import pandas as pd

    from missionsim.studies.latency import GRIDS, simulated_runs

    g = GRIDS["scale"]
    copies = len(g.bitrates_bps) * len(g.losses)
    ideal = pd.DataFrame({"protocol": ["ideal"] * (3 * copies)})
    others = pd.DataFrame({"protocol": ["aloha"] * 5 + ["tdma"] * 2})
    assert simulated_runs(pd.concat([ideal, others], ignore_index=True), "scale") == 3 + 7
    assert simulated_runs(others, "scale") == 7
