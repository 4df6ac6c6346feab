"""The fit on the span of the readings (missionsim.search.subspace) against hand-worked
cases: lanes in a plane, one lane, well-posed data (unchanged), and the switch rule."""

import numpy as np

from missionsim.search.cooperative import OK, SUBSPACE, newton_step
from missionsim.search.spec import SearchSpec
from missionsim.search.subspace import principal_frame, subspace_steps, subspace_well_posed

SOURCE = np.array([0.0, 0.0, -6.0])


def lanes(*lanes_yz, n=10):
    """Readings 1/G = r^2 of a light at SOURCE along x-lanes at the given (y, z)."""
    x = np.linspace(-2.0, 2.0, n)
    pts = np.concatenate([np.c_[x, np.full(n, y), np.full(n, z)] for y, z in lanes_yz])
    return pts, ((pts - SOURCE) ** 2).sum(axis=1)


def test_two_lanes_at_two_depths_lie_in_a_plane_and_the_step_finds_the_projection():
    # lanes y = -1.25 at z = -6.75 and y = +1.25 at z = -6.5: the plane
    # z = -6.625 + 0.1 y holds all readings, so the full isotropic fit is singular
    pts, vals = lanes((-1.25, -6.75), (1.25, -6.5))
    spec = SearchSpec(model="isotropic", max_step_m=100.0)
    center = np.array([3.0, 2.0, -3.0])
    assert newton_step(pts[None], vals[None], center[None], spec).status[0] != OK
    res = subspace_steps(pts[None], vals[None], center[None], spec)
    assert res.status[0] == SUBSPACE and res.rank[0] == 2
    normal = np.array([0.0, -0.1, 1.0]) / np.sqrt(1.01)
    np.testing.assert_allclose(res.unobserved[0], normal, atol=1e-9)
    target = center + res.step[0]
    # the step is parallel to the plane ...
    assert abs(res.step[0] @ normal) < 1e-9
    # ... and ends where the source projects onto the vehicle's parallel plane
    off = SOURCE - target
    np.testing.assert_allclose(off - (off @ normal) * normal, 0.0, atol=1e-8)


def test_one_lane_gives_a_step_along_the_lane_to_its_closest_point():
    pts, vals = lanes((1.0, -5.0))
    spec = SearchSpec(model="isotropic", max_step_m=100.0)
    res = subspace_steps(pts[None], vals[None], np.array([[3.0, 2.0, -3.0]]), spec)
    assert res.status[0] == SUBSPACE and res.rank[0] == 1
    np.testing.assert_allclose(res.step[0], [-3.0, 0.0, 0.0], atol=1e-9)
    assert abs(res.unobserved[0, 0]) < 1e-9  # a direction across the lane


def test_the_general_quadratic_needs_three_levels_across_a_direction():
    # two lanes: across them only two levels, so the curvature across is unobservable
    # and the general quadratic drops to the lane direction
    pts, vals = lanes((-1.25, -6.75), (1.25, -6.5))
    res = subspace_steps(pts[None], vals[None], np.array([[3.0, 2.0, -3.0]]),
                         SearchSpec(model="full", max_step_m=100.0))
    assert res.status[0] == SUBSPACE and res.rank[0] == 1
    np.testing.assert_allclose(res.step[0], [-3.0, 0.0, 0.0], atol=1e-8)


def test_well_posed_members_keep_the_thesis_step_bit_for_bit():
    rng = np.random.default_rng(4)
    good = rng.uniform(-3, 3, (20, 3)) + SOURCE
    flat, flat_vals = lanes((-1.25, -6.75), (1.25, -6.5))
    pts = np.stack([good, flat])
    vals = np.stack([((good - SOURCE) ** 2).sum(1), flat_vals])
    centers = np.array([[2.0, 1.0, -4.0], [3.0, 2.0, -3.0]])
    spec = SearchSpec(model="isotropic")
    res = subspace_steps(pts, vals, centers, spec)
    ref = newton_step(pts, vals, centers, spec)
    assert res.status.tolist() == [OK, SUBSPACE] and res.rank.tolist() == [3, 2]
    assert np.array_equal(res.step[0], ref.step[0]) and res.cond[0] == ref.cond[0]
    assert not res.unobserved[0].any()
    assert np.linalg.norm(res.step[1]) <= spec.max_step_m + 1e-12  # capped as usual


def test_no_span_is_well_posed_with_too_few_readings():
    pts, vals = lanes((1.0, -5.0), n=2)
    res = subspace_steps(pts[None], vals[None], np.array([[3.0, 2.0, -3.0]]),
                         SearchSpec(model="isotropic", fallback="hold"))
    assert res.status[0] != SUBSPACE and res.rank[0] == 3 and not res.step.any()


def test_switch_rule_takes_a_plane_but_not_a_line_in_3d():
    spec = SearchSpec(model="isotropic")
    plane, _ = lanes((-1.25, -6.75), (1.25, -6.5))
    line, _ = lanes((1.0, -5.0), n=20)
    pts, mask = np.stack([plane, line]), np.ones((2, 20), bool)
    assert subspace_well_posed(pts, mask, spec, min_rank=2).tolist() == [True, False]
    assert subspace_well_posed(pts, mask, spec, min_rank=1).tolist() == [True, True]


def test_principal_frame_is_orthonormal_with_a_fixed_sign():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(3, 12, 3)) * [5.0, 2.0, 0.5]
    origin, axes = principal_frame(pts, np.ones((3, 12), bool))
    np.testing.assert_allclose(origin, pts.mean(axis=1))
    np.testing.assert_allclose(np.einsum("bdi,bdj->bij", axes, axes), np.eye(3)[None].repeat(3, 0),
                               atol=1e-12)
    big = np.take_along_axis(axes, np.abs(axes).argmax(axis=1)[:, None, :], axis=1)
    assert (big > 0).all()
