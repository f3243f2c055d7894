"""The encounters' draws past the matching: which pairs meet, who listens, the sequential
scheduler's pairs, and each round's keys (docs/ensemble.md, "Randomness").

- :func:`round_keys`: an encounter round's keys, draw r of each purpose's key;
- :func:`meetings`: of a matching's pairs (:func:`~._draws.match`), those that meet, and
  whose first member listens;
- :func:`random_pairs`: the sequential scheduler's uniformly random pairs;
- :func:`levels`: a sequence of pairs cut into batches of disjoint pairs.

As in :mod:`._draws`, every draw is a function of its key and index only, so any number
of threads gives the same pairs.
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit
from ._stream import below, coin, draw, subkey, uniform

__all__ = ["meetings", "random_pairs", "levels", "round_keys"]

#: Pairs per block of :func:`meetings`' coins (64 a draw).
_BLOCK = 2048


def meetings(ids: np.ndarray, q: float, listen_key: np.uint64,
             meet_key: np.uint64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs (ids[2p], ids[2p + 1]) that meet, as (a, b, listen_a): pair p meets with
    probability q (draw p of ``meet_key`` below q; every pair when q >= 1, as views of
    ``ids``), and its first listens on coin p of ``listen_key``."""
    half = len(ids) // 2
    if q >= 1.0:
        listen = np.empty(half, dtype=np.bool_)
        _coins(listen, listen_key)
        return ids[0:2 * half:2], ids[1:2 * half:2], listen
    return _meetings(ids, half, q, listen_key, meet_key)


@jit(parallel=True)
def _coins(out, key):  # pragma: no cover
    """``out[p]`` = coin p of ``key``: each draw once, for its 64 coins."""
    for blk in numba.prange((len(out) + _BLOCK - 1) // _BLOCK):
        _coins_block(out[blk * _BLOCK:(blk + 1) * _BLOCK], key, blk * (_BLOCK // 64))


@jit()
def _coins_block(out, key, first):  # pragma: no cover
    # Whole draws in a loop of a constant 64 (so it vectorizes), then the tail's.
    for d in range(len(out) // 64):
        x = draw(key, first + d)
        for k in range(64):
            out[64 * d + k] = np.uint8((x >> np.uint64(k)) & np.uint64(1))
    d = len(out) // 64
    if 64 * d < len(out):
        x = draw(key, first + d)
        for k in range(len(out) - 64 * d):
            out[64 * d + k] = np.uint8((x >> np.uint64(k)) & np.uint64(1))


@jit()
def _meetings(ids, half, q, listen_key, meet_key):  # pragma: no cover
    n = 0
    for p in range(half):
        n += uniform(meet_key, p) < q
    pairs = np.empty((n, 2), dtype=ids.dtype)    # a and b as its columns, as when q >= 1
    listen = np.empty(n, dtype=np.bool_)
    m = 0
    for p in range(half):
        if uniform(meet_key, p) < q:
            pairs[m, 0], pairs[m, 1], listen[m] = ids[2 * p], ids[2 * p + 1], coin(listen_key, p)
            m += 1
    return pairs[:, 0], pairs[:, 1], listen


@jit(parallel=True)
def random_pairs(ids, pairs, first_key, second_key, listen_key):  # pragma: no cover
    """``pairs`` uniformly random pairs of distinct cells of ``ids`` (the sequential
    scheduler): pair i's first is ids[draw i of ``first_key`` below n], its second another
    cell uniformly (draw i of ``second_key`` below n − 1, shifted past the first); its first
    listens on coin i of ``listen_key``."""
    n = len(ids)
    a = np.empty(pairs, dtype=ids.dtype)
    b = np.empty(pairs, dtype=ids.dtype)
    listen = np.empty(pairs, dtype=np.bool_)
    for i in numba.prange(pairs):
        first = below(first_key, i, n)
        second = below(second_key, i, n - 1)
        if second >= first:
            second += 1
        a[i], b[i], listen[i] = ids[first], ids[second], coin(listen_key, i)
    return a, b, listen


@jit()
def levels(a, b, cells):  # pragma: no cover
    """Each pair's level: one more than the latest level of an earlier pair sharing a cell."""
    last = np.zeros(cells, dtype=np.int64)
    out = np.empty(len(a), dtype=np.int64)
    for j in range(len(a)):
        level = max(last[a[j]], last[b[j]]) + 1
        out[j] = last[a[j]] = last[b[j]] = level
    return out


def round_keys(keys: dict[str, np.uint64], r: int) -> tuple[np.uint64, ...]:
    """Round r's keys (left-out, matching, listen, meet): draw r of each purpose's key."""
    # One compiled call for the four (each its own was 7 µs a round, on a small ensemble
    # a tenth of its loop's draws); its array's elements are np.uint64.
    return tuple(_subkeys(np.array([keys["leftout"], keys["match"], keys["listen"],
                                    keys["meet"]], dtype=np.uint64), np.uint64(r)))


@jit()
def _subkeys(keys, r):  # pragma: no cover
    out = np.empty(len(keys), dtype=np.uint64)
    for k in range(len(keys)):
        out[k] = subkey(keys[k], r)
    return out
