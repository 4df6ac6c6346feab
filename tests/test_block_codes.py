"""The Micro-Modem's PSK block codes, rebuilt here from their definitions, and their
word-error curves against a direct binomial sum and a Monte Carlo of the two decoders.

The codes are built independently of ``missionsim.comms.modem.block_codes``: the BCH codes
from their roots alpha^1 .. alpha^(delta - 1) in GF(2^m) (the BCH bound; Lin & Costello,
*Error Control Coding*, 2nd ed. 2004, ch. 6), each extended by an overall parity bit; the
Hamming 14:9 code as the extended (16, 11) Hamming code (parity checks: every nonzero
4-bit column) shortened by two. Every codeword is enumerated.
"""

import itertools
import math
from collections import Counter

import numpy as np
import pytest

from missionsim.comms.modem.block_codes import (
    BLOCK_CODES,
    per_bit_equivalent,
    word_error_hard,
    word_error_scalar,
    word_error_soft,
)


def _gf(m, primitive):
    """exp and log tables of GF(2^m) for a primitive polynomial (bit mask)."""
    n = 2 ** m - 1
    exp, log = [0] * (2 * n), [0] * (n + 1)
    x = 1
    for i in range(n):
        exp[i], log[x] = x, i
        x <<= 1
        if x >> m:
            x ^= primitive
    assert len(set(exp[:n])) == n, "the polynomial is not primitive"
    exp[n:] = exp[:n]
    return exp, log


def _bch_generator(m, primitive, delta):
    """Generator polynomial (GF(2) coefficients, low degree first) of the narrow-sense
    primitive BCH code of length 2^m - 1 and designed distance ``delta``."""
    n = 2 ** m - 1
    exp, log = _gf(m, primitive)
    roots = set()
    for i in range(1, delta):
        j = i
        while j not in roots:          # the cyclotomic coset of i
            roots.add(j)
            j = 2 * j % n
    g = [1]
    for r in sorted(roots):            # multiply by (x + alpha^r)
        nxt = [0] * (len(g) + 1)
        for d, c in enumerate(g):
            nxt[d + 1] ^= c
            if c:
                nxt[d] ^= exp[(log[c] + r) % n]
        g = nxt
    assert set(g) <= {0, 1}
    return np.array(g, dtype=np.uint8)


def _cyclic_words(n, g):
    k = n - (len(g) - 1)
    words = np.zeros((2 ** k, n), dtype=np.uint8)
    for idx, bits in enumerate(itertools.product((0, 1), repeat=k)):
        for i, b in enumerate(bits):
            if b:
                words[idx, i:i + len(g)] ^= g
    return words


def _extend(words):
    return np.concatenate([words, words.sum(axis=1, keepdims=True) % 2], axis=1)


def _spectrum(words):
    counts = Counter(words.sum(axis=1).tolist())
    counts.pop(0)
    return tuple(sorted(counts.items()))


def _hamming_14_9():
    h = np.array([[int(b) for b in format(c, "04b")] for c in range(1, 16)]).T
    words = np.array([c for c in itertools.product((0, 1), repeat=15)
                      if not (h @ np.array(c) % 2).any()], dtype=np.uint8)
    ext = _extend(words)
    return ext[(ext[:, 0] == 0) & (ext[:, 1] == 0)][:, 2:]


@pytest.fixture(scope="module")
def codewords():
    bch64 = _bch_generator(6, 0b1000011, 27)        # x^6 + x + 1
    bch128 = _bch_generator(7, 0b10000011, 63)      # x^7 + x + 1
    return {"bch_64_10": _extend(_cyclic_words(63, bch64)),
            "bch_128_8": _extend(_cyclic_words(127, bch128)),
            "hamming_14_9": _hamming_14_9()}


def test_codes_rebuilt_from_their_definitions(codewords):
    for name, words in codewords.items():
        code = BLOCK_CODES[name]
        assert words.shape == (2 ** code.k, code.n), name
        assert _spectrum(words) == code.weights, name
    # the BCH bound's designed distances hold exactly, and the decoders' t follow
    assert [(BLOCK_CODES[c].d, BLOCK_CODES[c].t) for c in ("bch_128_8", "bch_64_10",
                                                           "hamming_14_9")] == \
        [(64, 31), (28, 13), (4, 1)]
    # no (14, 9) code corrects two errors (Hamming bound), no (128, 8) code has d > 64
    # (Plotkin bound)
    assert 2 ** 5 < 1 + 14 + math.comb(14, 2)
    assert 128 * 2 ** 7 / (2 ** 8 - 1) < 65


