"""The readings' evidence that a step goes downhill (``missionsim.mission.downhill``) and
the leash it releases (``mission.recovery.leash_alpha``)."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import t as student_t

from missionsim import scenario as scenarios
from missionsim.log import Recorder
from missionsim.mission import simulate_mission
from missionsim.mission.downhill import (
    curvature_f,
    curved,
    downhill,
    slope_t,
    slope_without_curvature,
)

ROOT = Path(__file__).resolve().parents[1]


def test_slope_t_on_a_line_worked_by_hand():
    """x = -1, 0, 1 with v = 1, 0, 2: the line 1 + 0.5 x, residuals 0.5, -1, 0.5, RSS 1.5
    on 1 degree of freedom, var(g) = 1.5 / 2, t = 0.5 / sqrt(0.75) = 1 / sqrt 3."""
    t, dof = slope_t([[-1.0], [0.0], [1.0]], [1.0, 0.0, 2.0], [1.0])
    assert dof == 1 and t == pytest.approx(1.0 / math.sqrt(3.0), rel=1e-12)
    t_down, _ = slope_t([[-1.0], [0.0], [1.0]], [1.0, 0.0, 2.0], [-3.0])  # normalised
    assert t_down == pytest.approx(-1.0 / math.sqrt(3.0), rel=1e-12)


CROSS = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.0, 0.0]]


def cross_values(d):
    """The plane 5 - 2x + y at the four arms of the cross, 5 + d at its centre."""
    return [3.0, 7.0, 6.0, 4.0, 5.0 + d]


def test_slope_t_on_a_cross_worked_by_hand():
    """Every arm's residual is -d/5, the centre's 4d/5: RSS = 0.8 d^2 on 2 degrees of
    freedom, s^2 = 0.4 d^2, var(g_x) = s^2 / 2 = 0.2 d^2; along x the slope is -2,
    t = -2 / (sqrt(0.2) d); along (1, 1)/sqrt 2 it is -1/sqrt 2, t = -(1/sqrt 2) / (sqrt(0.2) d)."""
    d = 1.0
    t, dof = slope_t(CROSS, cross_values(d), [1.0, 0.0])
    assert dof == 2 and t == pytest.approx(-2.0 / (math.sqrt(0.2) * d), rel=1e-12)
    t_diag, _ = slope_t(CROSS, cross_values(d), [1.0, 1.0])
    assert t_diag == pytest.approx(-(1.0 / math.sqrt(2.0)) / math.sqrt(0.2), rel=1e-12)
    # -4.47 against the one-sided critical values on 2 dof: 2.920 (5 %), 6.965 (1 %)
    assert downhill(CROSS, cross_values(d), [1.0, 0.0], 0.05)
    assert not downhill(CROSS, cross_values(d), [1.0, 0.0], 0.01)
    assert student_t.ppf(0.99, 2) == pytest.approx(6.965, abs=1e-3)
    assert not downhill(CROSS, cross_values(d), [-1.0, 0.0], 0.05)  # uphill


def test_equal_weights_and_a_moved_origin_change_nothing():
    t0, _ = slope_t(CROSS, cross_values(1.0), [1.0, 0.0])
    far = np.asarray(CROSS) + [-1500.0, 2500.0]
    t1, _ = slope_t(far, cross_values(1.0), [1.0, 0.0], weights=np.full(5, 3.0))
    assert t1 == pytest.approx(t0, rel=1e-9)


def test_the_test_is_undefined_without_spare_readings_or_noise():
    assert math.isnan(slope_t([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [1.0, 2.0, 3.0],
                              [1.0, 0.0])[0])  # n = D + 1: no degree of freedom
    assert not downhill([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [1.0, 2.0, 3.0], [1.0, 0.0], 0.05)
    t, _ = slope_t(CROSS, cross_values(0.0), [1.0, 0.0])  # on the plane (to rounding)
    assert t < -1e12 and downhill(CROSS, cross_values(0.0), [1.0, 0.0], 1e-6)
    assert not downhill(CROSS, cross_values(0.0), [1.0, 0.0], 0.0)  # alpha 0: never


def test_noise_alone_is_rarely_downhill():
    """Under the null (a flat field and 3 % multiplicative noise) the test finds a slope
    along a fixed direction in about alpha of the cases."""
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(2000):
        p = rng.uniform(-10.0, 10.0, (20, 3))
        v = 100.0 * (1.0 + 0.03 * rng.standard_normal(20))
        hits += downhill(p, v, [1.0, 0.0, 0.0], 0.05, weights=1.0 / v)
    assert 0.03 < hits / 2000 < 0.07


IDEAL = {"mission.comms.channel.reception": "sinr", "mission.comms.protocol": {"kind": "ideal"}}


def test_the_full_quadratic_keeps_the_leash():
    """The 4-AUV drop zone (full quadratic) on the ideal channel, run 34, where the
    vehicles swing between the best reading and a repaired step: its repaired step is
    turned by flipped curvature estimates, so the leash holds whatever the level (the
    events are those of the leash as first defined, leash_alpha 0)."""
    out = []
    for alpha in (0.0, 0.01, 0.4):
        sc = scenarios.load(ROOT / "scenarios/drop/pool_drop_zone_4.yaml",
                            {"mission.log_samples": False, "stop.max_time_s": 700.0,
                             "mission.recovery.leash_alpha": alpha, **IDEAL})
        rec = Recorder(34)
        simulate_mission(sc, 34, rec)
        out.append(rec.frame())
    import pandas as pd

    pd.testing.assert_frame_equal(out[0], out[1], check_exact=True)
    pd.testing.assert_frame_equal(out[0], out[2], check_exact=True)


@pytest.mark.parametrize("stale_s", [None, 280.0])
def test_the_probes_readings_unfreeze_the_drop_zone(stale_s):
    """The 4-AUV drop zone on the ideal channel, run 34: the vehicles swing between the
    best reading and one repaired step (a probe) beyond it, and under the best-k rule none
    of the probe's readings can enter (the fit froze; given up by the stale-fit rule after
    280 s, converged at 539 s). Entering as re-measurements (probe_remeasure) they change
    the fit, and the team converges in the ideal channel's usual time (its median over
    runs 0-99: 182 s) without a re-acquisition, with or without the stale-fit rule."""
    sc = scenarios.load(ROOT / "scenarios/drop/pool_drop_zone_4.yaml",
                        {"mission.log_samples": False, "stop.max_time_s": 900.0,
                         "mission.recovery.stale_s": stale_s, **IDEAL})
    s = simulate_mission(sc, 34, Recorder(34))
    assert s["converged"] and s["t_converged_s"] <= 300.0 and s["reacquisitions"] == 0
    old = scenarios.load(ROOT / "scenarios/drop/pool_drop_zone_4.yaml",
                         {"mission.log_samples": False, "stop.max_time_s": 900.0,
                          "mission.recovery.probe_remeasure": False, **IDEAL})
    before = simulate_mission(old, 34, Recorder(34))
    assert before["reacquisitions"] >= 1 and before["t_converged_s"] > 500.0


NEAR = {"mission.log_samples": False, "mission.log_buffers": False,
        "mission.comms.channel.reception": "sinr",
        "mission.comms.channel.loss": {"kind": "constant", "probability": 0.2}}


@pytest.mark.slow
@pytest.mark.parametrize("run", [0, 1])
def test_the_near_ocean_drop_approaches_as_fast_as_the_thesis_rules(run):
    """The near ocean drop (SINR, 20 % loss): on the approach half the isotropic fits have
    a negative curvature estimate while their slope is far above the noise; the leash as
    first defined pulled those vehicles towards a best reading 30-300 m off course (runs
    0, 1: 2,560 and 2,400 s, against 2,050 and 1,890 s under the thesis's rules). Released
    on the readings' evidence the team is within 10 % of the thesis's rules' time."""
    path = ROOT / "scenarios/drop/ocean_drop_near.yaml"
    times = {}
    for name, extra in (("released", {"mission.recovery.leash_alpha": 0.01}),
                        ("leashed", {}),
                        ("thesis", {"mission.recovery": {}, "mission.step_bounds": "clip"})):
        s = simulate_mission(scenarios.load(path, {**NEAR, **extra}), run, Recorder(run))
        assert s["converged"]
        times[name] = s["t_converged_s"]
    assert times["leashed"] > 1.15 * times["thesis"]  # the slowdown this is about
    assert times["released"] <= 1.10 * times["thesis"]


def test_curvature_f_worked_by_hand():
    """1-D, the isotropic quadratic a + g x + c x^2 / 2 against the plane. x = -1, 0, 1, 2
    with v = x^2 = 1, 0, 1, 4: the plane is v = 1.5 + 1 (x - 0.5), residuals 0.5, -1,
    -1, 1.5 (RSS 4.5), and the quadratic fits exactly: F is unbounded (resolved)."""
    pts = [[-1.0], [0.0], [1.0], [2.0]]
    f, q, dof = curvature_f(pts, [1.0, 0.0, 1.0, 4.0], "isotropic")
    assert (q, dof) == (1, 1) and f > 1e12  # RSS_quad is rounding
    assert curved(pts, [1.0, 0.0, 1.0, 4.0], 0.01, "isotropic")
    # a plane with a kink at the centre: x = -2..2, v = x + e at x = 0 only; the quadratic
    # term x^2/2 (centred, x_bar = 0) takes part of it
    pts5 = [[-2.0], [-1.0], [0.0], [1.0], [2.0]]
    e = 1.0
    v = [-2.0, -1.0, e, 1.0, 2.0]
    # plane: a = e/5, g = 1; residuals -e/5 x4 and 4e/5: RSS_plane = 0.8 e^2.
    # quadratic (1, x, x^2/2): z = x^2/2 - 1 (centred) = 1, -0.5, -1, -0.5, 1 (z.z = 3.5);
    # the plane's residual is r = (-0.2, -0.2, 0.8, -0.2, -0.2) e, z.r = -e, so
    # RSS_quad = 0.8 e^2 - e^2 / 3.5 and F = (e^2 / 3.5) / (RSS_quad / 2) = 10 / 9
    rss_q = 0.8 - 1.0 / 3.5
    f, q, dof = curvature_f(pts5, v, "isotropic")
    assert (q, dof) == (1, 2) and f == pytest.approx((1.0 / 3.5) / (rss_q / 2.0), rel=1e-9)
    assert f == pytest.approx(10.0 / 9.0, rel=1e-9)
    assert not curved(pts5, v, 0.01, "isotropic")  # F 1.11 against F(1, 2) 98.5 at 1 %
    assert slope_without_curvature(pts5, v, [-1.0], 0.05, "isotropic")
    assert not slope_without_curvature(pts5, v, [1.0], 0.05, "isotropic")
    assert not slope_without_curvature(pts5, v, [-1.0], 0.0, "isotropic")
