"""The encounters' draws: who is alive, the matching of them, which pairs meet and who
listens, and the sequential scheduler's pairs (docs/ensemble.md, "Randomness").

- :func:`alive_ids`: the alive cells' ids, ascending;
- :func:`match`: a uniformly random perfect matching of ids, in place;
- :func:`meetings`: of a matching's pairs, those that meet, and whose first listens;
- :func:`random_pairs`: the sequential scheduler's uniformly random pairs;
- :func:`pair_levels`: a sequence of pairs cut into batches of disjoint pairs;
- :func:`round_keys`: an encounter round's keys, draw r of each purpose's key.

The matching's steps depend on each other only through the order of the ids, their draws
not at all: so every step's position is drawn first, blocks of steps on the run's
threads, and the swaps follow in order on one.
"""

from __future__ import annotations

import numba
import numpy as np

from .._execution import shares
from .._jit import PREFETCH_PAST, jit, prefetch_write, shared
from ._stream import GAMMA, _mul32, below, coin, draw, mix, subkey, uniform

__all__ = ["alive_ids", "match", "meetings", "random_pairs", "pair_levels", "round_keys"]

#: Steps or pairs per block of the parallel loops here.
_BLOCK = 2048
#: Steps ahead whose ids the swaps prefetch, where the ids pass a core's cache (a swap
#: waits on a random line of memory, unless it was asked for some steps before).
_AHEAD = 32


def alive_ids(alive: np.ndarray) -> np.ndarray:
    """The indices of the alive cells (``alive`` (M,) bool), ascending, as int32 (int64
    past 2^31 cells).

    >>> alive_ids(np.array([True, False, True])).tolist()
    [0, 2]
    """
    return np.flatnonzero(alive).astype(np.int32 if len(alive) < 1 << 31 else np.int64)


