"""Integration-time regions of eqs. 8.2-8.3."""

import numpy as np
import pytest

from missionsim.planning.timing import body_offset, integration_time


@pytest.mark.parametrize("xy,tf", [((1, 0), 1), ((0, 1), 1), ((0, -1), 1), ((0.7, 0.7), 1),
                                   ((-1, 0), 3), ((-0.2, 0.3), 2), ((-0.5, 0.3), 3),
                                   ((-0.1, 0.5), 1), ((0, 0), 1)])
def test_regions_in_the_body_frame(xy, tf):
    assert integration_time(np.zeros(5), [0, 0, xy[0], xy[1], 0]) == tf


def test_regions_turn_with_the_heading():
    rng = np.random.default_rng(0)
    for _ in range(50):
        alpha, pos = rng.uniform(-np.pi, np.pi), rng.normal(size=3)
        bx, by = rng.uniform(-1, 1, 2)
        c, s = np.cos(alpha), np.sin(alpha)
        target = [0, 0, pos[0] + c * bx - s * by, pos[1] + s * bx + c * by, pos[2]]
        start = [alpha, 0, *pos]
        np.testing.assert_allclose(body_offset(start, target), (bx, by), atol=1e-12)
        assert integration_time(start, target) == integration_time(np.zeros(5), [0, 0, bx, by, 0])


def test_boundaries_are_the_parabolas():
    y = 0.4
    assert integration_time(np.zeros(5), [0, 0, -(y**2) + 1e-9, y, 0]) == 1
    assert integration_time(np.zeros(5), [0, 0, -(y**2) - 1e-9, y, 0]) == 2
    assert integration_time(np.zeros(5), [0, 0, -3 * y**2 + 1e-9, y, 0]) == 2
    assert integration_time(np.zeros(5), [0, 0, -3 * y**2 - 1e-9, y, 0]) == 3


def test_non_finite_raises():
    with pytest.raises(ValueError):
        integration_time(np.zeros(5), [0, 0, np.nan, 0, 0])
