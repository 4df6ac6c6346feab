"""The exhaustive search of III.D (Fig. 10): parallel straight tracks, turning at the edge.

"The Rangers are dropped to a suitable depth and then made to swim in straight lines until
they locate the pinger." The team shares one set of parallel *lanes* across the search
area, ``spacing_m`` apart, along ``lane_axis``. Vehicle ``i`` of ``N`` takes lanes
``i, i + N, i + 2N, ...`` (so neighbouring lanes belong to different vehicles and the team
sweeps a band ``N * spacing_m`` wide per pass); it swims its first lane from the area's
edge nearer its start to the far edge, shifts to its next lane along the edge and swims
back (a lawnmower). When it runs out of lanes it sweeps the same lanes in reverse order,
and so on, until the track is ``max_length_m`` long.

:class:`TrackFollower` is the guidance the mission uses: the vehicle only changes course at
a position fix (its dead reckoning assumes straight legs at constant speed between fixes,
III.E), so each leg heads for the track point one leg ahead; turns are cut by less than one
leg (7 m for a 7 s cycle at 1 m/s).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from missionsim.spec import Spec


class ExhaustiveSpec(Spec):
    """Lawnmower tracks of the exhaustive phase (III.D, Fig. 10)."""

    depth_m: float | None = Field(
        None, description="z of the tracks (m, z up: negative below the surface); "
        "None = each vehicle's start depth")
    spacing_m: float = Field(5.0, gt=0, description="distance between adjacent lanes (m)")
    speed_mps: float = Field(1.0, gt=0, description="swimming speed along the tracks (m/s)")
    low_m: tuple[float, float] | None = Field(
        None, description="(x, y) corner of the area (m); None = the scenario's pool")
    high_m: tuple[float, float] | None = Field(
        None, description="opposite (x, y) corner (m); None = the scenario's pool")
    lane_axis: Literal["x", "y"] = Field("x", description="the lanes run along this axis")


def lane_offsets(low: float, high: float, spacing_m: float) -> np.ndarray:
    """Cross-track coordinates of the lanes: centred cells of width ``spacing_m``."""
    n = max(1, int(np.floor((high - low) / spacing_m + 1e-9)))
    used = n * spacing_m
    first = low + 0.5 * (high - low - used) + 0.5 * spacing_m
    return first + spacing_m * np.arange(n)


def vehicle_lanes(index: int, team_size: int, n_lanes: int) -> list[int]:
    """Lanes of vehicle ``index``: ``index, index + N, ...`` (wrapped when N > lanes)."""
    own = list(range(index, n_lanes, team_size))
    return own or [index % n_lanes]


def lawnmower_waypoints(start: np.ndarray, index: int, team_size: int, spec: ExhaustiveSpec,
                        low_xy, high_xy, max_length_m: float) -> np.ndarray:
    """Waypoints (K, D) of vehicle ``index``'s track from ``start`` (D = 2 or 3)."""
    start = np.asarray(start, float)
    dims = start.shape[0]
    along = 0 if spec.lane_axis == "x" else 1
    cross = 1 - along
    lanes = lane_offsets(low_xy[cross], high_xy[cross], spec.spacing_m)
    own = vehicle_lanes(index, team_size, len(lanes))
    ends = (float(low_xy[along]), float(high_xy[along]))
    near = 0 if abs(start[along] - ends[0]) <= abs(start[along] - ends[1]) else 1
    depth = start[2] if dims == 3 and spec.depth_m is None else spec.depth_m

    points, length, prev = [], 0.0, start
    order, side = own + own[-2:0:-1] if len(own) > 2 else own, near
    while length < max_length_m:
        pass_start = length
        for lane in order:
            for end in (side, 1 - side):
                p = np.empty(dims)
                p[along], p[cross] = ends[end], lanes[lane]
                if dims == 3:
                    p[2] = depth
                step = float(np.linalg.norm(p - prev))
                if step < 1e-9:
                    continue  # already there (a single lane, swum back and forth)
                length += step
                points.append(p)
                prev = p
            side = 1 - side
            if length >= max_length_m:
                break
        if length == pass_start:
            break  # a degenerate area: nowhere to go
    return np.array(points).reshape(-1, dims)


class TrackFollower:
    """Straight legs between fixes along the track, by pursuit of a point one leg ahead.

    The track is the polyline ``start -> waypoints``, parametrised by arc length. At each
    fix the believed position is projected onto the track near the progress so far
    (the current and the next segment); the leg heads for the track point one leg
    further on. On the track, legs follow the lanes exactly and cut each turn by less
    than one leg; off the track (position error, heading error, current), they steer
    back onto it.
    """

    def __init__(self, start: np.ndarray, waypoints: np.ndarray):
        self.points = np.vstack([np.asarray(start, float), np.asarray(waypoints, float)])
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.progress_m = 0.0

    @property
    def length_m(self) -> float:
        return float(self.cum[-1])

    def point_at(self, s: float) -> np.ndarray:
        """The track point at arc length ``s`` (clamped to the ends)."""
        s = min(max(s, 0.0), self.length_m)
        j = min(int(np.searchsorted(self.cum, s, side="right")) - 1, len(self.cum) - 2)
        seg = self.cum[j + 1] - self.cum[j]
        frac = 0.0 if seg <= 0 else (s - self.cum[j]) / seg
        return self.points[j] + frac * (self.points[j + 1] - self.points[j])

    def _project(self, p: np.ndarray) -> float:
        """Arc length of ``p``'s projection on the current or the next segment.

        Only projections at or ahead of the progress so far count; of those the nearest
        wins, and of equally near ones the least far along. A lane swum back on itself
        overlaps its own return leg, so "equally near" happens: the earlier leg is the
        one being flown, and at a lane end the return leg is the one ahead.
        """
        j0 = max(0, int(np.searchsorted(self.cum, self.progress_m, side="right")) - 1)
        best, best_key = self.progress_m, (np.inf, np.inf)
        for j in range(j0, min(j0 + 2, len(self.cum) - 1)):
            a, b = self.points[j], self.points[j + 1]
            ab = b - a
            den = float(ab @ ab)
            u = 0.0 if den <= 0 else min(max(float((p - a) @ ab) / den, 0.0), 1.0)
            s = self.cum[j] + u * np.sqrt(den)
            if s < self.progress_m - 1e-9:
                continue  # behind the vehicle's progress along the track
            key = (round(float(np.linalg.norm(a + u * ab - p)), 9), s)
            if key < best_key:
                best, best_key = s, key
        return max(best, self.progress_m)

    def direction(self, believed: np.ndarray, leg_m: float) -> np.ndarray:
        """Unit heading for the next leg from ``believed`` (zeros once the track is done)."""
        believed = np.asarray(believed, float)
        self.progress_m = self._project(believed)
        d = self.point_at(self.progress_m + leg_m) - believed
        n = float(np.linalg.norm(d))
        if self.progress_m >= self.length_m or n < 1e-9:
            return np.zeros_like(believed)
        return d / n
