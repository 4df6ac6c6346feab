"""The durable, append-only store of a sweep's finished runs inside its output folder.

Layout of ``DIR``::

    sweep.json            what this sweep is (scenario hash, grid, runs, ...), written first
    parts/*.parquet       the rows of one finished chunk each, written atomically
    events/*.parquet      the event tables of the same chunk (``--events`` only)
    points/pNNNNNN.resolved.yaml  each grid point's scenario, every default filled in
    results.parquet/.csv  every row, sorted by (point, run), written at the end

A chunk's events file is written before its rows file, and each appears whole or not at
all (``missionsim.io``), so a rows part present means its chunk is finished. On restart the
(point, run) keys of all parts are the runs not to redo. ``sweep.lock`` (an advisory
``flock``) keeps two sweeps from writing into one folder at once.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from missionsim import io

#: The parts of ``sweep.json`` that must match for a sweep to resume into a folder.
IDENTITY = ("scenario_hash", "sets", "runs", "events", "point_hashes")


class SweepError(io.OutputError):
    """A sweep cannot start (wrong output folder, locked, bad options); exit code 2 (an
    :class:`missionsim.io.OutputError`, so every command that runs sweeps reports it)."""


def _canon(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=str)


def _startup_leftover(entry: Path) -> bool:
    """Whether ``entry`` is something a sweep's start-up creates before ``sweep.json``."""
    if entry.name == "sweep.lock" or _temporary(entry):
        return True
    if entry.name in ("parts", "events") and entry.is_dir():
        return all(_temporary(e) for e in entry.iterdir())
    return False


def _flat(doc, prefix: str = "") -> dict:
    """A nested mapping as {dotted path: leaf value} (lists are leaves)."""
    if not isinstance(doc, dict):
        return {prefix: doc}
    out = {}
    for k, v in doc.items():
        out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _temporary(entry: Path) -> bool:
    return entry.name.startswith(".") and entry.name.endswith(".tmp")


