"""Lawnmower tracks of the exhaustive search (III.D, Fig. 10)."""

import numpy as np
import pytest

from missionsim.search.exhaustive import (
    ExhaustiveSpec,
    TrackFollower,
    lane_offsets,
    lawnmower_waypoints,
    vehicle_lanes,
)

LOW, HIGH = (-25.0, -25.0), (25.0, 25.0)


def test_lanes_are_evenly_spaced_inside_the_area():
    lanes = lane_offsets(-25.0, 25.0, 5.0)
    assert len(lanes) == 10
    np.testing.assert_allclose(np.diff(lanes), 5.0)
    assert lanes[0] == pytest.approx(-22.5) and lanes[-1] == pytest.approx(22.5)


def test_team_interleaves_lanes():
    got = [vehicle_lanes(i, 3, 10) for i in range(3)]
    assert got == [[0, 3, 6, 9], [1, 4, 7], [2, 5, 8]]
    assert sorted(sum(got, [])) == list(range(10))
    assert vehicle_lanes(12, 20, 10) == [2]  # more vehicles than lanes: wrap


def test_track_is_parallel_straight_lanes_at_depth_turning_at_the_edges():
    spec = ExhaustiveSpec(depth_m=-6.0, spacing_m=5.0)
    wp = lawnmower_waypoints(np.array([-20.0, -20.0, -1.0]), 0, 2, spec, LOW, HIGH, 600.0)
    assert np.all(wp[:, 2] == -6.0)
    assert set(np.round(wp[:, 0], 9)) <= {-25.0, 25.0}  # every waypoint on an edge
    # odd legs run along x (a lane), even legs shift across at the edge
    legs = np.diff(wp, axis=0)
    along = legs[1::2]  # waypoint 0->1 is the first lane, 1->2 the shift, ...
    np.testing.assert_allclose(legs[0::2][:, 1], 0.0)  # lanes are straight along x
    np.testing.assert_allclose(along[:, 0], 0.0)  # shifts happen at the edges
    assert np.all(np.abs(along[:, 1]) == pytest.approx(10.0))  # 2 vehicles x 5 m
    # starts at the near edge and ends at least max_length along
    assert wp[0, 0] == -25.0
    length = np.linalg.norm(np.diff(np.vstack([[-20, -20, -1], wp]), axis=0), axis=1).sum()
    assert length >= 600.0


def test_2d_tracks_and_y_lanes():
    spec = ExhaustiveSpec(spacing_m=10.0, lane_axis="y")
    wp = lawnmower_waypoints(np.array([0.0, 30.0]), 1, 2, spec, LOW, HIGH, 300.0)
    assert wp.shape[1] == 2
    assert set(np.round(wp[:, 1], 9)) <= {-25.0, 25.0}
    assert wp[0, 1] == 25.0  # nearer edge first


def test_follower_follows_lanes_and_cuts_turns_by_less_than_a_leg():
    start = np.array([0.0, 0.0])
    wp = np.array([[30.0, 0.0], [30.0, 30.0]])
    f = TrackFollower(start, wp)
    np.testing.assert_allclose(f.direction(start, 7.0), [1.0, 0.0])
    np.testing.assert_allclose(f.direction(np.array([14.0, 0.0]), 7.0), [1.0, 0.0])
    d = f.direction(np.array([28.0, 0.0]), 7.0)  # the turn: heads for (30, 5)
    np.testing.assert_allclose(d, np.array([2.0, 5.0]) / np.hypot(2.0, 5.0))
    np.testing.assert_allclose(f.direction(np.array([30.0, 30.0]), 7.0), [0.0, 0.0])


def test_follower_steers_back_onto_the_track():
    f = TrackFollower(np.array([0.0, 0.0]), np.array([[100.0, 0.0]]))
    d = f.direction(np.array([10.0, 3.0]), 7.0)
    assert d[1] < 0 and d[0] > 0


