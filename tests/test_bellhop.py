"""The optional ray model (BELLHOP through pelagic) behind the propagation interface."""

import numpy as np
import pytest

from missionsim.comms import bellhop
from missionsim.comms.acoustics_spec import AcousticsSpec
from missionsim.comms.propagation import ImageModel, make_propagation

GRID = dict(water_depth_m=500.0, ray_depth_step_m=100.0, ray_range_step_m=250.0,
            ray_max_range_m=2000.0)


def test_bellhop_without_pelagic_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(bellhop, "available", lambda: False)
    with pytest.raises(ValueError, match="needs pelagic"):
        AcousticsSpec(propagation="bellhop")
    with pytest.raises(ImportError, match="missionsim\\[ray\\]"):
        bellhop.BellhopModel(AcousticsSpec(), 1500.0)


def test_a_sound_speed_profile_must_start_at_the_surface_and_increase_in_depth():
    with pytest.raises(ValueError, match="first at depth 0"):
        AcousticsSpec(sound_speed_profile=[(10.0, 1500.0), (100.0, 1490.0)])
    with pytest.raises(ValueError, match="1,400-1,600"):
        AcousticsSpec(sound_speed_profile=[(0.0, 1500.0), (100.0, 1700.0)])


def test_coherent_merge_of_neighbouring_beams():
    # two beams of one eigenray in phase add their amplitudes (+6 dB); in antiphase cancel
    t, g = bellhop._merge(np.array([1.0, 1.0004, 2.0]), np.array([-60.0, -60.0, -70.0]),
                          np.array([0.0, 0.0, 0.0]))
    assert len(t) == 2 and t[0] == pytest.approx(1.0002)
    assert g[0] == pytest.approx(-60.0 + 20 * np.log10(2.0)) and g[1] == pytest.approx(-70.0)
    _, g = bellhop._merge(np.array([1.0, 1.0004]), np.array([-60.0, -60.0]),
                          np.array([0.0, np.pi]))
    assert g[0] < -150.0


pelagic = pytest.importorskip("pelagic")


@pytest.fixture(scope="module")
def iso():
    return make_propagation(AcousticsSpec(propagation="bellhop", **GRID), 1500.0)


def test_isovelocity_bellhop_agrees_with_the_image_model_at_the_table_nodes(iso):
    image = ImageModel(AcousticsSpec(propagation="image", **GRID), 1500.0)
    src = np.array([0.0, 0.0, -iso.depths[2]])
    rcv = np.array([[iso.ranges[2], 0.0, -iso.depths[1]],
                    [0.0, iso.ranges[5], -iso.depths[3]],
                    [iso.ranges[7], 0.0, -iso.depths[4]]])
    d_ray, g_ray = iso.arrivals(src, rcv)
    d_img, g_img = image.arrivals(src, rcv)
    for i in range(len(rcv)):
        # the direct path: the same delay and level (spreading + Thorp absorption)
        ray, img = np.argmax(g_ray[i]), np.argmax(g_img[i])
        assert d_ray[i, ray] == pytest.approx(d_img[i, img], abs=1e-3)   # s
        assert g_ray[i, ray] == pytest.approx(g_img[i, img], abs=0.5)    # dB
        # every strong ray arrival is an image path (coinciding images merge in BELLHOP)
        for k in np.argsort(-g_ray[i])[:3]:
            assert np.min(np.abs(d_img[i] - d_ray[i, k])) < 1e-3


def test_off_node_links_get_the_direct_path_correction(iso):
    src = np.array([0.0, 0.0, -250.0])
    rcv = np.array([[1130.0, 0.0, -260.0]])
    d, g = iso.arrivals(src, rcv)
    first = np.argmin(np.where(np.isfinite(g[0]), d[0], np.inf))
    r = np.hypot(1130.0, 10.0)
    assert d[0, first] == pytest.approx(r / 1500.0, abs=2e-3)
    assert np.isfinite(g).any(axis=1).all() and np.all(g[np.isfinite(g)] < 0)


