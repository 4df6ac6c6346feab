"""Parameter sweeps: a grid of dotted scenario paths times N runs, on any executor.

``missionsim sweep SCENARIO --set a.b=v1,v2 --set c=w1,w2 --runs N --out DIR`` runs every
point of the Cartesian product of the ``--set`` values (the first ``--set`` varies
slowest) ``N`` times and writes one row per run to ``DIR/results.parquet`` and
``DIR/results.csv``. See ``docs/sweeps.md``.

Determinism: run ``j`` of every grid point is run index ``j`` of ``run_one`` (common random
numbers: every point sees the same start positions and error draws for the same ``j``, so
differences between points are the parameters' effect, and adding a value to a ``--set``
leaves the other points' rows unchanged). A run's numbers derive from
``(scenario.seed, j)`` only, never from the executor, the job count, the chunk it was
computed in, or whether the sweep was resumed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from missionsim import __version__
from missionsim import scenario as scen
from missionsim.batch.executors import make_executor
from missionsim.batch.runner import pointmass_events, resolved_yaml, run_one
from missionsim.batch.sweep_store import Store, SweepError
from missionsim.errors import Problem, ScenarioError
from missionsim.events import typed
from missionsim.events.metadata import log_metadata

FORMATS = ("parquet", "csv")
MAX_CHUNK = 25  # runs of one grid point per task at most
#: Most grid points of one sweep: every point is validated and kept (its scenario and
#: hash) before the sweep starts. The runs per point are not limited: they are made lazily.
MAX_POINTS = 100_000


# ----------------------------------------------------------------------------- the grid

@dataclass(frozen=True)
class Assignment:
    """One ``--set PATH=V1,V2,...``: the dotted path, the value texts and parsed values."""

    path: str
    texts: tuple[str, ...]
    values: tuple[Any, ...]


def split_values(text: str) -> list[str]:
    """Split ``v1,v2,...`` at the commas outside brackets, braces and quotes."""
    parts, depth, quote, start = [], 0, None, 0
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def parse_assignment(text: str, file: str = "<scenario>") -> Assignment:
    """``PATH=V1,V2,...`` -> an :class:`Assignment` (values in YAML scalar syntax)."""
    path, eq, rhs = text.partition("=")
    path = path.strip()
    where = f"--set {text}"
    if not eq or not path:
        raise ScenarioError([Problem(where, None, path or "--set",
                                     "expected PATH=V1,V2,...")])
    texts = split_values(rhs)
    if any(t == "" for t in texts):
        raise ScenarioError([Problem(where, None, path, "empty value")])
    values = tuple(scen.parse_value(t, path) for t in texts)
    seen: dict[str, str] = {}
    for t, v in zip(texts, values, strict=True):
        key = json.dumps(v, sort_keys=True, default=repr)
        if key in seen:
            raise ScenarioError([Problem(where, None, path, f"the value {t!r} is given "
                                         f"twice (as {seen[key]!r} before)")])
        seen[key] = t
    return Assignment(path, tuple(texts), values)


def grid(assignments: list[Assignment]) -> Iterator[dict[str, Any]]:
    """The Cartesian product of the assignments' values, first assignment slowest.

    Each grid point is ``{dotted path: value}``; no assignments give one empty point.
    Made lazily, one point at a time.
    """
    paths = [a.path for a in assignments]
    for combo in itertools.product(*(a.values for a in assignments)):
        yield dict(zip(paths, combo, strict=True))


def grid_size(assignments: list[Assignment]) -> int:
    """The number of grid points (without making them)."""
    return math.prod(len(a.values) for a in assignments)


def column_value(value: Any) -> Any:
    """A swept value as a table cell: scalars as they are, lists/maps as JSON text."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value, sort_keys=True, default=str)


def _column_kind(values) -> str:
    kinds = {type(v).__name__ for v in values if v is not None}
    return "number" if kinds <= {"int", "float"} else ("mixed" if len(kinds) > 1 else "one")


# ----------------------------------------------------------------------------- a sweep

