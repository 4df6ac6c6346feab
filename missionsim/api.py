"""The Python API: what a notebook or a script calls (the command line is a layer over it).

::

    import missionsim.api as ms

    base = ms.load("thesis/corner")                     # a bundled scenario, or a YAML path
    noisy = ms.variant(base, {"errors.sensor_noise_pct": 5, "team.size": 8})
    result = ms.run(noisy, run=0)                       # result.events, result.summary
    table = ms.sweep(base, {"errors.position_m": [0, 0.5]}, runs=10, executor="processes")

- :func:`load` reads and validates a scenario file (or a bundled scenario by name).
- :func:`variant` derives a scenario by dotted paths, validated exactly as ``--set`` is:
  the values are applied to what the scenario's document says and the whole document is
  validated again; a bad value raises :class:`~missionsim.errors.ScenarioError`.
- :func:`run` simulates one run and returns its events (a ``pandas.DataFrame``) and summary
  (a ``pandas.Series``); with ``out`` it also writes the run folder ``missionsim run``
  writes.
- :func:`sweep` runs a grid given as ``{dotted path: [values]}`` (first key slowest) ``runs``
  times on any executor and returns the results table, one row per run. With ``out`` the
  sweep is resumable, exactly as ``missionsim sweep``.

Same seed, same numbers: every run draws from streams derived from ``(seed, run)``, so
a notebook, the command line and every executor give the same rows.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from missionsim.errors import ScenarioError

if TYPE_CHECKING:  # the heavy modules load on first use, not on ``import missionsim.api``
    import pandas as pd

    from missionsim.scenario import Scenario

__all__ = ["RunResult", "ScenarioError", "load", "run", "scenario_file", "sweep", "variant"]


def load(source: str | os.PathLike, overrides: dict[str, Any] | None = None,
         texts: dict[str, str] | None = None) -> Scenario:
    """The validated scenario of a YAML file, or of a bundled scenario by name
    (``"thesis/corner"``, ``"protocols/latency_base"``; :func:`missionsim.bundled.names`).

    ``overrides`` (``{dotted path: value}``) are applied as ``--set`` would apply them.
    Raises :class:`~missionsim.errors.ScenarioError` (``FILE:LINE: field: message``; a
    bad override as ``--set PATH=VALUE: field: message``, ``texts`` the values as typed).
    """
    from missionsim import scenario as sc

    return sc.load(scenario_file(source), dict(overrides or {}), texts)


def scenario_file(source: str | os.PathLike) -> Path:
    """``source`` if it is a file, else the bundled scenario of that name if there is one
    (else ``source``, whose loading then reports that it cannot be read)."""
    from missionsim import bundled

    path = Path(source)
    if path.exists() or path.is_absolute():
        return path
    try:
        return bundled.path(str(source))
    except FileNotFoundError:
        return path


def _document(scenario: Scenario) -> dict:
    """What the scenario's document said: the values given, not the defaults filled in
    (so that switching a ``kind`` does not carry the old kind's defaults along)."""
    return scenario.model_dump(mode="json", exclude_unset=True)


def variant(scenario: Scenario, overrides: dict[str, Any] | None = None,
            **fields: Any) -> Scenario:
    """A copy of ``scenario`` with ``{dotted path: value}`` applied and validated again.

    ``variant(base, {"mission.comms.protocol.kind": "tdma"})``; top-level fields may be
    keywords: ``variant(base, seed=4)``. The same checks as ``--set`` (the whole scenario,
    cross-field rules included); a bad value raises
    :class:`~missionsim.errors.ScenarioError` naming the field.
    """
    from missionsim import scenario as sc

    changes = {**(overrides or {}), **fields}
    file = f"<variant of {scenario.name}>"
    return sc.validate(sc.with_overrides(_document(scenario), changes, file), file)


@dataclass(frozen=True)
class RunResult:
    """One run: its scenario, run index, event log and summary."""

    scenario: Scenario
    run: int
    events: pd.DataFrame
    summary: pd.Series

    @property
    def converged(self) -> bool:
        return bool(self.summary.get("converged", False))


def run(scenario: Scenario | str | os.PathLike, run: int = 0, *,
        out: str | os.PathLike | None = None,
        formats: tuple[str, ...] = ("parquet",), progress: bool = False) -> RunResult:
    """Simulate run ``run`` of ``scenario`` (a scenario, a file or a bundled name).

    Returns the events (one long table, ``docs/log_schema.md``) and the summary (the
    contents of ``summary.json``; missing values are ``None``). With ``out`` the run
    folder is written as ``missionsim run`` writes it (whole or not at all); a folder that
    holds something other than an earlier run raises :class:`missionsim.io.OutputError`
    before anything is simulated. ``progress``: a bar on stderr (simulated seconds of a
    mission, updates of a point-mass run).
    """
    import pandas as pd

    from missionsim import io
    from missionsim.batch.runner import (
        is_run_folder,
        progress_unit,
        run_one,
        summary,
        write_run,
    )

    if not hasattr(scenario, "model_dump"):
        scenario = load(scenario)
    if not isinstance(run, int) or isinstance(run, bool) or run < 0:
        raise ValueError(f"run must be an integer >= 0, got {run!r}")
    if out is not None:  # an unusable folder is refused before the simulation, not after
        io.check_dir(out, replaceable=is_run_folder)
    total, unit = progress_unit(scenario)
    with _bar(total, unit, f"{scenario.name} run {run}", progress) as advance:
        row, events = run_one(scenario, run, events=True,
                              progress=advance if progress else None)
        advance((row.get("sim_time_s") if unit == "s" else row.get("updates")) or 0)  # the end
    if out is not None:
        write_run(out, scenario, row, events, formats)
    return RunResult(scenario, run, events, pd.Series(io.jsonable(summary(scenario, row)),
                                                      dtype=object))


@contextlib.contextmanager
def _bar(total: float, unit: str, desc: str, enabled: bool):
    """A tqdm bar on stderr; yields ``advance(position)`` (an absolute position)."""
    if not enabled:
        yield lambda position: None
        return
    import sys

    from tqdm import tqdm

    with tqdm(total=total, unit=unit, desc=desc, file=sys.stderr, dynamic_ncols=True,
              bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} {unit} [{elapsed}<{remaining}]"
              ) as bar:
        def advance(position: float) -> None:
            bar.update(min(float(position), total) - bar.n)

        yield advance


