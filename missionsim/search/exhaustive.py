"""The exhaustive search of III.D (Fig. 10): parallel straight tracks, turning at the edge.

"The Rangers are dropped to a suitable depth and then made to swim in straight lines until
they locate the pinger." The team shares one set of parallel *lanes* across the search
area, ``spacing_m`` apart, along ``lane_axis``. Vehicle ``i`` of ``N`` takes lanes
``i, i + N, i + 2N, ...`` (so neighbouring lanes belong to different vehicles and the team
sweeps a band ``N * spacing_m`` wide per pass); it swims its first lane from the area's
edge nearer its start to the far edge, shifts to its next lane along the edge and swims
back (a lawnmower). When it runs out of lanes it sweeps the same lanes in reverse order,
and so on, for as long as the mission lasts: the lanes are made as they are reached
(``lawnmower_lanes``), so the time limit costs no memory in advance.

:class:`TrackFollower` is the guidance the mission uses: the vehicle only changes course at
a position fix (its dead reckoning assumes straight legs at constant speed between fixes,
III.E), so each leg heads for the track point one leg ahead; turns are cut by less than one
leg (7 m for a 7 s cycle at 1 m/s).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Literal

import numpy as np
from pydantic import Field, model_serializer, model_validator

from missionsim.quantities import MAX_EXTENT_M, Coordinate_m, Point2_m, check_box
from missionsim.spec import Spec


class ExhaustiveSpec(Spec):
    """Lawnmower tracks of the exhaustive phase (III.D, Fig. 10)."""

    depth_m: Coordinate_m | None = Field(
        None, description="z of the tracks (m, z up: negative below the surface); "
        "None = each vehicle's start depth")
    spacing_m: float = Field(5.0, ge=0.01, le=MAX_EXTENT_M,
                             description="distance between adjacent lanes (m)")
    speed_mps: float = Field(1.0, gt=0, le=100, description="swimming speed along the tracks (m/s)")
    low_m: Point2_m | None = Field(
        None, description="(x, y) corner of the area (m); None = the scenario's pool")
    high_m: Point2_m | None = Field(
        None, description="opposite (x, y) corner (m); None = the scenario's pool")
    lane_axis: Literal["x", "y"] = Field("x", description="the lanes run along this axis")
    lanes_per_vehicle: int | None = Field(
        None, ge=1, le=10_000, description="same coverage per vehicle: the lane spacing "
        "becomes the area's cross-track width / (lanes_per_vehicle x team size), so every "
        "vehicle has exactly this many lanes whatever the team size (spacing_m is then "
        "ignored for the lanes; the re-acquisition spiral keeps it); None = spacing_m")
    join_received: bool = Field(
        False, description="a vehicle of the mission still on its lanes that holds received "
        "readings and none of its own leaves its lanes for the best received reading (the "
        "expanding square about its place at the vehicle's own depth, then the lanes again), "
        "so that a teammate out of acoustic range of the team joins it once one packet "
        "reaches it; false = the lanes until the fit is well posed (the thesis)")

    @model_serializer(mode="wrap")
    def _without_join_off(self, handler):
        """NOTE: ``join_received: false`` (off) is left out of the dump, so every scenario
        that does not use it keeps the digest (``Scenario.digest``) it had before the field
        existed, and stored studies and sweeps of it still resume and pair."""
        data = handler(self)
        if isinstance(data, dict) and not self.join_received:
            data.pop("join_received", None)
        return data

    @model_validator(mode="after")
    def _area(self) -> ExhaustiveSpec:
        if self.low_m is not None and self.high_m is not None:
            check_box(self.low_m, self.high_m)
        return self


def lane_offsets(low: float, high: float, spacing_m: float) -> np.ndarray:
    """Cross-track coordinates of the lanes: centred cells of width ``spacing_m``."""
    n = max(1, int(np.floor((high - low) / spacing_m + 1e-9)))
    used = n * spacing_m
    first = low + 0.5 * (high - low - used) + 0.5 * spacing_m
    return first + spacing_m * np.arange(n)


def lane_spacing_m(spec: ExhaustiveSpec, team_size: int, low: float, high: float) -> float:
    """The lane spacing in use: ``spacing_m``, or with ``lanes_per_vehicle`` = k the width
    over k N, so that :func:`lane_offsets` makes exactly k N lanes (k per vehicle)."""
    if spec.lanes_per_vehicle is None:
        return spec.spacing_m
    return (high - low) / (spec.lanes_per_vehicle * max(1, int(team_size)))


def vehicle_lanes(index: int, team_size: int, n_lanes: int) -> list[int]:
    """Lanes of vehicle ``index``: ``index, index + N, ...`` (wrapped when N > lanes)."""
    own = list(range(index, n_lanes, team_size))
    return own or [index % n_lanes]


def lawnmower_lanes(start: np.ndarray, index: int, team_size: int, spec: ExhaustiveSpec,
                    low_xy, high_xy) -> Iterator[np.ndarray]:
    """Vehicle ``index``'s track from ``start``, one lane's waypoints (K, D) at a time.

    Endless: the lanes are swept forwards, then backwards, and so on; the generator stops
    only for a degenerate area (a whole pass that goes nowhere). Nothing is built in
    advance, so a long time limit costs no memory until the track is flown.
    """
    start = np.asarray(start, float)
    dims = start.shape[0]
    along = 0 if spec.lane_axis == "x" else 1
    cross = 1 - along
    lanes = lane_offsets(low_xy[cross], high_xy[cross],
                         lane_spacing_m(spec, team_size, low_xy[cross], high_xy[cross]))
    own = vehicle_lanes(index, team_size, len(lanes))
    ends = (float(low_xy[along]), float(high_xy[along]))
    near = 0 if abs(start[along] - ends[0]) <= abs(start[along] - ends[1]) else 1
    depth = start[2] if dims == 3 and spec.depth_m is None else spec.depth_m

    prev = start
    order, side = own + own[-2:0:-1] if len(own) > 2 else own, near
    while True:
        moved = False
        for lane in order:
            points = []
            for end in (side, 1 - side):
                p = np.empty(dims)
                p[along], p[cross] = ends[end], lanes[lane]
                if dims == 3:
                    p[2] = depth
                if float(np.linalg.norm(p - prev)) < 1e-9:
                    continue  # already there (a single lane, swum back and forth)
                points.append(p)
                prev = p
            side = 1 - side
            if points:
                moved = True
                yield np.array(points)
        if not moved:
            return  # a degenerate area: nowhere to go


def lawnmower_waypoints(start: np.ndarray, index: int, team_size: int, spec: ExhaustiveSpec,
                        low_xy, high_xy, max_length_m: float) -> np.ndarray:
    """Waypoints (K, D) of the track's first whole lanes at least ``max_length_m`` long."""
    start = np.asarray(start, float)
    points, length, prev = [], 0.0, start
    for lane in lawnmower_lanes(start, index, team_size, spec, low_xy, high_xy):
        for p in lane:
            length += float(np.linalg.norm(p - prev))
            points.append(p)
            prev = p
        if length >= max_length_m:
            break
    return np.array(points).reshape(-1, start.shape[0])


