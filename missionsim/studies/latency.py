"""The latency study: protocol x team size x bit rate x loss.

``missionsim study latency --out DIR [--runs N] [--quick | --full] [--jobs J]
[--executor serial|processes|dask] [--scheduler ADDR]`` runs the sweep engine
(``missionsim.batch.sweep``) over ``scenarios/protocols/latency_base.yaml`` (two
sweeps, ``DIR/ideal`` over the team size alone, since the ideal channel ignores bit rate and
loss, and ``DIR/protocols`` over everything) and writes
``DIR/results.{parquet,csv}`` (one row per run: the swept values and the mission's
``t_first_detection_s``, ``t_all_cooperative_s``, ``t_converged_s``, ``bytes_on_air``,
``info_age_mean_s``, ...), then ``DIR/summary.csv`` (median and IQR by protocol x team size
x bit rate x loss, fraction converged), ``DIR/ratios.csv`` (each protocol's censored
median convergence time over the ideal channel's, every run counted) and one PNG per (bit
rate, loss) setting (``missionsim.analysis.latency``). It resumes like any sweep: rerun the
same command.

The protocols are swept as whole sections so each is set up comparably: TDMA gets one 7 s
slot per vehicle (the round robin's turn length), ALOHA and event-triggered their
defaults (load-scaled spacing, ``docs/comms.md``). The bit-rate axis sets ``bitrate_bps``
to Micro-Modem rates (80, 506, 5,400 bps = rates 0, 1, 5), and a bit rate equal to a
Micro-Modem rate selects that mode (``ChannelSpec``): the frame size and the frames per
packet change with it (a 32-byte broadcast at 5,400 bps is one padded 256-byte frame,
0.38 s + the 0.5 s preamble). The preamble is kept at 0.5 s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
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

#: the ocean grid's channel (the dose study's ocean scale uses the same); the PSK rates'
#: error curve pinned to the K=7 stand-in its documented tables were measured with (the
#: Micro-Modem's default is now each code's own curve: docs/comms.md, "The PSK error
#: curves"; rate 0 is unaffected)
OCEAN_PHYSICS = ("mission.comms.channel.reception=sinr",
                 "mission.comms.channel.acoustics.propagation=image",
                 "mission.comms.channel.acoustics.water_depth_m=4000",
                 "mission.comms.channel.modem_options={psk_decoding: conv_k7}")
#: the ocean scenario has no loss section; the loss axis needs its kind
CONSTANT_LOSS = ("mission.comms.channel.loss.kind=constant",)
#: same coverage per vehicle: every vehicle has two lanes whatever the team size (the lane
#: spacing is the area's width over 2 N), so the team sweeps the pool once in the same time
SAME_COVERAGE = ("mission.exhaustive.lanes_per_vehicle=2",)


@dataclass(frozen=True)
class Grid:
    """A study grid: the swept axes, the default runs per point, fixed settings, base."""

    protocols: tuple[str, ...]
    team_sizes: tuple[int, ...]
    bitrates_bps: tuple[float, ...]
    losses: tuple[float, ...]
    runs: int
    fixed: tuple[str, ...] = ()
    scenario: Path = BASE
    #: protocol sections that replace :data:`PROTOCOLS`' for this grid (name, section)
    sections: tuple[tuple[str, str], ...] = ()
    #: when set, only these protocols are swept over the losses beyond the first, at the
    #: first bit rate; every other protocol runs at the first loss only
    loss_protocols: tuple[str, ...] | None = None

    def section(self, protocol: str) -> str:
        """The protocol section this grid sweeps for ``protocol``."""
        named = dict(self.sections)
        return named[protocol] if protocol in named else PROTOCOLS[protocol]


#: the ocean's TDMA: one 10 s slot per vehicle, the round robin's turn there (5 s fix + 5 s
#: sampling; a slot holds 3.7 s on air at 80 bps + 3.3 s at 5 km + the 0.5 s guard)
OCEAN_SECTIONS = (("tdma", "{kind: tdma, slot_s: 10.0, guard_s: 0.5}"),)
#: the four real protocols, for the ocean grids whose reference comes from a dose study
OCEAN_REAL = ("round_robin", "tdma", "event_triggered", "aloha")
#: the delivery levels of the ideal channel's thinning ablation swept by ``ocean_volume``:
#: each delivery kept with probability q, the kept ones still instant
#: (``missionsim.comms.ideal``); q = 1 is the plain ideal channel
VOLUME_LEVELS = (0.0625, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)
#: the thinned ideal channels as named protocol sections, named as
#: ``missionsim.analysis.latency.protocol_label`` labels their rows
THINNED_SECTIONS = tuple((f"ideal_q{q:g}", f"{{kind: ideal, keep_probability: {q:g}}}")
                         for q in VOLUME_LEVELS)
#: count near misses under 1 m (a ``near_miss`` row each; logging only, the runs are the
#: same): beyond 24 vehicles the pool's lanes are closer than that
CROWDING = ("mission.min_separation_m=1.0",)

#: grid name -> :class:`Grid`. ``team`` removes the lane-coverage confound of the team-size
#: axis (:data:`SAME_COVERAGE`); ``scale`` is the >= 5,000-run grid sized for a Dask
#: LocalCluster on 2 cores (small teams, a 1,800 s limit, 100 paired runs a point);
#: ``team_large`` continues it beyond 8 vehicles at the same coverage per vehicle;
#: ``ocean`` is the pinger search under SINR reception over the image model (round robin
#: and ALOHA); ``ocean_axes`` adds the ideal channel as its reference, TDMA and the
#: event-triggered protocol, three Micro-Modem modes (rates 0, 3, 5: 80, 1,350 and
#: 5,400 bps) and, for the round robin, a loss axis; ``ocean_pair`` is the round robin
#: against the ideal channel alone, 40 paired runs (the ocean's closest pair);
#: ``ocean_loss`` is the loss axis at the two faster modes (rates 3 and 5) and
#: ``ocean_rate1`` the remaining distinct mode, rate 1 (506 bps; rates 2 and 4 have the
#: same bit rate and framing as rates 1 and 3 in :mod:`missionsim.comms.modem.modes`), both
#: without an ideal channel of their own: their reference is a dose study's instant runs
#: (``--reference``, :data:`OCEAN_REAL`); ``team_xl`` continues ``team_large`` to 40
#: vehicles in the same pool, lanes 0.63 m apart, near misses under 1 m counted
#: (:data:`CROWDING`), and ``team_32`` fills in 32 vehicles between 24 and 40 the same way.
#: ``ocean_volume`` sweeps how much the instant ideal channel delivers (thinned to each of
#: :data:`VOLUME_LEVELS`, and in full) beside the event-triggered protocol at 1,350 bps,
#: 30 paired runs a point; ``ocean_loss_axis`` is the loss axis (0, 10 and 20 %) at the two
#: faster modes with the ideal channel as its own reference, all on one commit.
GRIDS = {
    "quick": Grid(("ideal", "round_robin", "aloha"), (4, 10), (80,), (0.0,), 1),
    "default": Grid(tuple(PROTOCOLS), (4, 10, 40), (80, 5400), (0.0, 0.2), 3),
    "full": Grid(tuple(PROTOCOLS), (4, 6, 10, 15, 20, 30, 40), (80, 506, 5400),
                 (0.0, 0.1, 0.3), 20),
    "team": Grid(tuple(PROTOCOLS), (4, 6, 10, 16), (80,), (0.0,), 20, SAME_COVERAGE),
    "scale": Grid(tuple(PROTOCOLS), (4, 6, 8), (80, 5400), (0.0, 0.2), 100,
                  (*SAME_COVERAGE, "stop.max_time_s=1800")),
    "team_large": Grid(tuple(PROTOCOLS), (8, 10, 12, 16, 20, 24), (80,), (0.0,), 20,
                       (*SAME_COVERAGE, "stop.max_time_s=1800")),
    "ocean": Grid(("round_robin", "aloha"), (6,), (80,), (0.0,), 20,
                  (*OCEAN_PHYSICS, *CONSTANT_LOSS), bundled.path("ocean/pinger_search.yaml")),
    "ocean_axes": Grid(tuple(PROTOCOLS), (6,), (80, 1350, 5400), (0.0, 0.1, 0.2), 20,
                       (*OCEAN_PHYSICS, *CONSTANT_LOSS),
                       bundled.path("ocean/pinger_search.yaml"), OCEAN_SECTIONS,
                       ("round_robin",)),
    "ocean_pair": Grid(("ideal", "round_robin"), (6,), (80,), (0.0,), 40,
                       (*OCEAN_PHYSICS, *CONSTANT_LOSS),
                       bundled.path("ocean/pinger_search.yaml")),
    "ocean_loss": Grid(OCEAN_REAL, (6,), (1350, 5400), (0.2,), 20,
                       (*OCEAN_PHYSICS, *CONSTANT_LOSS),
                       bundled.path("ocean/pinger_search.yaml"), OCEAN_SECTIONS),
    "ocean_rate1": Grid(OCEAN_REAL, (6,), (506,), (0.0,), 20,
                        (*OCEAN_PHYSICS, *CONSTANT_LOSS),
                        bundled.path("ocean/pinger_search.yaml"), OCEAN_SECTIONS),
    "team_xl": Grid(tuple(PROTOCOLS), (40,), (80,), (0.0,), 20,
                    (*SAME_COVERAGE, "stop.max_time_s=1800", *CROWDING)),
    "team_32": Grid(tuple(PROTOCOLS), (32,), (80,), (0.0,), 20,
                    (*SAME_COVERAGE, "stop.max_time_s=1800", *CROWDING)),
    "ocean_volume": Grid(("ideal", *(name for name, _ in THINNED_SECTIONS),
                          "event_triggered"), (6,), (1350,), (0.0,), 30,
                         (*OCEAN_PHYSICS, *CONSTANT_LOSS),
                         bundled.path("ocean/pinger_search.yaml"), THINNED_SECTIONS),
    "ocean_loss_axis": Grid(("ideal", *OCEAN_REAL), (6,), (1350, 5400), (0.0, 0.1, 0.2), 20,
                            (*OCEAN_PHYSICS, *CONSTANT_LOSS),
                            bundled.path("ocean/pinger_search.yaml"), OCEAN_SECTIONS),
}


def _as_grid(grid: str | Grid) -> Grid:
    return GRIDS[grid] if isinstance(grid, str) else grid


def select(name: str, protocols=None, bitrates_bps=None, losses=None) -> Grid:
    """Grid ``name`` cut to some of its own protocols, bit rates and losses (None: all of
    that axis), in the grid's order, everything else as defined: a part of a grid, run as
    a study of its own (to split a grid into resumable chunks, or to run one point). A
    value the grid does not sweep is an error naming those it does."""
    g = GRIDS[name]

    def part(axis: str, own: tuple, wanted):
        if wanted is None:
            return own
        text = str if axis == "protocol" else (lambda v: f"{float(v):g}")
        wanted = {text(w) for w in wanted}
        if unknown := sorted(wanted - {text(v) for v in own}):
            raise ValueError(f"grid {name} has no {axis} {unknown[0]}; it sweeps "
                             + ", ".join(text(v) for v in own))
        return tuple(v for v in own if text(v) in wanted)

    kept = part("protocol", g.protocols, protocols)
    rates, kept_losses = (part("bit rate", g.bitrates_bps, bitrates_bps),
                          part("loss", g.losses, losses))
    if g.loss_protocols is None:
        return replace(g, protocols=kept, bitrates_bps=rates, losses=kept_losses)
    # the grid runs its later losses for ``loss_protocols`` at its first bit rate only: a
    # part that keeps a later loss must keep one of those protocols and that bit rate (its
    # loss sub-grid runs at the part's first bit rate), and a part without the first loss
    # is that sub-grid alone, or it would sweep points the grid has not
    loss_kept = tuple(p for p in g.loss_protocols if p in kept)
    if losses is None and not loss_kept:
        kept_losses = g.losses[:1]
    first_kept = kept_losses[0] == g.losses[0]
    if kept_losses[first_kept:] and (
            not loss_kept or rates[0] != g.bitrates_bps[0]
            or not first_kept and (set(kept) - {"ideal"} - set(g.loss_protocols)
                                   or rates != g.bitrates_bps[:1])):
        raise ValueError(f"grid {name} runs losses beyond {g.losses[0]:g} only for "
                         f"{', '.join(g.loss_protocols)} at {g.bitrates_bps[0]:g} bps: "
                         "keep its first loss only, or choose those protocols and that "
                         "bit rate")
    return replace(g, protocols=kept, bitrates_bps=rates, losses=kept_losses,
                   loss_protocols=loss_kept)


def grid_sets(name: str | Grid, protocols=None, bitrates_bps=None, losses=None
              ) -> tuple[list[str], int]:
    """The sweep's ``--set`` texts of grid ``name`` (optionally only ``protocols``,
    ``bitrates_bps``, ``losses``): its fixed settings first, then the four axes; and its
    default runs per point."""
    g = _as_grid(name)
    sets = [
        *g.fixed,
        "mission.comms.protocol=" + ",".join(g.section(p) for p in protocols or g.protocols),
        "team.size=" + ",".join(str(n) for n in g.team_sizes),
        "mission.comms.channel.bitrate_bps=" + ",".join(
            f"{r:g}" for r in bitrates_bps or g.bitrates_bps),
        "mission.comms.channel.loss.probability=" + ",".join(
            f"{p:g}" for p in losses or g.losses),
    ]
    return sets, g.runs


def _sweeps(grid: str | Grid) -> dict[str, list[str]]:
    """Sub-sweeps of a grid: the ideal channel is instant and lossless, so its runs do not
    depend on the bit rate or the loss: it is swept over the team size alone (``ideal/``)
    and its rows stand for every (bit rate, loss) setting; the others over everything
    (``protocols/``), or, with ``loss_protocols``, at the first loss, and those protocols
    over the other losses at the first bit rate (``loss/``)."""
    g = _as_grid(grid)
    others = [p for p in g.protocols if p != "ideal"]
    out = {}
    if "ideal" in g.protocols:
        sets = grid_sets(grid, ["ideal"])[0]
        out["ideal"] = sets[:-2]
    if others and g.loss_protocols is None:
        out["protocols"] = grid_sets(grid, others)[0]
    elif others:
        out["protocols"] = grid_sets(grid, others, losses=g.losses[:1])[0]
        if len(g.losses) > 1 and g.loss_protocols:
            out["loss"] = grid_sets(grid, g.loss_protocols, g.bitrates_bps[:1],
                                    g.losses[1:])[0]
    return out


def _ideal_settings(grid: str | Grid) -> list[tuple[float, float]]:
    """The (bit rate, loss) settings at which the ideal channel's runs are reported (every
    setting another protocol runs at): the ideal channel ignores both, so each of its runs
    is repeated once per setting."""
    g = _as_grid(grid)
    if g.loss_protocols is None:
        return [(float(r), float(p)) for r in g.bitrates_bps for p in g.losses]
    return [*((float(r), float(g.losses[0])) for r in g.bitrates_bps),
            *((float(g.bitrates_bps[0]), float(p)) for p in g.losses[1:])]


def _replicate_ideal(frame, grid: str | Grid):
    """The ideal rows once per (bit rate, loss) setting of the grid (same runs)."""
    import pandas as pd

    ideal = frame[frame["protocol"] == "ideal"]
    rest = frame[frame["protocol"] != "ideal"]
    copies = [ideal.assign(bitrate_bps=r, loss=p) for r, p in _ideal_settings(grid)]
    return pd.concat([*copies, rest], ignore_index=True)


def simulated_runs(table, grid: str | Grid) -> int:
    """How many runs were simulated for a study's result ``table``: its rows, each ideal
    run counted once (the table repeats it at every bit rate and loss of the grid)."""
    copies = len(_ideal_settings(grid))
    ideal = int((table["protocol"] == "ideal").sum())
    return len(table) - ideal + ideal // copies


def study_meta(grid: str, part: dict | None, executor: str, jobs: int) -> dict:
    """What a study adds to each of its sweeps' ``sweep.json``: keys of its own, so that
    none replaces the sweep's (``grid`` there is the point-by-point map of swept values;
    the study's grid name is ``study_grid``)."""
    return {"study": "latency", "study_grid": grid, "part": part or {},
            "executor": executor, "jobs": jobs}


