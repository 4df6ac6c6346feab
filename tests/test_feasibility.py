"""An infeasible TDMA plan is rejected at load, the message giving the numbers."""

import pytest
import yaml
from pydantic import ValidationError

from missionsim.comms import ChannelSpec, CommsSpec, TdmaSpec
from missionsim.comms.feasibility import cycle_slot_problem, required_slot_s


def test_default_comms_is_the_thesis_round_robin_over_micro_modem_rate0():
    comms = CommsSpec()
    assert comms.protocol.kind == "round_robin"
    assert comms.channel.bitrate_bps == 80 and comms.channel.frame_bytes == 32
    assert comms.channel.max_packet_bytes == 32


def test_infeasible_tdma_is_rejected_with_the_numbers():
    with pytest.raises(ValidationError) as err:
        CommsSpec(protocol=TdmaSpec(slot_s=4.0, guard_s=0.2))
    msg = str(err.value)
    assert ("tdma slot 4.00 s cannot hold airtime 3.70 s + max propagation 1.33 s + "
            "guard 0.20 s = 5.23 s") in msg


def test_infeasible_tdma_is_rejected_when_loaded_from_yaml():
    text = """
channel: {bitrate_bps: 40, max_range_m: 3000}
protocol: {kind: tdma, slot_s: 8.0, guard_s: 0.5}
"""
    with pytest.raises(ValidationError, match=r"airtime 6\.90 s \+ max propagation 2\.00 s "
                                              r"\+ guard 0\.50 s = 9\.40 s"):
        CommsSpec.model_validate(yaml.safe_load(text))


def test_slot_sized_exactly_passes_and_a_hair_less_fails():
    channel = ChannelSpec()
    need = required_slot_s(channel, 0.5)
    assert need == pytest.approx(3.7 + 2000 / 1500 + 0.5)
    CommsSpec(channel=channel, protocol=TdmaSpec(slot_s=need, guard_s=0.5))
    with pytest.raises(ValidationError, match="cannot hold"):
        CommsSpec(channel=channel, protocol=TdmaSpec(slot_s=need - 1e-6, guard_s=0.5))


def test_check_sizes_the_largest_packet():
    # a 2-byte header pushes 4 readings into two rate-0 frames: 2 x (3.2 + 0.5) s
    channel = ChannelSpec(header_bytes=2)
    with pytest.raises(ValidationError, match="airtime 7.40 s"):
        CommsSpec(channel=channel, protocol=TdmaSpec(slot_s=9.0))
    CommsSpec(channel=channel, protocol=TdmaSpec(slot_s=9.3))


def test_round_robin_cycle_check_is_available_but_not_enforced():
    comms = CommsSpec(channel=ChannelSpec(header_bytes=2))     # 7.4 s + 1.33 s > 7 s
    assert cycle_slot_problem(comms, 7.0).startswith("round_robin cycle 7.00 s cannot hold")
    assert cycle_slot_problem(CommsSpec(), 7.0) is None


def test_unknown_keys_and_kinds_are_rejected():
    with pytest.raises(ValidationError):
        CommsSpec.model_validate({"protocol": {"kind": "tdma", "slot": 10}})
    with pytest.raises(ValidationError):
        CommsSpec.model_validate({"protocol": {"kind": "carrier_pigeon"}})
    with pytest.raises(ValidationError):
        ChannelSpec(bitrate_bps=0)
