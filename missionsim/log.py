"""The event recorder: one long table of everything a run emits.

Schema (every row): ``run`` (int), ``t`` (simulated s, float), ``vehicle`` (int, -1 for
team-wide events), ``event`` (str), then event-specific fields; a field an event does not
carry is missing (NaN / None) in its row. ``emit`` only appends a tuple, so recording is
cheap inside SimPy processes; the DataFrame is built once, at the end.

High-volume events can take a fixed-schema fast path: register the field names once
(``schema("sample", ("x", "y", ...))``), then ``emit_fixed(t, vehicle, "sample", values)``
appends the values tuple as it is, with no keyword dict. Both kinds of row go into the same
list, so the emission order is kept; ``frame()`` expands a fixed row into the same fields an
``emit`` with those keywords would give, so the table is identical either way.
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
        #: (t, vehicle, event, fields): a dict from ``emit``, a values tuple from
        #: ``emit_fixed`` (names in ``_schemas[event]``)
        self._rows: list[tuple[float, int, str, dict | tuple]] = []
        self._schemas: dict[str, tuple[str, ...]] = {}

    def emit(self, t: float, vehicle: int, event: str, **fields) -> None:
        """Record one event at simulated time ``t`` (s) for ``vehicle`` (-1: team)."""
        if event in self.skip:
            return
        self._rows.append((float(t), int(vehicle), event, fields))

    def schema(self, event: str, names: tuple[str, ...]) -> None:
        """Register the field names of ``event``'s fixed-schema rows (see ``emit_fixed``).

        Registering the same names again is a no-op; different names for a kind that is
        already registered are an error (rows already recorded would change meaning)."""
        names = tuple(str(n) for n in names)
        old = self._schemas.setdefault(event, names)
        if old != names:
            raise ValueError(f"event {event!r} already has fields {old}, not {names}")

    def emit_fixed(self, t: float, vehicle: int, event: str, values: tuple) -> None:
        """``emit(t, vehicle, event, **dict(zip(names, values)))`` for a registered schema,
        without building the keyword dict; ``t`` must be a float and ``vehicle`` an int
        (they are stored unconverted)."""
        if event in self.skip:
            return
        self._rows.append((t, vehicle, event, values))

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
        extra = pd.DataFrame.from_records(self._field_dicts(ev, fields))
        base = pd.DataFrame({"run": self.run, "t": t, "vehicle": veh, "event": ev})
        return pd.concat([base, extra], axis=1)

    def _field_dicts(self, events, fields) -> list[dict]:
        """Every row's fields as a dict, fixed-schema rows expanded with their names."""
        schemas = self._schemas
        out = list(fields)
        for i, f in enumerate(out):
            if type(f) is tuple:
                try:
                    names = schemas[events[i]]
                except KeyError:
                    raise ValueError(f"no schema registered for event {events[i]!r}") \
                        from None
                out[i] = dict(zip(names, f, strict=True))
        return out

    def write(self, path: str | os.PathLike) -> Path:
        """Write the table atomically, Parquet or CSV by suffix."""
        return io.write_table(path, self.frame())