def test_a_sound_speed_profile_changes_the_travel_time():
    slow = dict(GRID, sound_speed_profile=[(0.0, 1500.0), (500.0, 1450.0)])
    model = make_propagation(AcousticsSpec(propagation="bellhop", **slow), 1500.0)
    src = np.array([0.0, 0.0, -model.depths[4]])
    rcv = np.array([[model.ranges[6], 0.0, -model.depths[4]]])
    d, g = model.arrivals(src, rcv)
    first = d[0][np.isfinite(g[0])].min()
    # deep in a slower column (1,460 m/s at the source's depth) the first arrival takes
    # longer than at 1,500 m/s, and no longer than at the local speed
    assert model.ranges[6] / 1500.0 + 0.01 < first < model.ranges[6] / 1458.0


def test_a_mission_runs_over_the_ray_model_as_over_the_image_model():
    import missionsim.api as ms

    base = ms.load("protocols/latency_base.yaml")
    summaries = {}
    for prop in ("image", "bellhop"):
        s = ms.variant(base, {
            "mission.comms.channel.reception": "sinr",
            "mission.comms.channel.acoustics.propagation": prop,
            "mission.comms.channel.acoustics.water_depth_m": 8.0,
            "mission.comms.channel.acoustics.ray_depth_step_m": 2.0,
            "mission.comms.channel.acoustics.ray_range_step_m": 2.0,
            "mission.comms.channel.acoustics.ray_max_range_m": 80.0, "stop.max_time_s": 200})
        summaries[prop] = ms.run(s, run=0).summary
    assert summaries["bellhop"]["receptions"] > 0
    # in the 8 m isovelocity pool every broadcast is heard under either model
    assert summaries["bellhop"]["receptions"] == summaries["image"]["receptions"]


def test_a_sound_speed_method_gives_the_ray_model_its_depth_profile():
    """``sound_speed_mps: mackenzie`` without a profile: the ray model bends in Mackenzie's
    depth profile (every ray_depth_step_m), the same table as that profile given by hand;
    an isovelocity model gets the profile's depth mean."""
    from missionsim.comms import ChannelSpec
    from missionsim.comms.physics.sound_speed import column_mean_mps, column_profile
    from missionsim.comms.reception import LinkBudget

    ac = AcousticsSpec(propagation="bellhop", temperature_c=4.0, **GRID)
    by_method = ChannelSpec(reception="sinr", modem_rate=5, sound_speed_mps="mackenzie",
                            acoustics=ac)
    rows = column_profile("mackenzie", 4.0, 35.0, GRID["water_depth_m"],
                          GRID["ray_depth_step_m"])
    assert [z for z, _ in rows] == [0.0, 100.0, 200.0, 300.0, 400.0, 500.0]
    by_hand = ChannelSpec(reception="sinr", modem_rate=5,
                          sound_speed_mps=by_method.c_mps,
                          acoustics=ac.model_copy(update={"sound_speed_profile": rows}))
    src = np.array([0.0, 0.0, -250.0])
    rcv = np.array([[1000.0, 0.0, -150.0], [1750.0, 0.0, -450.0]])
    a = LinkBudget(by_method, by_method.mode).propagation.arrivals(src, rcv)
    b = LinkBudget(by_hand, by_hand.mode).propagation.arrivals(src, rcv)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert by_method.c_mps == pytest.approx(column_mean_mps("mackenzie", 4.0, 35.0, 500.0))
    # and it differs from the isovelocity table at the same mean speed
    iso = ChannelSpec(reception="sinr", modem_rate=5, sound_speed_mps=by_method.c_mps,
                      acoustics=ac)
    c = LinkBudget(iso, iso.mode).propagation.arrivals(src, rcv)
    assert not np.array_equal(a[0], c[0])
