"""The Micro-Modem's PSK block codes and their word-error curves over coherent PSK.

WHOI's ``pyacomms`` (``acomms/messageparams.py``, ``Rates``) names the code of each PSK
rate: rate 1 ``BCH 128:8``, rate 4 ``BCH 64:10``, rate 5 ``Hamming 14:9`` (rates 2, 3 and 6
spread instead; see :mod:`missionsim.comms.modem.ber`). Read as the codes of those lengths:

- ``BCH 128:8``: the extended (127, 8) primitive BCH code, which is the first-order
  Reed-Muller code RM(1, 7): d = 64, t = 31; 254 words of weight 64 and the all-ones word
  (MacWilliams & Sloane, *The Theory of Error-Correcting Codes*, 1977, ch. 13). No (128, 8)
  code does better: the Plotkin bound gives d <= 128 x 2^7 / (2^8 - 1) < 65.
- ``BCH 64:10``: the extended (63, 10) primitive BCH code: designed distance 27, t = 13
  (Lin & Costello, *Error Control Coding*, 2nd ed. 2004, Appendix C's table of primitive
  BCH codes); extended, d = 28.
- ``Hamming 14:9``: the extended (16, 11) Hamming code shortened by two: d = 4, t = 1 (it
  corrects one error and detects two). No (14, 9) code corrects two: the Hamming bound
  would need 2^5 >= 1 + 14 + C(14, 2) = 106.

The weight distributions below were enumerated from the codes' generators;
``tests/test_block_codes.py`` builds the codes again from their definitions and checks them.

**Word error.** A code bit carries ``Ec/N0 = (k / n) Eb/N0`` (Eb per information bit), so
over coherent PSK a hard decision on it is wrong with ``p = Q(sqrt(2 (k / n) Eb/N0))``.

- *Hard decisions, bounded-distance decoding* (what an algebraic, Berlekamp-Massey decoder
  does): every word with at most t errors is corrected, every other one lost,
  ``P_w = sum_{j > t} C(n, j) p^j (1 - p)^(n - j)`` (Proakis & Salehi, *Digital
  Communications*, 5th ed. 2008, sec. 7.5), computed as the regularised incomplete beta
  function ``I_p(t + 1, n - t)``.
- *Soft-decision maximum likelihood*: the union bound
  ``P_w <= sum_w A_w Q(sqrt(2 (k / n) w Eb/N0))`` over the weight distribution (Proakis &
  Salehi 2008, sec. 7.4), or the hard decoder's loss where that is lower (the
  maximum-likelihood decoder loses no more words than any other decoder of the same
  signal). Tight where the loss is small.

The two bracket what a receiver with ideal equalisation attains in white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import betainc, erfc


@dataclass(frozen=True)
class BlockCode:
    """A binary (n, k) code and the weight distribution of its nonzero words,
    ``((weight, count), ...)``."""

    name: str
    n: int
    k: int
    weights: tuple[tuple[int, int], ...]

    @property
    def d(self) -> int:
        """Minimum distance: the least weight of a nonzero word."""
        return min(w for w, _ in self.weights)

    @property
    def t(self) -> int:
        """Errors a bounded-distance decoder corrects, ``floor((d - 1) / 2)``."""
        return (self.d - 1) // 2

    @property
    def rate(self) -> float:
        return self.k / self.n


#: name -> code (the module docstring gives each reading and its source)
BLOCK_CODES: dict[str, BlockCode] = {
    "bch_128_8": BlockCode("BCH 128:8", 128, 8, ((64, 254), (128, 1))),
    "bch_64_10": BlockCode("BCH 64:10", 64, 10, ((28, 448), (32, 126), (36, 448), (64, 1))),
    "hamming_14_9": BlockCode("Hamming 14:9", 14, 9,
                              ((4, 77), (6, 168), (8, 203), (10, 56), (12, 7))),
}
DECODINGS = ("hard", "soft")


def _q(x):
    return 0.5 * erfc(np.asarray(x, dtype=float) / math.sqrt(2.0))


def code_bit_error(code: BlockCode, ebn0):
    """Hard-decision error of one code bit, ``Q(sqrt(2 (k / n) Eb/N0))``."""
    return _q(np.sqrt(2.0 * code.rate * np.maximum(np.asarray(ebn0, dtype=float), 0.0)))


def word_error_hard(code: BlockCode, ebn0):
    """Word-error probability under hard decisions and bounded-distance decoding."""
    return betainc(code.t + 1, code.n - code.t, code_bit_error(code, ebn0))


def word_error_soft(code: BlockCode, ebn0):
    """Bound on the word-error probability of soft-decision maximum-likelihood decoding."""
    g = np.maximum(np.asarray(ebn0, dtype=float), 0.0)
    w = np.array([w for w, _ in code.weights], dtype=float)
    a = np.array([a for _, a in code.weights], dtype=float)
    union = (a * _q(np.sqrt(2.0 * code.rate * w * g[..., None]))).sum(axis=-1)
    return np.minimum(union, word_error_hard(code, g))


def per_bit_equivalent(word_error, k: int):
    """``1 - (1 - P_w)^(1 / k)``: the per-information-bit loss whose survival over a word's
    k bits is the word's (so a frame's PER, a product over its bits, counts words)."""
    pw = np.minimum(np.asarray(word_error, dtype=float), 1.0)
    with np.errstate(divide="ignore"):
        return -np.expm1(np.log1p(-pw) / k)


def word_error_scalar(code: BlockCode, hard: bool, ebn0: float) -> float:
    """:func:`word_error_hard` / :func:`word_error_soft` for one float, in plain ``math``
    (the channel's per-reception path; the same values to rounding)."""
    g = max(float(ebn0), 0.0)
    p = 0.5 * math.erfc(math.sqrt(2.0 * code.rate * g) / math.sqrt(2.0))
    pw = float(betainc(code.t + 1, code.n - code.t, p))
    if hard:
        return pw
    union = sum(a * 0.5 * math.erfc(math.sqrt(code.rate * w * g)) for w, a in code.weights)
    return min(union, pw)


def per_bit_equivalent_scalar(word_error: float, k: int) -> float:
    """:func:`per_bit_equivalent` for one float."""
    return 1.0 if word_error >= 1.0 else -math.expm1(math.log1p(-word_error) / k)
