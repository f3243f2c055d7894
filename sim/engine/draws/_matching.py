"""The encounters' draws: who is alive, the matching of them, which pairs meet and who
listens, and the sequential scheduler's pairs (docs/ensemble.md, "Randomness").

- :func:`alive_ids`: the alive cells' ids, ascending;
- :func:`match`: a uniformly random matching of ids, as its order: pairs of neighbours;
- :func:`bucket_bits`, :func:`buckets_of`, :func:`shuffle_buckets`: its parts, which
  bucket each cell draws and each bucket's own shuffle (how a distributed run matches);
- :func:`meetings`: of a matching's pairs, those that meet, and whose first listens
  (:func:`pair_meets`, pair by pair: how a distributed run draws them);
- :func:`random_pairs`: the sequential scheduler's uniformly random pairs;
- :func:`pair_levels`: a sequence of pairs cut into batches of disjoint pairs;
- :func:`round_keys`: an encounter round's keys, draw r of each purpose's key.

The matching is drawn in two steps whose draws depend on the cells alone, never on how
they are split among threads or workers: each cell c draws one of 2^k buckets (the top k
bits of draw c of the round's ``match`` key), and each bucket's cells, ascending, are
shuffled by Fisher–Yates with a key of the bucket's own; the order is bucket 0's cells,
then bucket 1's, and so on. The procedure is symmetric in the cells (the buckets are
independent and uniform, each shuffle uniform whatever the cells it holds), so its order
is a uniformly random permutation, and the pairs of neighbours in a uniform permutation a
uniformly random matching (tests/test_sim_stream.py enumerates it exactly).
"""

from __future__ import annotations

import numba
import numpy as np

from .._execution import shares
from .._jit import jit, shared
from ._stream import GAMMA, _mul32, below, coin, draw, mix, subkey, uniform

__all__ = ["alive_ids", "match", "bucket_bits", "buckets_of", "shuffle_buckets", "meetings",
           "pair_meets", "random_pairs", "pair_levels", "round_keys"]

#: Steps or pairs per block of the parallel loops here.
_BLOCK = 2048


def alive_ids(alive: np.ndarray) -> np.ndarray:
    """The indices of the alive cells (``alive`` (M,) bool), ascending, as int32 (int64
    past 2^31 cells).

    >>> alive_ids(np.array([True, False, True])).tolist()
    [0, 2]
    """
    return np.flatnonzero(alive).astype(np.int32 if len(alive) < 1 << 31 else np.int64)


def bucket_bits(cells: int) -> int:
    """The matching's k, 2^k buckets, for a run of ``cells`` cells: about 1 024 cells a
    bucket, so that a bucket's shuffle stays in a core's cache (0 up to 2 047 cells).

    >>> bucket_bits(130), bucket_bits(10**6)
    (0, 9)
    """
    return max(0, int(cells).bit_length() - 11)


def match(ids: np.ndarray, key: np.uint64, shuffle_key: np.uint64, bits: int) -> np.ndarray:
    """The cells ``ids`` (n,), ascending, in the order of a uniformly random matching of
    them: (order[2p], order[2p + 1]) is pair p and, with an odd count, the last cell is
    left out. Cell c's bucket is the top ``bits`` bits of draw c of ``key``
    (:func:`buckets_of`); the buckets in turn, each shuffled (:func:`shuffle_buckets`).

    Returns (n,) of ``ids``' type.

    >>> order = match(np.arange(6, dtype=np.int32), np.uint64(2), np.uint64(3), 1)
    >>> sorted(order.tolist())
    [0, 1, 2, 3, 4, 5]
    """
    order, starts = buckets_of(ids, key, bits)
    shuffle_buckets(order, starts, shuffle_key, 0)
    return order


def buckets_of(ids: np.ndarray, key: np.uint64, bits: int) -> tuple[np.ndarray, np.ndarray]:
    """The cells ``ids`` (n,) by bucket, each bucket's ascending where ``ids`` is: cell c's
    bucket is draw c of ``key`` shifted right by 64 − ``bits`` (bucket 0 at 0 bits).

    Returns (order (n,) of ``ids``' type, starts (2^bits + 1,) int64), bucket b's cells
    ``order[starts[b]:starts[b + 1]]``.

    >>> order, starts = buckets_of(np.arange(4), np.uint64(1), 0)
    >>> order.tolist(), starts.tolist()
    ([0, 1, 2, 3], [0, 4])
    """
    ids = np.asarray(ids)
    starts = np.zeros((1 << bits) + 1, dtype=np.int64)
    order = np.empty_like(ids)
    if bits == 0:
        order[:] = ids
        starts[1] = len(ids)
    elif len(ids):
        parts = shares(len(ids), _BLOCK)
        counts = np.zeros((parts, (1 << bits) + 1), dtype=np.int64)
        bucket = np.empty(len(ids), dtype=np.uint16 if bits <= 16 else np.uint32)
        _buckets(order, starts, counts, bucket, ids, key, np.uint64(bits), parts)
    return order, starts