def run_study(out: str | Path, grid: str = "default", runs: int | None = None, *,
              executor: str = "processes", jobs: int = 2, scheduler: str | None = None,
              scenario: str | Path | None = None, quiet: bool = True,
              formats: tuple[str, ...] = ("parquet", "csv"), reference=None,
              part: dict | None = None, chunk_size: int | None = None):
    """Run (or resume) the study into ``out``; returns (tidy result frame, written paths).

    ``part``: run only some of the grid's axes' values (:func:`select`'s ``protocols``,
    ``bitrates_bps``, ``losses``); its folder resumes only the same part.

    ``reference``: a ``missionsim study dose`` output folder whose fit (staleness rule off,
    as in the latency base) is drawn in ``age_panels.png``.

    ``out`` appears whole when the study is done (:func:`missionsim.io.resumable_dir`:
    the work goes on in ``.NAME.partial`` beside it, from which an interrupted study
    resumes). Writes ``out/ideal/`` and ``out/protocols/`` (two resumable sweeps), then
    ``out/results.{parquet,csv}`` (``formats``; tidy columns, the ideal rows repeated for
    each bit rate and loss) and the tables and plots of ``missionsim.analysis.latency``.
    ``chunk_size``: runs of one grid point per task (:func:`missionsim.batch.sweep.run_sweep`;
    an interrupted study keeps every finished task; the rows do not depend on it).
    """
    import pandas as pd

    from missionsim import io
    from missionsim.analysis.latency import tidy, write_report_tables
    from missionsim.batch import sweep as sw
    from missionsim.batch.executors import make_executor

    out = Path(out)
    g = select(grid, **(part or {}))
    n_runs = runs or g.runs
    scenario = scenario or g.scenario
    frames = []
    sweeps = _sweeps(g)
    built = {sub: sw.build(scenario, sets, n_runs) for sub, sets in sweeps.items()}  # checked
    # a bad --reference before anything runs; its runs are those of the grid's rule
    stale_s = base_stale(scenario)[0] if reference is not None else None
    reference_row = reference_fit(reference, stale_s=stale_s)
    reference_runs = dose_reference_runs(reference, stale_s=stale_s)
    # ``out`` is complete or absent; an interrupted study resumes from its work folder
    with io.resumable_dir(out, replaceable=io.holds(*sweeps, "results.csv",
                                                    "results.parquet")) as work:
        for sub, sweep in built.items():
            frame = sw.run_sweep(sweep, work / sub, make_executor(executor, jobs, scheduler),
                                 quiet=quiet, chunk_size=chunk_size,
                                 extra_meta=study_meta(grid, part, executor, jobs))
            frames.append(tidy(frame).drop(columns="point"))
        table = _replicate_ideal(pd.concat(frames, ignore_index=True), g)
        io.write_tables(work / "results", table, formats)
        paths = write_report_tables(table, work, reference_row, reference_runs)
    return table, io.moved(paths, work, out)