def sweep(scenario: Scenario | str | os.PathLike, grid: dict[str, Any] | None = None,
          runs: int = 20, *, executor: Any = "serial", jobs: int = 1,
          scheduler: str | None = None, out: str | os.PathLike | None = None,
          events: bool = False, progress: bool = False, chunk_size: int | None = None,
          formats: tuple[str, ...] = ("parquet", "csv"), meta: dict | None = None
          ) -> pd.DataFrame:
    """Run every point of ``grid`` (``{dotted path: [values]}``, the Cartesian product,
    first key slowest) ``runs`` times; the results table, one row per run, sorted by
    (point, run), with one column per swept path. (``grid`` may also be a sequence of
    ``(path, values)`` pairs or parsed ``--set`` assignments; a path given twice is an
    error.)

    ``scenario``: a scenario (its document is swept), a YAML file or a bundled name (the
    file's document is swept, and problems are reported at its lines). ``executor``:
    ``"serial"``, ``"processes"`` (``jobs`` local processes), ``"dask"`` (``scheduler``
    address, or a local cluster of ``jobs`` workers), or an executor object of
    :mod:`missionsim.batch.executors`. Every grid point is validated before anything runs,
    as ``--set`` is (:class:`~missionsim.errors.ScenarioError`). ``out``: the sweep folder
    (resumable: call again to finish an interrupted sweep); by default a temporary folder,
    removed afterwards. ``meta``: extra entries recorded in ``out/sweep.json``.
    """
    from missionsim import scenario as sc
    from missionsim.batch import sweep as sw
    from missionsim.batch.executors import make_executor

    items = (grid or {}).items() if isinstance(grid, dict) or grid is None else grid
    assignments = [item if isinstance(item, sw.Assignment) else sw.assignment(*item)
                   for item in items]
    if hasattr(scenario, "model_dump"):
        file, raw, lines = f"<sweep of {scenario.name}>", _document(scenario), None
    else:
        file = str(scenario)
        raw, lines = sc.load_raw(scenario_file(scenario))
    plan = sw.build_document(raw, assignments, runs, file=file, lines=lines, events=events)
    if isinstance(executor, str):
        executor = make_executor(executor, jobs, scheduler)
    options = {"chunk_size": chunk_size, "formats": formats, "quiet": not progress,
               "extra_meta": meta}
    if out is not None:
        return sw.run_sweep(plan, out, executor, **options)
    with tempfile.TemporaryDirectory(prefix="missionsim-sweep-") as tmp:
        return sw.run_sweep(plan, Path(tmp) / "sweep", executor, **options)