@dataclass(frozen=True)
class Point:
    """One grid point: its index, assignments and validated scenario."""

    index: int
    values: dict[str, Any]
    scenario: scen.Scenario


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the base scenario file, the grid and the runs per point."""

    scenario_path: str
    raw: dict
    assignments: tuple[Assignment, ...]
    points: tuple[Point, ...]
    runs: int
    events: bool = False
    cells: dict = field(default_factory=dict)  # path -> {repr(value): cell}

    @property
    def total(self) -> int:
        return len(self.points) * self.runs

    def scenario_hash(self) -> str:
        """A hash of what the scenario file says (comments and layout do not count)."""
        text = json.dumps(self.raw, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def cell(self, path: str, value: Any) -> Any:
        return self.cells[path][repr(value)]

    def meta(self) -> dict:
        """The identity and parameters recorded in ``sweep.json``."""
        return {
            "command": "sweep", "version": __version__, "scenario": self.scenario_path,
            "scenario_hash": self.scenario_hash(), "runs": self.runs, "events": self.events,
            "sets": [{"path": a.path, "values": list(a.values)} for a in self.assignments],
            "point_hashes": [p.scenario.digest() for p in self.points],
            "grid": [{"point": p.index, "values": {k: self.cell(k, v)
                                                   for k, v in p.values.items()}}
                     for p in self.points],
            "total_runs": self.total,
        }


def build(scenario_path: str | os.PathLike, sets: list[str] | None = None, runs: int = 20,
          *, events: bool = False) -> Sweep:
    """Parse the ``--set`` texts and validate EVERY grid point before anything runs.

    Raises :class:`ScenarioError` listing each problem once, its message naming the
    ``--set`` assignment(s) involved.
    """
    file = str(scenario_path)
    if runs < 1:
        raise ScenarioError([Problem(file, None, "--runs", f"must be >= 1, got {runs}")])
    raw, lines = scen.load_raw(scenario_path)
    assignments = [parse_assignment(s, file) for s in sets or []]
    return build_document(raw, assignments, runs, file=file, lines=lines, events=events)


def assignment(path: str, values) -> Assignment:
    """An :class:`Assignment` from Python values (the API's grid), each value's text its
    YAML spelling, as it would be written after ``--set PATH=``."""
    import yaml

    values = tuple(values) if isinstance(values, list | tuple | range) else (values,)
    if not values:
        raise ScenarioError([Problem("<grid>", None, path, "no values to sweep")])
    texts = tuple(yaml.safe_dump(v, default_flow_style=True, width=10**6).strip()
                  .removesuffix("...").strip() for v in values)
    return Assignment(path, texts, values)


def build_document(raw: dict, assignments: list[Assignment], runs: int = 20, *,
                   file: str = "<scenario>", lines=None, events: bool = False) -> Sweep:
    """A :class:`Sweep` of the raw scenario document ``raw`` (what a file says, before
    validation) over ``assignments``; every grid point validated, as :func:`build`."""
    if runs < 1:
        raise ScenarioError([Problem(file, None, "runs", f"must be >= 1, got {runs}")])
    paths = [a.path for a in assignments]
    dup = sorted({p for p in paths if paths.count(p) > 1})
    if dup:
        raise ScenarioError([Problem(file, None, dup[0], "given in more than one --set")])
    if grid_size(assignments) > MAX_POINTS:
        raise ScenarioError([Problem(file, None, "--set", f"the grid has "
                                     f"{grid_size(assignments):,} points; at most "
                                     f"{MAX_POINTS:,} (each is validated before the sweep "
                                     "starts): split the sweep")])
    texts = {a.path: dict(zip(map(repr, a.values), a.texts, strict=True)) for a in assignments}
    points, problems = [], {}
    for index, values in enumerate(grid(assignments)):
        try:
            data = scen.with_overrides(raw, values, file)
            points.append(Point(index, values, scen.validate(data, file, lines)))
        except ScenarioError as exc:
            typed = {path: texts[path][repr(v)] for path, v in values.items()}
            for p in exc.problems:
                fixed = scen.blame_override(p, values, typed)
                if fixed is p:  # a rule between fields: the file's line, and the --set
                    fixed = Problem(p.file, p.line, p.path, f"{p.message} (with "
                                    f"{_involved(p.path, values, texts)})")
                problems.setdefault(str(fixed), fixed)
    if problems:
        raise ScenarioError(list(problems.values()))
    seen: dict[str, Point] = {}
    for point in points:  # e.g. --set seed=1,1.0: two values, one scenario
        twin = seen.setdefault(point.scenario.digest(), point)
        if twin is not point:
            raise ScenarioError([Problem(file, None, "--set", f"grid points {twin.index} "
                                         f"({twin.values}) and {point.index} "
                                         f"({point.values}) are the same scenario")])
    return Sweep(file, raw, tuple(assignments), tuple(points), int(runs), events,
                 _cells(assignments))


def _involved(problem_path: str, values: dict, texts: dict) -> str:
    """The ``--set PATH=VALUE`` text(s) a problem at ``problem_path`` comes from."""
    def shown(path):
        return f"--set {path}={texts[path][repr(values[path])]}"
    hit = [p for p in values if problem_path == p or problem_path.startswith(p + ".")
           or problem_path.startswith(p + "[") or p.startswith(problem_path + ".")]
    return ", ".join(shown(p) for p in (hit or values)) or "no --set"


def _cells(assignments) -> dict:
    out = {}
    for a in assignments:
        cells = [column_value(v) for v in a.values]
        if _column_kind(cells) == "mixed":  # one column, one type: fall back to the texts
            cells = list(a.texts)
        out[a.path] = dict(zip(map(repr, a.values), cells, strict=True))
    return out


# ----------------------------------------------------------------------------- the work

@dataclass(frozen=True)
class Chunk:
    """A task: some runs of one grid point (picklable; executed by any executor)."""

    point: int
    runs: tuple[int, ...]
    scenario: scen.Scenario
    events: bool


@dataclass
class ChunkResult:
    point: int
    runs: list[int]
    rows: list[dict]
    events: pd.DataFrame | None


def run_chunk(chunk: Chunk) -> ChunkResult:
    """Execute a chunk. Point-mass runs are simulated as one vectorised batch (a run's
    result does not depend on its batch); each row's ``wall_time_s`` is then the batch's
    wall time divided by its runs. Other models go through ``run_one`` run by run."""
    if chunk.scenario.model == "pointmass":
        rows, events = _pointmass_batch(chunk)
    else:
        rows, frames = [], []
        for run in chunk.runs:
            row, frame = run_one(chunk.scenario, run, events=chunk.events)
            rows.append(row)
            frames.append(frame)
        events = _concat(frames) if chunk.events else None
    if events is not None:
        events.insert(0, "point", chunk.point)
    return ChunkResult(chunk.point, list(chunk.runs), rows, events)


def _pointmass_batch(chunk: Chunk) -> tuple[list[dict], pd.DataFrame | None]:
    """The rows ``run_one`` gives for point-mass runs, from one batched ``simulate``."""
    from missionsim import pointmass

    sc, start = chunk.scenario, time.perf_counter()
    err = sc.errors
    specs = [pointmass.RunSpec(r, err.sensor_noise_pct, err.position_m, err.heading_deg)
             for r in chunk.runs]
    res = pointmass.simulate(sc, specs, trace=chunk.events)
    wall = (time.perf_counter() - start) / len(specs)
    rows = []
    for i, run in enumerate(chunk.runs):
        updates = int(res.updates[i])
        rows.append({"run": int(run), "seed": int(sc.seed), "converged": bool(res.converged[i]),
                     "updates": updates, "sim_time_s": updates * sc.search.update_period_s,
                     "lower_bound": int(res.lower_bound[i]),
                     "straight_bound": int(res.straight_bound[i]), "wall_time_s": wall})
    return rows, pointmass_events(res.trace, sc.search.update_period_s)


def _concat(frames) -> pd.DataFrame:
    """The runs' event tables as one typed table (a concat of categoricals whose categories
    differ gives plain objects: they are typed again)."""
    frames = [f for f in frames if f is not None and len(f)]
    return typed(pd.concat(frames, ignore_index=True)) if frames else pd.DataFrame()


def default_chunk_size(points: int, runs: int, jobs: int) -> int:
    """Runs per task: at most ``MAX_CHUNK``, small enough for one task per worker.

    Large chunks pay: a point-mass batch costs about as much as its slowest run, so
    splitting a grid point finer than the workers need only adds overhead.
    """
    per_point = -(-jobs // max(points, 1))  # tasks wanted per grid point
    return max(1, min(MAX_CHUNK, runs, -(-runs // per_point)))


def chunks(sweep: Sweep, done: set[tuple[int, int]], size: int, events: bool
           ) -> Iterator[Chunk]:
    """The missing runs of every grid point, in order, cut into tasks of <= ``size``.

    Made lazily: memory does not grow with the number of runs.
    """
    for point in sweep.points:
        todo: list[int] = []
        for r in range(sweep.runs):
            if (point.index, r) not in done:
                todo.append(r)
                if len(todo) == size:
                    yield Chunk(point.index, tuple(todo), point.scenario, events)
                    todo = []
        if todo:
            yield Chunk(point.index, tuple(todo), point.scenario, events)


def _result_row(sweep: Sweep, point: Point, row: dict) -> dict:
    out = {"point": point.index}
    out.update({k: sweep.cell(k, v) for k, v in point.values.items()})
    for key, value in row.items():
        if key not in point.values:  # e.g. ``--set seed=...``: the model's seed is the same
            out[key] = value
    return out


def _write_summary(root, frame: pd.DataFrame, axes: list[str]) -> None:
    """``summary.csv``: per grid point the converged fraction with its 95 % Wilson interval
    beside the median and quartiles of the convergence time of the converged runs."""
    from missionsim import io
    from missionsim.analysis.convergence import sweep_summary

    table = sweep_summary(frame, axes)
    if not table.empty:
        io.write_csv(root / "summary.csv", table)


def run_sweep(sweep: Sweep, out: str | os.PathLike, executor=None, *,
              chunk_size: int | None = None, formats: tuple[str, ...] = FORMATS,
              quiet: bool = True, on_chunk=None, extra_meta: dict | None = None
              ) -> pd.DataFrame:
    """Run the sweep's missing runs into ``out`` and return the whole result table.

    ``executor``: an executor from :mod:`missionsim.batch.executors` (default
    serial). ``on_chunk(result)`` is called after each chunk is safely stored (tests use
    it to simulate an interruption). Returns all rows sorted by (point, run).
    """
    from tqdm import tqdm

    executor = executor or make_executor("serial", 1)
    store = Store(out)
    store.open({**sweep.meta(), **(extra_meta or {}), "status": "running"},
               resolved=lambda i: resolved_yaml(sweep.points[i].scenario))
    try:
        for point in sweep.points:
            store.save_point(point.index, lambda s=point.scenario: resolved_yaml(s))
        done = store.finished()
        size = chunk_size or default_chunk_size(len(sweep.points), sweep.runs, executor.jobs)
        todo = chunks(sweep, done, size, sweep.events)
        points = {p.index: p for p in sweep.points}
        finished = sum(1 for p, r in done if p < len(sweep.points) and 0 <= r < sweep.runs)
        bar = tqdm(total=sweep.total, initial=finished,
                   unit="run", desc="sweep", file=sys.stderr, disable=quiet, smoothing=0.1)
        with bar, executor:
            for result in executor.imap_unordered(run_chunk, todo):
                rows = [_result_row(sweep, points[result.point], r) for r in result.rows]
                meta = (None if result.events is None else
                        log_metadata(result.events, points[result.point].scenario))
                store.save_chunk(result.point, result.runs, rows, result.events, meta)
                bar.update(len(result.runs))
                if on_chunk is not None:
                    on_chunk(result)
        frame = store.rows()
        missing = sweep.total - len(frame)
        if missing:  # pragma: no cover - every chunk either stored or raised
            raise SweepError(f"{out}: {missing} runs missing after the sweep")
        store.write_results(frame, formats)
        _write_summary(store.root, frame, [a.path for a in sweep.assignments])
        from missionsim import io
        io.write_json(store.root / "sweep.json", {**sweep.meta(), **(extra_meta or {}),
                                                  "status": "complete"})
        return frame
    finally:
        store.close()
