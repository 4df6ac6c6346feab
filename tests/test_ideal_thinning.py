"""The ideal channel's thinning ablation: fewer instant deliveries, never later ones."""

import math

import numpy as np
import pytest

from missionsim import api, bundled
from missionsim.comms import CommsSpec
from missionsim.comms.checker import check_protocol, run_team
from missionsim.comms.spec import IdealSpec
from missionsim.errors import ScenarioError


def _thinned(**protocol):
    return CommsSpec(protocol={"kind": "ideal", **protocol})


def _outcomes(run):
    """Per (sender, seq): the receivers that got the packet and those that lost it."""
    df = run.recorder.frame()
    got = df[df.event == "reception"].groupby(["sender", "seq"]).vehicle.apply(set)
    lost = df[(df.event == "loss")].groupby(["sender", "seq"]).vehicle.apply(set)
    return df, got, lost


def test_the_thinned_ideal_channel_passes_the_checker():
    for thinning in ("reception", "packet"):
        check_protocol("ideal", options=IdealSpec(keep_probability=0.3, thinning=thinning))


def test_reception_thinning_keeps_about_q_of_the_deliveries_each_instant():
    q, n = 0.25, 6
    run = run_team(_thinned(keep_probability=q), n_nodes=n, duration_s=3000.0,
                   area_m=5e4, data_period_s=2.0)
    df, got, lost = _outcomes(run)
    rec, loss = df[df.event == "reception"], df[df.event == "loss"]
    assert (loss.reason == "thinned").all() and run.stats["collisions"] == 0
    assert run.stats["losses"] == len(loss) and run.stats["receptions"] == len(rec)
    total = len(rec) + len(loss)
    assert total == (n - 1) * len(run.channel.sent)  # every other node, kept or dropped
    # binomial: 4 standard deviations of the kept fraction
    sd = math.sqrt(q * (1 - q) / total)
    assert abs(len(rec) / total - q) < 4 * sd
    assert (rec.delay_s == 0.0).all()  # what is kept is still instant
    starts = df[df.event == "broadcast_start"].set_index(["vehicle", "seq"]).t
    sent = starts.loc[list(zip(rec.sender.astype(int), rec.seq.astype(int), strict=True))]
    np.testing.assert_array_equal(rec.t.to_numpy(), sent.to_numpy())
    # independent draws per receiver: some packets reach only part of the team
    partial = [k for k in got.index if k in lost.index]
    assert len(partial) > 0.5 * len(run.channel.sent)


def test_packet_thinning_delivers_each_packet_to_everyone_or_to_no_one():
    q, n = 0.25, 5
    run = run_team(_thinned(keep_probability=q, thinning="packet"), n_nodes=n,
                   duration_s=3000.0, area_m=5e4, data_period_s=2.0)
    df, got, lost = _outcomes(run)
    assert not set(got.index) & set(lost.index)
    assert all(len(v) == n - 1 for v in got) and all(len(v) == n - 1 for v in lost)
    kept = len(got) / (len(got) + len(lost))
    sd = math.sqrt(q * (1 - q) / (len(got) + len(lost)))
    assert abs(kept - q) < 4 * sd


def test_thinning_starts_at_thin_from_s_and_the_run_is_the_references_until_then():
    t0 = 600.0
    ref = run_team(_thinned(), n_nodes=4, duration_s=1500.0, data_period_s=2.0)
    thin = run_team(_thinned(keep_probability=0.2, thin_from_s=t0), n_nodes=4,
                    duration_s=1500.0, data_period_s=2.0)
    a, b = ref.recorder.frame(), thin.recorder.frame()
    loss = b[b.event == "loss"]
    assert len(loss) > 0 and loss.t.min() >= t0
    early_a = a[a.t < t0].reset_index(drop=True)
    early_b = b[b.t < t0].reset_index(drop=True)[a.columns]
    assert len(early_a) > 100
    # the event column is categorical, and the thinned run's categories include "loss"
    early_a["event"], early_b["event"] = early_a.event.astype(str), early_b.event.astype(str)
    assert early_a.equals(early_b)


def test_keep_probability_one_is_the_reference_exactly():
    a = run_team(_thinned(), n_nodes=4, duration_s=600.0).recorder.frame()
    b = run_team(_thinned(keep_probability=1.0), n_nodes=4, duration_s=600.0).recorder.frame()
    assert a.equals(b)


@pytest.mark.parametrize(("section", "message"), [
    ("{kind: ideal, keep_probability: 0}", "keep_probability: .*greater than 0"),
    ("{kind: ideal, keep_probability: 1.5}", "keep_probability: .*less than or equal to 1"),
    ("{kind: ideal, thinning: packet}", "thinning: applies only with keep_probability < 1"),
    ("{kind: ideal, thin_from_s: 100}", "thin_from_s: applies only with keep_probability < 1"),
    ("{kind: ideal, keep_probability: 0.5, thinning: sometimes}", "thinning: .*reception"),
])
def test_bad_thinning_options_are_refused_at_load_with_file_and_line(tmp_path, section,
                                                                     message):
    text = bundled.path("protocols/pool_ideal").read_text()
    assert "protocol: {kind: ideal}" in text
    lines = text.replace("protocol: {kind: ideal}", f"protocol: {section}").splitlines()
    line = next(i for i, t in enumerate(lines, 1) if "protocol: {kind: ideal" in t)
    path = tmp_path / "thinned.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError, match=message) as err:
        api.load(path)
    assert f"thinned.yaml:{line}: mission.comms.protocol." in str(err.value)
