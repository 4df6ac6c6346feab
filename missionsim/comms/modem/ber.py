"""Bit-error probability against Eb/N0 (linear), per modulation and code.

- ``ncfsk``: binary orthogonal FSK, non-coherent detection, ``Pb = exp(-Eb/N0 / 2) / 2``
  (Proakis & Salehi, *Digital Communications*, 5th ed. 2008, Eq. 4.5-45 with M = 2).
- ``psk``: coherent BPSK, or Gray-coded QPSK (the same per-bit curve),
  ``Pb = Q(sqrt(2 Eb/N0))`` (Proakis & Salehi 2008, Eq. 4.3-13).
- ``conv_k7``: coherent PSK under the industry-standard rate-1/2, constraint-length-7
  convolutional code (generators 133, 171 octal; d_free = 10) with soft-decision Viterbi
  decoding; union bound ``Pb <= sum_d B_d Q(sqrt(2 R d Eb/N0))`` over the first five terms
  of its bit-weight spectrum B_10..B_18 = 36, 211, 1404, 11633, 77433 (Odenwalder 1970, as
  tabulated in Proakis & Salehi 2008, section 8.6 and Table 8.3-1), capped at 1/2.
  Asymptotic coding gain ``10 log10(R d_free) = 7.0 dB``.

- ``<code>_hard``, ``<code>_soft`` for the Micro-Modem's PSK block codes
  (``bch_128_8``, ``bch_64_10``, ``hamming_14_9``, :mod:`missionsim.comms.modem.block_codes`):
  coherent PSK under hard-decision bounded-distance, or soft-decision maximum-likelihood,
  decoding. They return the **per-information-bit equivalent** of the word error,
  ``1 - (1 - P_w)^(1 / k)``, so that the PER below (a product over the frame's bits) is
  exactly the probability that some word of the frame fails; it can exceed 1/2 where words
  almost surely fail.

Spreading (the Micro-Modem's rates 2 and 3: direct sequence 1/15 and 1/7) adds processing
gain but no coding gain: correlating a bit's chips coherently gives uncoded PSK at the
bit's Eb/N0 (Proakis & Salehi 2008, sec. 12.2), and the gain is already in
``Eb/N0 = SINR B / Rb`` (B the band, Rb the user bit rate), so those rates use ``psk``.

``coding_gain_db`` (any curve) shifts the curve left: ``Pb(Eb/N0 * 10^(G/10))``, the usual
way to stand a code whose weight spectrum is not published.

Packet error: ``PER = 1 - prod_i (1 - Pb_i)^(n_i)`` over segments of ``n_i`` bits at
constant SINR (errors independent, every bit needed: one CRC over the frame).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erfc

from missionsim.comms.modem.block_codes import (
    BLOCK_CODES,
    DECODINGS,
    per_bit_equivalent,
    per_bit_equivalent_scalar,
    word_error_hard,
    word_error_scalar,
    word_error_soft,
)

_K7_DISTANCES = np.array([10.0, 12.0, 14.0, 16.0, 18.0])
_K7_BIT_WEIGHTS = np.array([36.0, 211.0, 1404.0, 11633.0, 77433.0])
_K7_RATE = 0.5

BER_CURVES = ("ncfsk", "psk", "conv_k7",
              *(f"{code}_{how}" for code in BLOCK_CODES for how in DECODINGS))


def q_function(x):
    """Gaussian tail probability Q(x) = erfc(x / sqrt 2) / 2."""
    return 0.5 * erfc(np.asarray(x, dtype=float) / np.sqrt(2.0))


def ber_ncfsk(ebn0):
    """Non-coherent binary FSK bit-error probability at ``ebn0`` (linear)."""
    return 0.5 * np.exp(-0.5 * np.maximum(np.asarray(ebn0, dtype=float), 0.0))


def ber_psk(ebn0):
    """Coherent BPSK/QPSK bit-error probability at ``ebn0`` (linear)."""
    return q_function(np.sqrt(2.0 * np.maximum(np.asarray(ebn0, dtype=float), 0.0)))


def ber_conv_k7(ebn0):
    """Rate-1/2 K=7 convolutional code, soft Viterbi, union bound (capped at 0.5)."""
    g = np.maximum(np.asarray(ebn0, dtype=float), 0.0)[..., None]
    terms = _K7_BIT_WEIGHTS * q_function(np.sqrt(2.0 * _K7_RATE * _K7_DISTANCES * g))
    return np.minimum(terms.sum(axis=-1), 0.5)


def _block_curve(code, hard: bool):
    word = word_error_hard if hard else word_error_soft

    def curve(ebn0):
        return per_bit_equivalent(word(code, ebn0), code.k)

    return curve


#: block-code curve name -> (code, hard?)
_BLOCK = {f"{name}_{how}": (code, how == "hard")
          for name, code in BLOCK_CODES.items() for how in DECODINGS}
_CURVES = {"ncfsk": ber_ncfsk, "psk": ber_psk, "conv_k7": ber_conv_k7,
           **{name: _block_curve(*spec) for name, spec in _BLOCK.items()}}


def bit_error_rate(curve: str, ebn0, coding_gain_db: float = 0.0):
    """Bit-error probability of ``curve`` at ``ebn0`` (linear), shifted by the gain."""
    try:
        fn = _CURVES[curve]
    except KeyError:
        raise ValueError(f"unknown bit-error curve {curve!r}; known: {BER_CURVES}") from None
    return fn(np.asarray(ebn0, dtype=float) * 10.0 ** (coding_gain_db / 10.0))


def ebn0_from_snr(snr, bandwidth_hz: float, bitrate_bps: float):
    """Eb/N0 = SNR * B / Rb (linear), SNR measured over the band ``bandwidth_hz``."""
    return np.asarray(snr, dtype=float) * bandwidth_hz / bitrate_bps


def packet_error_rate(bit_error, n_bits) -> float:
    """``1 - prod (1 - Pb_i)^(n_i)``: bits independent, all needed."""
    pb = np.clip(np.asarray(bit_error, dtype=float), 0.0, 1.0)
    n = np.asarray(n_bits, dtype=float)
    log_ok = np.sum(n * np.log1p(-np.minimum(pb, 1.0 - 1e-300)))
    return float(-np.expm1(log_ok))


def _q(x: float) -> float:
    return 0.5 * math.erfc(x / _SQRT2)


_SQRT2 = math.sqrt(2.0)
_K7_PAIRS = tuple(zip((2.0 * _K7_RATE * _K7_DISTANCES).tolist(), _K7_BIT_WEIGHTS.tolist(),
                      strict=True))


def bit_error_rate_scalar(curve: str, ebn0: float, coding_gain_db: float = 0.0) -> float:
    """:func:`bit_error_rate` for one float, in plain ``math`` (the channel's per-reception
    path; the same values to rounding)."""
    g = max(float(ebn0), 0.0) * 10.0 ** (coding_gain_db / 10.0)
    if curve == "ncfsk":
        return 0.5 * math.exp(-0.5 * g)
    if curve == "psk":
        return _q(math.sqrt(2.0 * g))
    if curve == "conv_k7":
        return min(sum(b * _q(math.sqrt(c * g)) for c, b in _K7_PAIRS), 0.5)
    if curve in _BLOCK:
        code, hard = _BLOCK[curve]
        return per_bit_equivalent_scalar(word_error_scalar(code, hard, g), code.k)
    raise ValueError(f"unknown bit-error curve {curve!r}; known: {BER_CURVES}")
