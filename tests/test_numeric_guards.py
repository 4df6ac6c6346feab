"""The fit and the trust-region step on a member with no readings: no overflow or 0 / 0
(the RuntimeWarnings the ocean dose runs printed), and nothing changed for the others."""

import warnings

import numpy as np

from missionsim.search.cooperative import newton_step, row_weights
from missionsim.search.spec import SearchSpec

OCEAN_FIT = SearchSpec(method="trust_region", model="isotropic", weighting="relative",
                       max_step_m=14.0)


def test_relative_weights_of_an_empty_member_do_not_overflow():
    values = np.array([[4.0, 9.0, 16.0], [0.0, 0.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w = row_weights(values, OCEAN_FIT)
    assert np.all(np.isfinite(w))
    np.testing.assert_array_equal(w[0], 1.0 / values[0])  # the usual member: 1 / |value|
    tiny = np.array([[1e-13, 2.0]])  # a value below the floor gets the floor, as before
    np.testing.assert_array_equal(row_weights(tiny, OCEAN_FIT)[0], [1.0 / 2e-12, 0.5])


def test_an_empty_member_beside_a_full_one_is_warning_free_and_changes_nothing():
    """An update batch where one vehicle's Optdata is empty (its rows all expired under
    ``memory.ttl_s``, e.g. the ideal channel delayed 2,700 s with a 1,800 s time to live):
    the padded member is all zeros, its Hessian singular. It holds (no step); the other
    member's step is the one it gets alone."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(-30.0, 30.0, (1, 20, 3))
    src = np.array([40.0, -10.0, 5.0])
    vals = np.sum((pts - src) ** 2, axis=-1)
    centre = np.zeros((1, 3))
    alone = newton_step(pts, vals, centre, OCEAN_FIT)
    both_pts = np.concatenate([pts, np.zeros_like(pts)])
    both_vals = np.concatenate([vals, np.zeros_like(vals)])
    mask = np.array([[True] * 20, [False] * 20])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = newton_step(both_pts, both_vals, np.zeros((2, 3)), OCEAN_FIT, mask)
    np.testing.assert_array_equal(res.step[0], alone.step[0])
    np.testing.assert_array_equal(res.step[1], np.zeros(3))
    assert np.all(np.isfinite(res.step))
