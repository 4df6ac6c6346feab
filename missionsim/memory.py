"""A vehicle's memory, as III.E.3 lays it out: Mylightdata, Optdata and Scratch.

Every row holds one reading and where it was taken: ``(value, x, y, z)`` (the columns of
``missionsim.comms.base.READING_COLUMNS``; z = 0 in 2D), plus, off the row, the time it
was sampled (for the information age of the readings an update uses).

``value`` is the **objective value** the cooperative fit uses (the reading transformed by
the source's objective, e.g. ``1/G``), and **better means lower** — closer to the source
for every sensible objective. Storing the objective rather than the raw reading lets
every buffer and packet rank rows with one rule whichever source or objective a scenario
picks.

- **Mylightdata** (4 rows): the best rows the vehicle itself sampled since its last
  broadcast; :meth:`Mylightdata.drain` hands them to a packet and wipes the buffer
  ("to avoid broadcasting the same data twice").
- **Optdata** (20 rows): the readings the cooperative fit uses. Positive readings are
  appended while there is room; once full, a reading enters only when it is better than
  the worst stored row, which it replaces; no repeats.
- **Scratch** (4 rows): a received packet's rows before they are sorted into Optdata.

**Repeats.** Two rows are the same reading when their positions lie within
``repeat_radius_m`` of each other (default 1 micrometre, i.e. the same believed place:
a vehicle holding station samples the same believed position 20 times in a cycle). A
repeat never adds a row; when it is better than the stored row it *replaces* it (an
improvement, which III.E.3 lets in), otherwise it is dropped. Mylightdata applies the
same rule, so a broadcast never spends its 4 rows on one place.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydantic import Field

from missionsim.spec import Spec

Row = tuple[float, float, float, float]


class MemorySpec(Spec):
    """Sizes of the three memory areas of III.E.3 and the repeat rule."""

    mylightdata_rows: int = Field(4, ge=1, description="Mylightdata rows (the thesis: 4)")
    optdata_rows: int = Field(20, ge=1, description="Optdata rows (the thesis: 20)")
    scratch_rows: int = Field(4, ge=1, description="Scratch rows (the thesis: 4)")
    repeat_radius_m: float = Field(
        1e-6, ge=0, description="rows whose positions are closer than this are repeats (m)")


class Offer(NamedTuple):
    """What happened to an offered row: ``inserted`` and the row it pushed out, if any."""

    inserted: bool
    evicted: Row | None = None
    evicted_t: float | None = None


def make_row(value: float, position) -> Row:
    """A ``(value, x, y, z)`` row from a value and a 2D or 3D position."""
    p = [float(c) for c in position]
    return (float(value), p[0], p[1], p[2] if len(p) > 2 else 0.0)


class _Buffer:
    """Fixed-capacity rows kept best-first-agnostic; the subclasses set the entry rule.

    NOTE: plain Python lists: a buffer holds at most a few tens of rows, and a vehicle
    offers it 25 rows a cycle, for which list scans beat small numpy operations.
    """

    name = "buffer"

    def __init__(self, capacity: int, repeat_radius_m: float = 1e-6):
        self.capacity = int(capacity)
        self.repeat_r2 = float(repeat_radius_m) ** 2
        self.rows: list[Row] = []
        self.times: list[float] = []

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def full(self) -> bool:
        return len(self.rows) >= self.capacity

    def _repeat_of(self, row: Row) -> int:
        _, x, y, z = row
        r2 = self.repeat_r2
        for i, (_, a, b, c) in enumerate(self.rows):
            if (a - x) ** 2 + (b - y) ** 2 + (c - z) ** 2 <= r2:
                return i
        return -1

    def _worst(self) -> int:
        values = [r[0] for r in self.rows]
        return values.index(max(values))

    def _replace(self, i: int, row: Row, t: float) -> Offer:
        old, old_t = self.rows[i], self.times[i]
        self.rows[i], self.times[i] = row, float(t)
        return Offer(True, old, old_t)

    def offer(self, row: Row, t: float) -> Offer:
        """Offer one row sampled at ``t``; the III.E.3 rule decides whether it enters."""
        if not np.isfinite(row[0]):
            return Offer(False)
        i = self._repeat_of(row)
        if i >= 0:
            return self._replace(i, row, t) if row[0] < self.rows[i][0] else Offer(False)
        if not self.full:
            self.rows.append(row)
            self.times.append(float(t))
            return Offer(True)
        worst = self._worst()
        if row[0] < self.rows[worst][0]:
            return self._replace(worst, row, t)
        return Offer(False)

    def array(self) -> np.ndarray:
        """The rows as a (n, 4) array (value, x, y, z)."""
        return np.array(self.rows, float).reshape(-1, 4)

    def check(self) -> None:
        """Raise AssertionError when an invariant is broken (used by the tests)."""
        assert len(self.rows) == len(self.times) <= self.capacity, "over capacity"
        for i in range(len(self.rows)):
            rest = self.rows[i + 1:]
            for other in rest:
                d2 = sum((a - b) ** 2 for a, b in zip(self.rows[i][1:], other[1:], strict=True))
                assert d2 > self.repeat_r2, "repeated reading"


class Mylightdata(_Buffer):
    """The best ``capacity`` own readings since the last broadcast (III.E.3)."""

    name = "mylightdata"

    def drain(self) -> tuple[np.ndarray, np.ndarray]:
        """Hand the rows (best first) and their sample times over, and wipe the buffer."""
        order = sorted(range(len(self.rows)), key=lambda i: self.rows[i][0])
        rows = np.array([self.rows[i] for i in order], float).reshape(-1, 4)
        times = np.array([self.times[i] for i in order], float)
        self.rows, self.times = [], []
        return rows, times


class Optdata(_Buffer):
    """The fit's readings: appended while there is room, then only improvements (III.E.3)."""

    name = "optdata"

    def points_values(self, dims: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(points (n, dims), values (n,), sample times (n,)) for the fit."""
        a = self.array()
        return a[:, 1: 1 + dims], a[:, 0], np.array(self.times, float)


class Scratch:
    """Incoming rows before they are sorted into Optdata (III.E.3)."""

    name = "scratch"

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.rows = np.empty((0, 4))
        self.times = np.empty(0)

    def __len__(self) -> int:
        return len(self.rows)

    def load(self, rows: np.ndarray, times: np.ndarray) -> None:
        """Take a packet's rows; a packet larger than Scratch is an error of the sender."""
        rows = np.asarray(rows, float).reshape(-1, 4)
        if len(rows) > self.capacity:
            raise ValueError(f"packet of {len(rows)} rows does not fit Scratch "
                             f"({self.capacity} rows)")
        self.rows, self.times = rows, np.asarray(times, float).reshape(-1)

    def positives(self) -> list[tuple[Row, float]]:
        """The rows holding a usable (finite) value, with their sample times."""
        return [(tuple(float(v) for v in r), float(t))
                for r, t in zip(self.rows, self.times, strict=True) if np.isfinite(r[0])]

    def clear(self) -> None:
        self.rows, self.times = np.empty((0, 4)), np.empty(0)
