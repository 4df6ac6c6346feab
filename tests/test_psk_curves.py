"""benchmarks/psk_curves.py against docs/comms.md's table of where each PSK rate loses
half its frames (SINR over the 5 kHz band, one padded frame) under each decoding."""

import importlib.util
from pathlib import Path

import pytest

from missionsim.comms.modem.modes import micro_modem_table

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("psk_curves", ROOT / "benchmarks/psk_curves.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)

#: docs/comms.md, "The PSK error curves": rate -> (hard, soft, conv_k7), dB
DOCUMENTED = {1: (-1.2, -7.1, -7.3), 2: (-3.4, -3.4, -7.3), 3: (1.9, 1.9, -2.6),
              4: (1.6, -2.3, -2.6), 5: (7.3, 5.2, 3.5)}


def test_half_loss_points_are_the_documented_ones(tmp_path):
    for how, col in zip(bench.DECODINGS, range(3), strict=True):
        table = micro_modem_table(how)
        for rate, values in DOCUMENTED.items():
            assert bench.half_loss_db(table[rate]) == pytest.approx(values[col], abs=0.05)
    assert bench.main(["--out", str(tmp_path / "curves.png")]) == 0
    assert (tmp_path / "curves.png").stat().st_size > 10_000
    # every derived curve needs 2 dB more than the K=7 stand-in did
    assert all(h > k + 2.0 for h, _, k in DOCUMENTED.values())
    # the loss falls with SINR, and the hard decoder never beats the soft one
    for rate in DOCUMENTED:
        hard = bench.frame_loss(micro_modem_table("hard")[rate], [-5.0, 0.0, 5.0, 10.0])
        soft = bench.frame_loss(micro_modem_table("soft")[rate], [-5.0, 0.0, 5.0, 10.0])
        assert all(hard[i] >= hard[i + 1] for i in range(3))
        assert all(h >= s - 1e-12 for h, s in zip(hard, soft, strict=True))