@jit(parallel=True)
def _buckets(order, starts, counts, bucket, ids, key, bits, parts):  # pragma: no cover
    # Each share of the cells draws its buckets and counts them; the shares' places in
    # each bucket follow from the counts, in share order (so a bucket's cells stay
    # ascending); then each share writes its cells to them.
    n, shift = len(ids), np.uint64(64) - bits
    for f in numba.prange(parts):
        lo, hi = f * n // parts, (f + 1) * n // parts
        _draw_buckets(bucket[lo:hi], ids[lo:hi], key, shift)
        _count_buckets(bucket[lo:hi], counts[f])
    place = 0
    for b in range(counts.shape[1] - 1):
        for f in range(parts):
            here = counts[f, b + 1]
            counts[f, b] = place
            place += here
        starts[b + 1] = place
    for f in numba.prange(parts):
        for i in range(f * n // parts, (f + 1) * n // parts):
            at = np.int64(bucket[i])
            order[counts[f, at]] = ids[i]
            counts[f, at] += 1


@jit()
def _draw_buckets(out, ids, key, shift):  # pragma: no cover
    # Its own loop, not inlined into the parallel one: so it vectorizes.
    for i in range(len(out)):
        out[i] = draw(key, ids[i]) >> shift


@jit()
def _count_buckets(bucket, counts):  # pragma: no cover
    for i in range(len(bucket)):
        counts[np.int64(bucket[i]) + 1] += 1


def shuffle_buckets(order: np.ndarray, starts: np.ndarray, key: np.uint64,
                    first: int) -> None:
    """Shuffle each bucket of ``order`` (n,) in place, bucket b (``order[starts[b]:starts[b
    + 1]]``, ``starts`` (buckets + 1,) int64) as the run's bucket ``first`` + b: by
    Fisher–Yates with that bucket's key k = draw (first + b) of ``key``, for i = m − 1
    down to 1 of its m cells, position i swapped with draw i of k below i + 1. The buckets
    on the run's threads.

    >>> order = np.arange(5)
    >>> shuffle_buckets(order, np.array([0, 5]), np.uint64(7), 0)
    >>> sorted(order.tolist())
    [0, 1, 2, 3, 4]
    """
    buckets = len(starts) - 1
    largest = int(np.diff(starts).max(initial=0))
    _shuffle(order, starts, key, np.int64(first), largest,
             shares(len(order), _BLOCK) if buckets > 1 else 1)


@shared
def _shuffle(order, starts, key, first, largest, parts):  # pragma: no cover
    buckets = len(starts) - 1
    for f in numba.prange(parts):
        positions = np.empty(largest, dtype=np.int64)
        for b in range(f * buckets // parts, (f + 1) * buckets // parts):
            _shuffle_one(order[starts[b]:starts[b + 1]], subkey(key, first + b), positions)


@jit()
def _shuffle_one(cells, key, positions):  # pragma: no cover
    # Every step's position drawn first, in a loop that vectorizes (Lemire's multiply; the
    # steps whose low word says they might reject drawn again through :func:`below`), then
    # the swaps in order.
    m = len(cells)
    if m < 2:
        return
    if _positions(positions[:m], key):
        for i in range(1, m):
            positions[i] = below(key, i, i + 1)
    for i in range(m - 1, 0, -1):
        j = positions[i]
        cells[i], cells[j] = cells[j], cells[i]


@jit()
def _positions(out, key):  # pragma: no cover
    """``out[i]`` = draw i of ``key`` below i + 1 for i >= 1, by the multiply alone;
    whether any step might have rejected (or i + 1 passes 32 bits)."""
    again = len(out) >= 1 << 32
    z = np.uint64(2) * GAMMA                      # (i + 1)·γ at i = 1, kept as a sum
    for i in range(1, len(out)):
        n = np.uint64(i + 1)
        high, low = _mul32(mix(key ^ z), n)
        out[i] = high
        again |= low < n
        z += GAMMA
    return again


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
def pair_meets(q, meet_key, p):  # pragma: no cover
    """Whether pair ``p`` of a round's matching meets: every pair when ``q`` >= 1, else
    draw p of ``meet_key`` below q (its first listens on coin p of the listen key)."""
    return q >= 1.0 or uniform(meet_key, p) < q


@jit()
def _meetings(ids, half, q, listen_key, meet_key):  # pragma: no cover
    n = 0
    for p in range(half):
        n += pair_meets(q, meet_key, p)
    pairs = np.empty((n, 2), dtype=ids.dtype)    # a and b as its columns, as when q >= 1
    listen = np.empty(n, dtype=np.bool_)
    m = 0
    for p in range(half):
        if pair_meets(q, meet_key, p):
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
    """Encounter round r's keys (match, shuffle, listen, meet): draw r of each purpose's
    key."""
    return tuple(_subkeys(np.array([keys["match"], keys["shuffle"], keys["listen"],
                                    keys["meet"]], dtype=np.uint64), np.uint64(r)))


@jit()
def _subkeys(keys, r):  # pragma: no cover
    out = np.empty(len(keys), dtype=np.uint64)
    for k in range(len(keys)):
        out[k] = subkey(keys[k], r)
    return out