def _dose_table(folder: str | Path, name: str):
    """(path, table) of the CSV ``name`` in a ``missionsim study dose`` output folder."""
    import pandas as pd

    path = Path(folder) / name
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no {name} (run missionsim study dose --out "
                                f"{folder} first)")
    return path, pd.read_csv(path)


def base_stale(scenario) -> tuple[float | None, str | None]:
    """The stale-fit give-up (``stale_s``, ``stale_clock``) of a scenario file; (None,
    None) for a recovery policy without one (the thesis's)."""
    from missionsim import api

    recovery = api.load(scenario).mission.recovery
    return getattr(recovery, "stale_s", None), getattr(recovery, "stale_clock", None)


def _of_stale(path, frame, stale_s):
    """The rows of a dose study's ``frame`` with the stale-fit give-up ``stale_s`` (None:
    off). A folder that did not record the rule, or ran one value of it, is taken whole;
    one that swept it needs ``stale_s`` named (``...``: not named, an error)."""
    if "stale_s" not in frame or frame["stale_s"].nunique(dropna=False) <= 1:
        return frame
    if stale_s is ...:
        raise ValueError(f"{path}: the stale-fit give-up was swept "
                         f"({sorted(frame['stale_s'].dropna().unique())} s and off): name "
                         "the one to compare with")
    keep = frame["stale_s"].isna() if stale_s is None else frame["stale_s"] == stale_s
    if not keep.any():
        raise ValueError(f"{path}: no runs with recovery.stale_s = {stale_s}")
    return frame[keep]