class Store:
    """Finished rows and events of one sweep in folder ``root``."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.parts = self.root / "parts"
        self.events = self.root / "events"
        self.points = self.root / "points"
        self._lock = None

    # ------------------------------------------------------------ opening, identity
    def open(self, meta: dict, resolved=None) -> None:
        """Create or reopen the folder for the sweep described by ``meta``.

        Refuses a folder holding a different sweep (any ``IDENTITY`` field differs) or
        something that is not a sweep at all. ``resolved(i)``, if given, is this
        command's resolved YAML of grid point ``i``: when only the point hashes differ
        (the same command on code whose scenarios resolve differently, e.g. a new
        field), the refusal names the first point and the settings that changed. Safe
        against a kill at any moment: what a killed start-up can leave before
        ``sweep.json`` exists (the lock file, empty ``parts/`` or ``events/``, temporary
        files) is recognised as this command's own and reused, so the rerun proceeds.
        """
        path = self.root / "sweep.json"
        if self.root.exists() and not self.root.is_dir():
            raise SweepError(f"{self.root}: exists and is not a folder")
        self._refuse_foreign(path)  # before creating anything in someone else's folder
        self.root.mkdir(parents=True, exist_ok=True)
        self._acquire()
        try:  # under the lock: no other sweep changes the folder from here on
            if path.exists():
                self._check_same(json.loads(path.read_text(encoding="utf-8")), meta, resolved)
            else:
                self._refuse_foreign(path)
            self._clean_temporaries()
            self.parts.mkdir(exist_ok=True)
            io.write_json(path, meta)
        except BaseException:
            self.close()
            raise

    def _refuse_foreign(self, path: Path) -> None:
        if path.exists() or not self.root.is_dir():
            return
        foreign = [e.name for e in self.root.iterdir() if not _startup_leftover(e)]
        if foreign:
            raise SweepError(f"{self.root}: folder is not empty and holds no sweep.json "
                             f"(found {', '.join(sorted(foreign)[:3])}); choose a new or "
                             "empty --out folder")

    def _check_same(self, old: dict, new: dict, resolved=None) -> None:
        differ = [k for k in IDENTITY if _canon(old.get(k)) != _canon(json.loads(_canon(new[k])))]
        if differ:
            what = ", ".join(differ)
            why = self._point_change(old, new, resolved) if differ == ["point_hashes"] else ""
            raise SweepError(f"{self.root}: holds a different sweep ({what} differ from this "
                             f"command's){why}; use another --out folder, or delete this one "
                             "to start over")

    def _point_change(self, old: dict, new: dict, resolved) -> str:
        """Why the point hashes differ: the first changed point's settings, from its stored
        resolved scenario and this command's (``resolved``); '' when either is missing.
        The runs stored here are another code's, which this code does not reproduce, so
        they are never extended by it (a new field's default can change behaviour)."""
        import yaml

        pairs = zip(old.get("point_hashes") or [], new["point_hashes"], strict=False)
        first = next((i for i, (a, b) in enumerate(pairs) if a != b), None)
        stored = self.points / f"p{first:06d}.resolved.yaml" if first is not None else None
        if resolved is None or stored is None or not stored.is_file():
            return ""
        was = _flat(yaml.safe_load(stored.read_text(encoding="utf-8")))
        now = _flat(yaml.safe_load(resolved(first)))
        changed = [f"{k} (new here: {now[k]!r})" if k not in was else
                   f"{k} (no longer known)" if k not in now else f"{k}: {was[k]!r} -> {now[k]!r}"
                   for k in sorted(set(was) | set(now)) if was.get(k, ...) != now.get(k, ...)]
        shown = "; ".join(changed[:4]) + (f"; and {len(changed) - 4} more"
                                          if len(changed) > 4 else "")
        return (f": point {first} resolves differently with this code (missionsim "
                f"{new.get('version')}; the stored runs: {old.get('version')}) at {shown}. "
                "The stored runs are another code's and are not extended by this one: rerun "
                "with the code that made them to add runs")

    def _acquire(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no locking
            return
        self._lock = open(self.root / "sweep.lock", "w")  # noqa: SIM115 - held until close
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            self._lock = None
            raise SweepError(f"{self.root}: another sweep is writing into this folder") from None

    def close(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def _clean_temporaries(self) -> None:
        """Remove the temporary files of writes a killed process never finished."""
        for folder in (self.root, self.parts, self.events, self.points):
            if folder.exists():
                for tmp in folder.glob(".*.tmp"):
                    tmp.unlink(missing_ok=True)

    # ------------------------------------------------------------ finished runs
    def finished(self) -> set[tuple[int, int]]:
        """The (point, run) keys of every finished run."""
        keys: set[tuple[int, int]] = set()
        for part in sorted(self.parts.glob("*.parquet")):
            table = pq.read_table(part, columns=["point", "run"])
            keys.update(zip(table.column("point").to_pylist(), table.column("run").to_pylist(),
                            strict=True))
        return keys

    def save_point(self, index: int, resolved_yaml) -> None:
        """Keep grid point ``index``'s resolved scenario (``resolved_yaml()`` gives its
        text), once: a resumed sweep leaves the stored one as it is."""
        path = self.points / f"p{index:06d}.resolved.yaml"
        if not path.exists():
            io.write_text(path, resolved_yaml())

    @staticmethod
    def chunk_name(point: int, runs: list[int]) -> str:
        return f"p{point:06d}_r{runs[0]:06d}-{runs[-1]:06d}_n{len(runs)}.parquet"

    def save_chunk(self, point: int, runs: list[int], rows: list[dict],
                   events: pd.DataFrame | None, metadata: dict | None = None) -> None:
        """Persist one finished chunk: events first (with their file ``metadata``), then
        its rows (the commit mark)."""
        name = self.chunk_name(point, runs)
        if events is not None:
            io.write_parquet(self.events / name, events, metadata)
        io.write_parquet(self.parts / name, pd.DataFrame(rows))

    def rows(self) -> pd.DataFrame:
        """Every finished row, one per (point, run), sorted by (point, run)."""
        frames = [pd.read_parquet(p) for p in sorted(self.parts.glob("*.parquet"))]
        if not frames:
            return pd.DataFrame()
        frame = pd.concat(frames, ignore_index=True)
        frame = frame.drop_duplicates(["point", "run"], keep="first")
        return frame.sort_values(["point", "run"], kind="stable").reset_index(drop=True)

    def write_results(self, frame: pd.DataFrame, formats: tuple[str, ...]) -> list[Path]:
        out = []
        if "parquet" in formats:
            out.append(io.write_parquet(self.root / "results.parquet", frame))
        if "csv" in formats:
            out.append(io.write_csv(self.root / "results.csv", frame))
        return out