def test_hard_word_error_is_the_binomial_tail():
    for code in BLOCK_CODES.values():
        for db in (-2.0, 2.0, 5.0, 8.0):
            g = 10 ** (db / 10)
            p = 0.5 * math.erfc(math.sqrt(code.rate * g))
            tail = sum(math.comb(code.n, j) * p ** j * (1 - p) ** (code.n - j)
                       for j in range(code.t + 1, code.n + 1))
            assert float(word_error_hard(code, g)) == pytest.approx(tail, rel=1e-9,
                                                                    abs=1e-300)
            assert word_error_scalar(code, True, g) == pytest.approx(tail, rel=1e-9,
                                                                     abs=1e-300)
            # the per-bit equivalent's k-th power of survival is the word's
            eq = float(per_bit_equivalent(tail, code.k))
            assert (1 - eq) ** code.k == pytest.approx(1 - tail, rel=1e-12)


def test_soft_bound_is_the_union_bound_capped_by_the_hard_decoder():
    code = BLOCK_CODES["bch_64_10"]
    g = 10 ** 0.4
    union = sum(a * 0.5 * math.erfc(math.sqrt(code.rate * w * g)) for w, a in code.weights)
    assert float(word_error_soft(code, g)) == pytest.approx(union, rel=1e-12)
    assert word_error_scalar(code, False, g) == pytest.approx(union, rel=1e-12)
    low = 10 ** -0.5               # where the union bound exceeds the hard decoder's loss
    assert float(word_error_soft(code, low)) == float(word_error_hard(code, low))


@pytest.mark.parametrize("name, db, words", [("hamming_14_9", 4.0, 20_000),
                                             ("bch_64_10", 3.0, 6_000)])
def test_monte_carlo_of_the_two_decoders(codewords, name, db, words):
    """BPSK words in white noise at Eb/N0 = ``db``: a bounded-distance decoder (correct
    iff at most t hard-decision errors) loses the tail's fraction, and a soft-decision
    maximum-likelihood decoder (largest correlation over every codeword) loses fewer,
    between the single-neighbour lower bound Q(sqrt(2 R d Eb/N0)) and the soft bound."""
    code = BLOCK_CODES[name]
    cw = codewords[name]
    rng = np.random.default_rng(11)
    g = 10 ** (db / 10)
    sigma = math.sqrt(1 / (2 * code.rate * g))      # unit-energy code bits: Ec/N0 = R Eb/N0
    sent = rng.integers(0, len(cw), words)
    x = 1.0 - 2.0 * cw[sent]
    y = x + sigma * rng.standard_normal(x.shape)
    hard_errors = ((y < 0) != (x < 0)).sum(axis=1)
    hard_lost = (hard_errors > code.t).mean()
    want = float(word_error_hard(code, g))
    assert abs(hard_lost - want) < 4 * math.sqrt(want * (1 - want) / words) + 1e-4
    ml = np.argmax(y @ (1.0 - 2.0 * cw.T).astype(float), axis=1)
    soft_lost = (ml != sent).mean()
    se = math.sqrt(max(soft_lost, 1e-4) / words)
    lower = 0.5 * math.erfc(math.sqrt(code.rate * code.d * g))
    assert lower - 4 * se < soft_lost < float(word_error_soft(code, g)) + 4 * se
    assert soft_lost < hard_lost


def test_rm_1_7_soft_bound_against_the_exact_biorthogonal_error():
    """BCH 128:8 is RM(1, 7), whose 256 words in BPSK are a biorthogonal signal set
    (128 dimensions, Es = 8 Eb), so maximum-likelihood decoding has the exact word error
    ``Q(a) + int_{-a}^{inf} phi(x) (1 - (1 - 2 Q(x + a))^(M/2 - 1)) dx``, ``a = sqrt(2
    Es/N0)``, M = 256 (Proakis & Salehi 2008, sec. 4.4, biorthogonal signals). The soft
    curve's union bound lies above it, and within 6 %, 2 % and 0.5 % of it at 6, 7 and
    8 dB; the hard decoder loses far more (at 8 dB: 4.8 % of words against 1.5e-10)."""
    from scipy import integrate, stats

    code = BLOCK_CODES["bch_128_8"]
    for db, tight in ((2.0, None), (4.0, None), (6.0, 0.07), (7.0, 0.02), (8.0, 0.005)):
        g = 10 ** (db / 10)
        a = math.sqrt(2 * code.k * g)

        def lost(x, a=a):
            return stats.norm.pdf(x) * -math.expm1(
                (2 ** code.k // 2 - 1) * math.log1p(-2 * stats.norm.sf(x + a)))

        exact = stats.norm.sf(a) + integrate.quad(lost, -a, np.inf, epsabs=0.0,
                                                  epsrel=1e-10, limit=400)[0]
        bound = float(word_error_soft(code, g))
        assert bound >= exact * (1 - 1e-9), db
        if tight is not None:
            assert bound == pytest.approx(exact, rel=tight), db
    assert float(word_error_hard(code, 10 ** 0.8)) == pytest.approx(0.0476, abs=5e-4)