class TrackFollower:
    """Straight legs between fixes along the track, by pursuit of a point one leg ahead.

    The track is the polyline ``start -> waypoints``, parametrised by arc length. At each
    fix the believed position is projected onto the track near the progress so far
    (the current and the next segment); the leg heads for the track point one leg
    further on. On the track, legs follow the lanes exactly and cut each turn by less
    than one leg; off the track (position error, heading error, current), they steer
    back onto it.
    """

    def __init__(self, start: np.ndarray, waypoints: np.ndarray | Iterator[np.ndarray]):
        start = np.asarray(start, float)
        self.points = start[None, :]
        self.cum = np.zeros(1)
        self._more = None
        if isinstance(waypoints, np.ndarray | list | tuple):
            self._append(np.asarray(waypoints, float).reshape(-1, start.shape[0]))
        else:  # lanes made as the track is flown (``lawnmower_lanes``)
            self._more = iter(waypoints)
        self.progress_m = 0.0

    def _append(self, points: np.ndarray) -> None:
        if len(points):
            seg = np.linalg.norm(np.diff(np.vstack([self.points[-1:], points]), axis=0), axis=1)
            self.points = np.vstack([self.points, points])
            self.cum = np.concatenate([self.cum, self.cum[-1] + np.cumsum(seg)])

    def _extend(self, s: float, segments: int) -> None:
        """Make the track known up to arc length ``s`` and at least ``segments`` segments."""
        while self._more is not None and (self.cum[-1] <= s or len(self.cum) - 1 < segments):
            batch = [lane for _, lane in zip(range(max(8, len(self.cum) // 4)), self._more,
                                             strict=False)]
            if not batch:
                self._more = None
                break
            self._append(np.vstack(batch))

    @property
    def length_m(self) -> float:
        """Length (m) of the track known so far (all of it once it is finite)."""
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
        self._extend(self.progress_m, j0 + 2)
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
        self._extend(self.progress_m + leg_m, 0)
        d = self.point_at(self.progress_m + leg_m) - believed
        n = float(np.linalg.norm(d))
        if self.progress_m >= self.length_m or n < 1e-9:
            return np.zeros_like(believed)
        return d / n
