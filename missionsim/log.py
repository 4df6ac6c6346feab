"""The event recorder: one long table of everything a run emits.

Schema (every row): ``run`` (int), ``t`` (simulated s, float), ``vehicle`` (int, -1 for
team-wide events), ``event`` (str), then event-specific fields; a field an event does not
carry is missing (NaN / None) in its row. ``emit`` only appends a tuple, so recording is
cheap inside SimPy processes; the DataFrame is built once, at the end.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from missionsim import io

BASE_COLUMNS = ("run", "t", "vehicle", "event")


class Recorder:
    """Collects event rows during a run and returns them as one long DataFrame."""

    def __init__(self, run: int = 0, *, skip: frozenset[str] | set[str] = frozenset()):
        self.run = int(run)
        self.skip = frozenset(skip)
        self._rows: list[tuple[float, int, str, dict]] = []

    def emit(self, t: float, vehicle: int, event: str, **fields) -> None:
        """Record one event at simulated time ``t`` (s) for ``vehicle`` (-1: team)."""
        if event in self.skip:
            return
        self._rows.append((float(t), int(vehicle), event, fields))

    def __len__(self) -> int:
        return len(self._rows)

    def count(self, event: str) -> int:
        return sum(1 for row in self._rows if row[2] == event)

    def frame(self) -> pd.DataFrame:
        """The long event table, rows in emission order."""
        if not self._rows:
            return pd.DataFrame({c: pd.Series(dtype=d) for c, d in
                                 zip(BASE_COLUMNS, ("int64", "float64", "int64", "object"),
                                     strict=True)})
        t, veh, ev, fields = zip(*self._rows, strict=True)
        extra = pd.DataFrame.from_records(list(fields))
        base = pd.DataFrame({"run": self.run, "t": t, "vehicle": veh, "event": ev})
        return pd.concat([base, extra], axis=1)

    def write(self, path: str | os.PathLike) -> Path:
        """Write the table atomically, Parquet or CSV by suffix."""
        return io.write_table(path, self.frame())
