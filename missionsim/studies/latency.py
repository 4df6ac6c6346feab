"""The latency study: protocol x team size x bit rate x loss.

``missionsim study latency --out DIR [--runs N] [--quick | --full] [--jobs J]
[--executor serial|processes|dask] [--scheduler ADDR]`` runs the sweep engine
(``missionsim.batch.sweep``) over ``scenarios/protocols/latency_base.yaml`` (two
sweeps, ``DIR/ideal`` over the team size alone, since the ideal channel ignores bit rate and
loss, and ``DIR/protocols`` over everything) and writes
``DIR/results.{parquet,csv}`` (one row per run: the swept values and the mission's
``t_first_detection_s``, ``t_all_cooperative_s``, ``t_converged_s``, ``bytes_on_air``,
``info_age_mean_s``, ...), then ``DIR/summary.csv`` (median and IQR by protocol x team size
x bit rate x loss, fraction converged), ``DIR/ratios.csv`` (each protocol's median
convergence time over the ideal channel's) and one PNG per (bit rate, loss) setting
(``missionsim.analysis.latency``). It resumes like any sweep: rerun the same command.

The protocols are swept as whole sections so each is set up comparably: TDMA gets one 7 s
slot per vehicle (the round robin's turn length), ALOHA and event-triggered their
defaults (load-scaled spacing, ``docs/comms.md``). The bit-rate axis sets ``bitrate_bps``
to Micro-Modem rates (80, 506, 5,400 bps = rates 0, 1, 5), and a bit rate equal to a
Micro-Modem rate selects that mode (``ChannelSpec``): the frame size and the frames per
packet change with it (a 32-byte broadcast at 5,400 bps is one padded 256-byte frame,
0.38 s + the 0.5 s preamble). The preamble is kept at 0.5 s.
"""

from __future__ import annotations

from pathlib import Path

from missionsim import bundled

BASE = bundled.path("protocols/latency_base.yaml")

PROTOCOLS = {
    "ideal": "{kind: ideal}",
    "round_robin": "{kind: round_robin}",
    "tdma": "{kind: tdma, slot_s: 7.0, guard_s: 0.5}",
    "event_triggered": "{kind: event_triggered}",
    "aloha": "{kind: aloha}",
}

#: grid name -> (protocols, team sizes, bit rates (bps), loss probabilities, default runs)
GRIDS = {
    "quick": (("ideal", "round_robin", "aloha"), (4, 10), (80,), (0.0,), 1),
    "default": (tuple(PROTOCOLS), (4, 10, 40), (80, 5400), (0.0, 0.2), 3),
    "full": (tuple(PROTOCOLS), (4, 6, 10, 15, 20, 30, 40), (80, 506, 5400),
             (0.0, 0.1, 0.3), 20),
}


def grid_sets(name: str, protocols=None) -> tuple[list[str], int]:
    """The sweep's ``--set`` texts of grid ``name`` (optionally only ``protocols``) and
    its default runs per point."""
    all_protocols, sizes, rates, losses, runs = GRIDS[name]
    sets = [
        "mission.comms.protocol=" + ",".join(PROTOCOLS[p] for p in protocols or all_protocols),
        "team.size=" + ",".join(str(n) for n in sizes),
        "mission.comms.channel.bitrate_bps=" + ",".join(f"{r:g}" for r in rates),
        "mission.comms.channel.loss.probability=" + ",".join(f"{p:g}" for p in losses),
    ]
    return sets, runs


def _sweeps(grid: str) -> dict[str, list[str]]:
    """Sub-sweeps of a grid: the ideal channel is instant and lossless, so its runs do not
    depend on the bit rate or the loss: it is swept over the team size alone (``ideal/``)
    and its rows stand for every (bit rate, loss) setting; the others over everything."""
    protocols = GRIDS[grid][0]
    others = [p for p in protocols if p != "ideal"]
    out = {}
    if "ideal" in protocols:
        out["ideal"] = grid_sets(grid, ["ideal"])[0][:2]
    if others:
        out["protocols"] = grid_sets(grid, others)[0]
    return out


def _replicate_ideal(frame, grid: str):
    """The ideal rows once per (bit rate, loss) setting of the grid (same runs)."""
    import pandas as pd

    _, _, rates, losses, _ = GRIDS[grid]
    ideal = frame[frame["protocol"] == "ideal"]
    rest = frame[frame["protocol"] != "ideal"]
    copies = [ideal.assign(bitrate_bps=float(r), loss=float(p)) for r in rates for p in losses]
    return pd.concat([*copies, rest], ignore_index=True)


def run_study(out: str | Path, grid: str = "default", runs: int | None = None, *,
              executor: str = "processes", jobs: int = 2, scheduler: str | None = None,
              scenario: str | Path = BASE, quiet: bool = True,
              formats: tuple[str, ...] = ("parquet", "csv")):
    """Run (or resume) the study into ``out``; returns (tidy result frame, written paths).

    ``out`` appears whole when the study is done (:func:`missionsim.io.resumable_dir`:
    the work goes on in ``.NAME.partial`` beside it, from which an interrupted study
    resumes). Writes ``out/ideal/`` and ``out/protocols/`` (two resumable sweeps), then
    ``out/results.{parquet,csv}`` (``formats``; tidy columns, the ideal rows repeated for
    each bit rate and loss) and the tables and plots of ``missionsim.analysis.latency``.
    """
    import pandas as pd

    from missionsim import io
    from missionsim.analysis.latency import tidy, write_report_tables
    from missionsim.batch import sweep as sw
    from missionsim.batch.executors import make_executor

    out = Path(out)
    n_runs = runs or GRIDS[grid][4]
    frames = []
    sweeps = _sweeps(grid)
    built = {sub: sw.build(scenario, sets, n_runs) for sub, sets in sweeps.items()}  # checked
    # ``out`` is complete or absent; an interrupted study resumes from its work folder
    with io.resumable_dir(out, replaceable=io.holds(*sweeps, "results.csv",
                                                    "results.parquet")) as work:
        for sub, sweep in built.items():
            frame = sw.run_sweep(sweep, work / sub, make_executor(executor, jobs, scheduler),
                                 quiet=quiet, extra_meta={"study": "latency", "grid": grid,
                                                          "executor": executor, "jobs": jobs})
            frames.append(tidy(frame).drop(columns="point"))
        table = _replicate_ideal(pd.concat(frames, ignore_index=True), grid)
        io.write_tables(work / "results", table, formats)
        paths = write_report_tables(table, work)
    return table, io.moved(paths, work, out)