def dose_reference_runs(folder: str | Path | None, stale_s=...):
    """The instant ideal channel's runs of a ``missionsim study dose`` folder (d = 0, the
    readings' time to live off, as in the latency grids; and, where the folder swept the
    stale-fit give-up, ``stale_s`` of it, None = off), with ``protocol`` = ideal, to pair a
    grid's runs with by run index; None without a folder."""
    if folder is None:
        return None
    path, runs = _dose_table(folder, "runs.csv")
    ref = runs[(runs["delay_s"] == 0) & runs["ttl_s"].isna()]
    if ref.empty:
        raise ValueError(f"{path}: no runs at d = 0 with the staleness rule off")
    return _of_stale(path, ref, stale_s).assign(protocol="ideal")


def reference_fit(folder: str | Path | None, ttl_s: float | None = None, stale_s=...):
    """The dose-response fit row of the time to live ``ttl_s`` (None: off) and, where the
    folder swept it, the stale-fit give-up ``stale_s`` from a ``missionsim study dose``
    output folder's ``fit.csv``; None without a folder."""
    if folder is None:
        return None
    path, fits = _dose_table(folder, "fit.csv")
    rows = fits[fits.ttl_s.isna()] if ttl_s is None else fits[fits.ttl_s == ttl_s]
    if rows.empty:
        raise ValueError(f"{path}: no fit for ttl_s={ttl_s}")
    return _of_stale(path, rows, stale_s).iloc[0]
