"""The Micro-Modem PSK rates' frame loss against SINR under the three decodings.

    python benchmarks/psk_curves.py [--out FILE.png]

For each PSK rate (one padded frame: 512 bits at rates 1-2, 2,048 at rates 3-5) it draws
the packet error against the SINR over the 5 kHz band, ``Eb/N0 = SINR B / Rb``, under
``psk_decoding`` ``hard`` (the default: each code under hard-decision bounded-distance
decoding, the spread rates as uncoded PSK), ``soft`` (maximum likelihood, union bound) and
``conv_k7`` (the earlier stand-in), and prints where each loses half its frames.
A calculation, well under a second.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.optimize import brentq

from missionsim.comms.modem.ber import bit_error_rate, ebn0_from_snr, packet_error_rate
from missionsim.comms.modem.modes import micro_modem_table

DECODINGS = ("hard", "soft", "conv_k7")
STYLES = {"hard": "-", "soft": "--", "conv_k7": ":"}


def frame_loss(mode, sinr_db):
    """PER of one padded frame of ``mode`` at each SINR (dB)."""
    ebn0 = ebn0_from_snr(10.0 ** (np.asarray(sinr_db, dtype=float) / 10.0),
                         mode.bandwidth_hz, mode.bitrate_bps)
    bits = 8 * mode.frame_bytes
    return np.array([packet_error_rate(p, bits)
                     for p in np.atleast_1d(bit_error_rate(mode.ber_curve, ebn0))])


def half_loss_db(mode) -> float:
    """The SINR (dB) at which one padded frame is lost half the time."""
    return brentq(lambda db: float(frame_loss(mode, db)[0]) - 0.5, -30.0, 30.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="draw the curves to this PNG")
    args = ap.parse_args(argv)
    tables = {how: micro_modem_table(how) for how in DECODINGS}
    rates = [r for r, m in tables["hard"].items() if m.modulation == "psk"]
    print("| rate | " + " | ".join(f"{how}: 50 % at (dB)" for how in DECODINGS) + " |")
    print("|---" * (len(DECODINGS) + 1) + "|")
    for r in rates:
        cells = [f"{half_loss_db(tables[how][r]):.2f} ({tables[how][r].ber_curve})"
                 for how in DECODINGS]
        print(f"| {r} | " + " | ".join(cells) + " |")
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from missionsim.io import atomic_path

        sinr = np.linspace(-12.0, 14.0, 261)
        fig, ax = plt.subplots(figsize=(8, 5))
        for r, colour in zip(rates, plt.cm.viridis(np.linspace(0, 0.9, len(rates))),
                             strict=True):
            for how in DECODINGS:
                m = tables[how][r]
                ax.semilogy(sinr, np.maximum(frame_loss(m, sinr), 1e-6), STYLES[how],
                            color=colour, label=f"rate {r} ({m.bitrate_bps:g} bps), {how}")
        ax.set_ylim(1e-4, 1.5)
        ax.set_xlabel("SINR over the 5 kHz band (dB)")
        ax.set_ylabel("one padded frame lost")
        ax.set_title("Micro-Modem PSK rates: each code hard (solid) and soft (dashed) "
                     "decoded, K=7 stand-in (dotted)", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, loc="center left", bbox_to_anchor=(1.01, 0.5))
        with atomic_path(args.out) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