def match(ids: np.ndarray, leftout: np.uint64, key: np.uint64) -> None:
    """Reorder ``ids`` (n,) in place so that (ids[2p], ids[2p + 1]) are a uniformly random
    perfect matching of them: with an odd count the cell at draw 0 of ``leftout`` (below
    n) is swapped to the end, left out; then for i = m − 1, m − 3, …, 1 the cell at i is
    paired with position j, draw i of ``key`` below i, which is swapped to i − 1.

    >>> ids = np.arange(6, dtype=np.int32)
    >>> match(ids, np.uint64(1), np.uint64(2))
    >>> sorted(ids.tolist())
    [0, 1, 2, 3, 4, 5]
    """
    n = len(ids)
    if n % 2 == 1:
        _leave_out(ids, leftout)
        n -= 1
    if n < 2:
        return
    positions = np.empty(n // 2, dtype=ids.dtype)
    _positions(positions, key, n - 1, shares(len(positions), _BLOCK))
    _swaps(ids, positions, n - 1)


@jit()
def _leave_out(ids, key):  # pragma: no cover
    j = below(key, 0, len(ids))
    ids[j], ids[len(ids) - 1] = ids[len(ids) - 1], ids[j]


@shared
def _positions(out, key, top, parts):  # pragma: no cover
    """Step t, from i = ``top`` down: i = top − 2t pairs with draw i of ``key`` below i."""
    blocks = (len(out) + _BLOCK - 1) // _BLOCK
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            lo = blk * _BLOCK
            _positions_block(out[lo:lo + _BLOCK], key, top - 2 * lo)


@jit()
def _positions_block(out, key, top):  # pragma: no cover
    # Lemire's multiply for every step in a loop that vectorizes, then :func:`below` again
    # (with its rejection) for the rare steps whose low word says it might reject.
    if top >= 1 << 32:                       # past _mul32's range
        for t in range(len(out)):
            out[t] = below(key, top - 2 * t, top - 2 * t)
        return
    again = False
    z, step = (np.uint64(top) + np.uint64(1)) * GAMMA, np.uint64(2) * GAMMA
    for t in range(len(out)):
        i = np.uint64(top - 2 * t)
        high, low = _mul32(mix(key ^ z), i)     # draw i of key, its (i + 1)·γ as a sum
        out[t] = high
        again |= low < i
        z -= step
    if again:
        for t in range(len(out)):
            i = top - 2 * t
            out[t] = below(key, i, i)


@jit()
def _swaps(ids, positions, top):  # pragma: no cover
    ahead = _AHEAD if ids.nbytes > PREFETCH_PAST else 0
    for t in range(len(positions)):
        if ahead and t + ahead < len(positions):
            prefetch_write(ids, positions[t + ahead])
        i, j = top - 2 * t, positions[t]
        ids[j], ids[i - 1] = ids[i - 1], ids[j]


def meetings(ids: np.ndarray, q: float, listen_key: np.uint64,
             meet_key: np.uint64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs (ids[2p], ids[2p + 1]) of a matching that meet, as (a, b, listen_a): pair
    p meets with probability q (draw p of ``meet_key`` below q; every pair when q >= 1,
    and then ``a`` and ``b`` are views of ``ids``), and its first listens on coin p of
    ``listen_key``.

    >>> a, b, listen = meetings(np.arange(5), 1.0, np.uint64(3), np.uint64(4))
    >>> a.tolist(), b.tolist(), len(listen)
    ([0, 2], [1, 3], 2)
    """
    half = len(ids) // 2
    if q >= 1.0:
        listen = np.empty(half, dtype=np.bool_)
        _coins(listen, listen_key, shares(half, _BLOCK))
        return ids[0:2 * half:2], ids[1:2 * half:2], listen
    return _meetings(ids, half, q, listen_key, meet_key)


@shared
def _coins(out, key, parts):  # pragma: no cover
    """``out[p]`` = coin p of ``key``: each draw once, for its 64 coins."""
    blocks = (len(out) + _BLOCK - 1) // _BLOCK
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            _coins_block(out[blk * _BLOCK:(blk + 1) * _BLOCK], key, blk * (_BLOCK // 64))


@jit()
def _coins_block(out, key, first):  # pragma: no cover
    # Whole draws in a loop of a constant 64 (so that it vectorizes), then the tail's.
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
    """``pairs`` uniformly random pairs of distinct cells of ``ids`` (n,), the sequential
    scheduler's: pair i's first is ids[draw i of ``first_key`` below n], its second another
    cell uniformly (draw i of ``second_key`` below n − 1, shifted past the first); its
    first listens on coin i of ``listen_key``. Returns (a, b, listen_a), each (pairs,)."""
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


def pair_levels(a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """A sequence of pairs (a[i], b[i]) cut into batches of disjoint pairs, keeping each
    cell's order: a pair's level is one more than the latest level of any earlier pair
    sharing a cell, so applying the levels in turn gives every cell its encounters in
    their original order. Returns each level's pair indices.

    >>> [batch.tolist() for batch in pair_levels(np.array([0, 2, 1, 3]), np.array([1, 3, 2, 4]))]
    [[0, 1], [2, 3]]
    """
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    if len(a) == 0:
        return []
    level = _levels(a, b, int(max(a.max(), b.max())) + 1)
    order = np.argsort(level, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(level[order])) + 1)


@jit()
def _levels(a, b, cells):  # pragma: no cover
    last = np.zeros(cells, dtype=np.int64)
    out = np.empty(len(a), dtype=np.int64)
    for j in range(len(a)):
        level = max(last[a[j]], last[b[j]]) + 1
        out[j] = last[a[j]] = last[b[j]] = level
    return out


def round_keys(keys: dict[str, np.uint64], r: int) -> tuple[np.uint64, ...]:
    """Encounter round r's keys (left-out, matching, listen, meet): draw r of each
    purpose's key."""
    return tuple(_subkeys(np.array([keys["leftout"], keys["match"], keys["listen"],
                                    keys["meet"]], dtype=np.uint64), np.uint64(r)))


@jit()
def _subkeys(keys, r):  # pragma: no cover
    out = np.empty(len(keys), dtype=np.uint64)
    for k in range(len(keys)):
        out[k] = subkey(keys[k], r)
    return out