def test_following_the_track_swims_every_lane():
    spec = ExhaustiveSpec(depth_m=-6.0, spacing_m=5.0)
    start = np.array([-24.0, -24.0, -6.0])
    wp = lawnmower_waypoints(start, 1, 3, spec, LOW, HIGH, 2000.0)
    f, p, path = TrackFollower(start, wp), start.copy(), []
    for _ in range(250):
        p = p + 7.0 * f.direction(p, 7.0)
        path.append(p.copy())
    path = np.array(path)
    for lane in (-17.5, -2.5, 12.5):  # lanes 1, 4, 7 of 10
        on = np.abs(path[:, 1] - lane) < 0.5
        assert on.sum() >= 5  # several fixes on the lane
        assert np.ptp(path[on, 0]) >= 50.0 - 2 * 7.0  # the lane less the cut turns
    assert np.all(np.abs(path[:, :2]) <= 25.0 + 1.0)  # cut turns stay near the area


def test_single_lane_track_has_no_zero_length_legs_and_is_followed_to_its_end():
    # Regression: with one lane per vehicle the lane end used to repeat, the follower's
    # two-segment window stalled on the zero-length segment and the vehicle got stuck.
    import numpy as np

    from missionsim.search.exhaustive import ExhaustiveSpec, TrackFollower, lawnmower_waypoints

    spec = ExhaustiveSpec(spacing_m=25.0)
    start = np.array([-24.0, -10.0, -5.0])
    wps = lawnmower_waypoints(start, 0, 10, spec, (-25.0, -25.0), (25.0, 25.0), 400.0)
    pts = np.vstack([start, wps])
    assert (np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9).all()
    follower = TrackFollower(start, wps)
    pos = start.copy()
    rng = np.random.default_rng(0)
    for _ in range(80):  # 7 m legs with a little position noise
        d = follower.direction(pos + rng.uniform(-0.3, 0.3, 3), 7.0)
        pos = pos + 7.0 * d
    assert follower.progress_m > 0.9 * follower.length_m


def test_single_lane_is_swum_to_its_far_end_before_turning_back():
    # Regression: on a lane swum back on itself the return leg overlaps the outbound one;
    # the follower must keep flying the outbound leg until the lane end.
    import numpy as np

    from missionsim.search.exhaustive import ExhaustiveSpec, TrackFollower, lawnmower_waypoints

    spec = ExhaustiveSpec(spacing_m=25.0)
    start = np.array([-24.0, -10.0, -5.0])
    wps = lawnmower_waypoints(start, 0, 10, spec, (-25.0, -25.0), (25.0, 25.0), 400.0)
    follower = TrackFollower(start, wps)
    pos, xs = start.copy(), []
    for _ in range(20):
        pos = pos + 7.0 * follower.direction(pos, 7.0)
        xs.append(pos[0])
    turn = int(np.argmax(xs))
    assert xs[turn] > 25.0 - 7.0            # reached the east end (turn cut by < one leg)
    assert all(np.diff(xs[: turn + 1]) > 0)  # eastward all the way out
    assert min(xs[turn:]) < xs[turn] - 30.0  # and then back west


@pytest.mark.parametrize("team", [4, 10, 16])
def test_same_coverage_gives_every_vehicle_the_same_lanes_at_any_team_size(team):
    from missionsim.search.exhaustive import lane_spacing_m, lawnmower_lanes

    spec = ExhaustiveSpec(lanes_per_vehicle=2, lane_axis="x", spacing_m=2.5)
    spacing = lane_spacing_m(spec, team, LOW[1], HIGH[1])
    assert spacing == pytest.approx(50.0 / (2 * team))
    lanes = lane_offsets(LOW[1], HIGH[1], spacing)
    assert len(lanes) == 2 * team
    assert [len(vehicle_lanes(i, team, len(lanes))) for i in range(team)] == [2] * team
    # one pass of a vehicle's own lanes: two 50 m lanes and one shift of N spacings
    # (the width over 2), the same length whatever the team size
    start = np.array([-25.0, lanes[0], -5.0])
    first = list(zip(range(2), lawnmower_lanes(start, 0, team, spec, LOW, HIGH), strict=False))
    pts = np.vstack([start[None, :]] + [p for _, p in first])
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert length == pytest.approx(100.0 + 25.0)


def test_lanes_per_vehicle_none_keeps_the_spacing():
    from missionsim.search.exhaustive import lane_spacing_m

    assert lane_spacing_m(ExhaustiveSpec(spacing_m=2.5), 40, -25.0, 25.0) == 2.5
