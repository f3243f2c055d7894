"""Counter-based random streams: every draw of a run as a pure function of a key and an index.

A run's seed gives, through :class:`numpy.random.SeedSequence`, one 64-bit **key** per
purpose and loop (:func:`loop_keys`). Draw i of the stream with key k is

    x(k, i) = mix(k XOR (i + 1)·γ),    γ = 0x9E3779B97F4A7C15,

where ``mix`` is SplitMix64's finalizer (Steele, Lea & Flood 2014), a bijection of 64-bit
words in which every input bit flips every output bit with probability near 1/2. From it:

- :func:`uniform`: (x >> 11) · 2^-53, a float64 in [0, 1) on the grid of 2^-53, so every
  probability compared with it is honoured to 2^-53;
- :func:`below`: an exactly uniform integer in [0, n) by Lemire's multiply-and-reject
  (a rejected x is mixed again, so the result still depends on (k, i) only);
- :func:`bit`: the top bit of x, a fair coin; :func:`coin`: 64 fair coins from one x.

Because a draw depends on (k, i) alone, a block of cells draws its own numbers on any
thread, a draw whose outcome is certain (probability 0 or 1) is skipped without moving
any other, and every backend sees the same numbers: the stream layout (docs/ensemble.md,
"Randomness") names, for each event, its key and its index.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

__all__ = ["GAMMA", "mix", "draw", "uniform", "below", "bit", "coin", "subkey", "loop_keys",
           "PURPOSES"]

#: The Weyl increment: 2^64 divided by the golden ratio, odd.
GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_LOW = np.uint64(0xFFFF_FFFF)

#: The keys of one loop, in the order :func:`loop_keys` gives them (docs/ensemble.md).
PURPOSES = ("decay", "flip", "loss", "detect", "shuffle", "match", "listen", "meet",
            "first", "second", "fields", "success", "rand")


@jit(inline=True)
def mix(z):  # pragma: no cover
    """SplitMix64's finalizer."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@jit(inline=True)
def draw(key, i):  # pragma: no cover
    """Draw ``i`` (an integer >= 0) of the stream ``key``: a uint64."""
    return mix(key ^ ((np.uint64(i) + np.uint64(1)) * GAMMA))


@jit(inline=True)
def uniform(key, i):  # pragma: no cover
    """Draw ``i`` of ``key`` as a float64 in [0, 1), a multiple of 2^-53."""
    return np.float64(draw(key, i) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit(inline=True)
def bit(key, i):  # pragma: no cover
    """Draw ``i`` of ``key`` as a fair coin (its top bit)."""
    return (draw(key, i) >> np.uint64(63)) == np.uint64(1)


@jit(inline=True)
def coin(key, i):  # pragma: no cover
    """Coin ``i`` of ``key``: bit i mod 64 of draw ⌊i/64⌋ (64 fair coins a draw)."""
    return (draw(key, i >> 6) >> np.uint64(i & 63)) & np.uint64(1) == np.uint64(1)


@jit(inline=True)
def _mul(x, n):  # pragma: no cover
    """The 128-bit product x·n as (high, low) 64-bit words, from 32-bit halves."""
    x0, x1 = x & _LOW, x >> np.uint64(32)
    n0, n1 = n & _LOW, n >> np.uint64(32)
    p00, p01, p10, p11 = x0 * n0, x0 * n1, x1 * n0, x1 * n1
    middle = (p00 >> np.uint64(32)) + (p01 & _LOW) + (p10 & _LOW)
    high = p11 + (p01 >> np.uint64(32)) + (p10 >> np.uint64(32)) + (middle >> np.uint64(32))
    return high, x * n


@jit(inline=True)
def _mul32(x, n):  # pragma: no cover
    """:func:`_mul` for n < 2^32, with two 32-by-32-bit multiplies: x·n = x1·n·2^32 +
    x0·n, where x1·n + (x0·n >> 32) cannot overflow, and the low word is their sum
    modulo 2^64 (a 64-bit multiply costs three of theirs in a vector)."""
    m = n & _LOW          # n itself; so masked, LLVM multiplies 32 by 32 bits
    p0, p1 = (x & _LOW) * m, (x >> np.uint64(32)) * m
    return ((p0 >> np.uint64(32)) + p1) >> np.uint64(32), p0 + (p1 << np.uint64(32))


@jit(inline=True)
def below(key, i, n):  # pragma: no cover
    """Draw ``i`` of ``key`` as an integer uniform over [0, n) exactly, n >= 1 (Lemire
    2019: the high word of x·n, rejecting the (2^64 mod n) low words that bias it)."""
    m = np.uint64(n)
    x = draw(key, i)
    high, low = _mul32(x, m) if m <= _LOW else _mul(x, m)
    if low < m:
        threshold = (np.uint64(0) - m) % m
        while low < threshold:
            x = mix(x ^ GAMMA)
            high, low = _mul(x, m)
    return np.int64(high)


@jit(inline=True)
def subkey(key, j):  # pragma: no cover
    """The key of part ``j`` of a purpose (an encounter round's, say): draw j of ``key``."""
    return draw(key, j)


def loop_keys(sequence: np.random.SeedSequence) -> dict[str, np.uint64]:
    """The keys of one loop (or of the initial states), by :data:`PURPOSES`, from its
    :class:`~numpy.random.SeedSequence`.

    >>> keys = loop_keys(np.random.SeedSequence(0))
    >>> sorted(keys) == sorted(PURPOSES), bool(keys["decay"] != keys["flip"])
    (True, True)
    """
    # (The array's elements are np.uint64 already; converting each again would cost.)
    return dict(zip(PURPOSES, sequence.generate_state(len(PURPOSES), np.uint64)))
