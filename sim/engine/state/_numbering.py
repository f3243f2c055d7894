"""Sets of bits numbered in order of first sight, through open-addressed hash tables.

The walker numbers each loop's credit sets with :func:`number_sets` (a slot's set of
intersections, a word per 64): rows of uint64 words, each given the id of its row's first
sighting, so that the ids need no sort and are the same on any number of threads. The
record counts the distinct states of wide words with :func:`count_rows` (a word's 64-bit
limbs), through tables of partitions of them, on several threads.
"""

from __future__ import annotations

import numba
import numpy as np

from .._jit import jit
from ..draws._stream import GAMMA, mix

__all__ = ["number_sets", "count_rows"]


def number_sets(keys: np.ndarray, credit: np.ndarray, room: int = 1 << 10) -> np.ndarray:
    """Number the sets ``keys`` (S, M, W) in order of first sight, slot by slot and
    cell by cell (0: the empty set), into ``credit`` (S, M) (where W is 1, ``keys`` may be
    its own memory: each key is read before its id is written); returns the distinct
    sets, (K, W) in id order. ``room``: the sets a one-pass table starts with room for.

    On several threads the keys are cut into shares in that order, each numbered on its
    own (:func:`_shared_sets`), and then the shares' sets, in share order and each share's
    in its own order of first sight: a set is first seen in the first share that holds
    it, where that share first sees it, so the ids are the same as in one pass. Where a
    share holds more than :data:`_SHARE_ROOM` sets, the keys the shares numbered are put
    back and numbered in one pass."""
    S, M, W = keys.shape
    threads = numba.get_num_threads()
    if threads < _SHARES_FROM or S * M < 2 * _SHARE_KEYS or room > _SHARE_ROOM:
        return _number_one(keys, credit, room)
    flat, ids = keys.reshape(S * M, W), credit.reshape(S * M)
    shares = min(-(-(S * M) // _SHARE_KEYS), 4 * threads)
    tables = np.empty((shares, 2 * _SHARE_ROOM), dtype=np.int64)
    sets = np.zeros((shares, _SHARE_ROOM, W), dtype=np.uint64)
    found, done = np.zeros(shares, dtype=np.int64), np.zeros(shares, dtype=np.int64)
    # (The flag that a share is out of room is an argument: made inside the parallel
    # function, numba read it back as it was before the loop.)
    full = np.zeros(1, dtype=np.int64)
    _shared_sets(flat, ids, tables, sets, found, done, full)
    if full[0]:
        _put_back(flat, ids, sets, done)
        return _number_one(keys, credit, room)
    seen = np.concatenate([sets[f, :found[f]] for f in range(shares)])
    first = np.zeros(len(seen), dtype=np.int64)           # the shares' sets' ids
    distinct = _number_one(seen.reshape(1, len(seen), W), first.reshape(1, -1))
    _renumber(ids, np.concatenate([[0], np.cumsum(found)[:-1]]), first)
    return distinct


#: Keys a share of :func:`number_sets` takes at least, the sets it may hold, and the threads
#: from which the keys are numbered in shares.
_SHARE_KEYS, _SHARE_ROOM, _SHARES_FROM = 1 << 16, 1 << 12, 2


def count_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``rows`` (n, W) uint64, C-contiguous (overwritten: the distinct
    rows are its first ones), and how often each occurs, in an order that depends on the
    rows alone (not on the threads): by a hash of the row, then first sight.

    Partitioned (the distinct rows of a large maze's states are often as many as the
    cells, and one table of them, tens of megabytes, would miss the cache at every
    probe): each row's hash picks one of up to 4 096 partitions, the rows are moved into
    their partitions block by block (each block's share of a partition in block order,
    so the order is the rows' own within it), and each partition is counted through a
    table of its own, which stays in a core's cache; partitions on several threads.

    >>> distinct, counts = count_rows(np.array([[5, 1], [0, 0], [7, 0], [5, 1]],
    ...                                        dtype=np.uint64))
    >>> sorted(zip(map(tuple, distinct.tolist()), counts.tolist()))
    [((0, 0), 1), ((5, 1), 2), ((7, 0), 1)]
    """
    n, W = rows.shape
    bits = max(0, min(12, (n // _PARTITION).bit_length()))
    blocks = max(1, -(-n // _ROWS))
    hashes = np.empty(n, dtype=np.uint64)
    sizes = np.zeros((blocks, 1 << bits), dtype=np.int64)
    _hash_rows(rows, hashes, sizes, bits)
    flat = sizes.T.ravel()                     # partition by partition, block by block
    starts = np.ascontiguousarray((np.cumsum(flat) - flat).reshape(1 << bits, blocks).T)
    moved, moved_hashes = np.empty_like(rows), np.empty_like(hashes)
    _partition(rows, hashes, starts, bits, moved, moved_hashes)
    del hashes
    bounds = np.concatenate([[0], np.cumsum(sizes.sum(axis=0))])
    found = np.zeros(1 << bits, dtype=np.int64)
    counts = np.empty(n, dtype=np.int64)
    _count_partitions(moved, moved_hashes, bounds, found, counts)
    # Each partition's first found[p] rows, in partition order, into the rows' own memory
    # and the hashes' (read no more): two arrays of a row each fewer at the peak.
    at = np.concatenate([[0], np.cumsum(found)])
    distinct, counted = rows[:at[-1]], moved_hashes.view(np.int64)[:at[-1]]
    _gather_found(moved, counts, bounds, at, distinct, counted)
    return distinct, counted


#: Rows a partition of :func:`count_rows` takes about (its table of twice as many entries,
#: 64 kB, and its rows stay in a core's cache), and rows a block of its passes takes.
_PARTITION, _ROWS = 1 << 12, 1 << 14


@jit(parallel=True)
def _hash_rows(rows, hashes, sizes, bits):  # pragma: no cover
    """Every row's hash, and per block of rows how many fall in each partition (the hash's
    top ``bits`` bits)."""
    n = len(rows)
    for blk in numba.prange(len(sizes)):
        keys = rows.reshape(1, n, rows.shape[1])
        for c in range(blk * _ROWS, min(n, (blk + 1) * _ROWS)):
            h = _hash(keys, 0, c)
            hashes[c] = h
            sizes[blk, _part(h, bits)] += 1


@jit(inline=True)
def _part(h, bits):  # pragma: no cover
    return (h >> np.uint64(63 - bits)) >> np.uint64(1)      # (bits may be 0: no shift by 64)


@jit(parallel=True)
def _partition(rows, hashes, starts, bits, moved, moved_hashes):  # pragma: no cover
    """Each block's rows and their hashes, in order, to its share ``starts[blk, p]`` on of
    partition p."""
    n = len(rows)
    for blk in numba.prange(len(starts)):
        at = starts[blk].copy()
        for c in range(blk * _ROWS, min(n, (blk + 1) * _ROWS)):
            p = _part(hashes[c], bits)
            i = at[p]
            for w in range(rows.shape[1]):
                moved[i, w] = rows[c, w]
            moved_hashes[i] = hashes[c]
            at[p] = i + 1


@jit(parallel=True)
def _count_partitions(moved, hashes, bounds, found, counts):  # pragma: no cover
    """Partition p's distinct rows, in order of first sight, moved to its start (over rows
    counted already), ``found[p]`` of them, with their counts beside them."""
    for p in numba.prange(len(found)):
        found[p] = _count_partition(moved, hashes, bounds[p], bounds[p + 1], counts)


@jit()
def _count_partition(moved, hashes, lo, hi, counts):  # pragma: no cover
    # A row is told from another by its hash first (a probe reads one word, not W).
    size = 2
    while size < 2 * (hi - lo):
        size *= 2
    table = np.full(size, -1, dtype=np.int64)
    mask, n = np.uint64(size - 1), lo
    keys = moved.reshape(1, len(moved), moved.shape[1])
    for c in range(lo, hi):
        i = hashes[c] & mask
        while True:
            j = table[i]
            if j < 0:
                table[i] = n
                for w in range(moved.shape[1]):
                    moved[n, w] = moved[c, w]
                hashes[n] = hashes[c]
                counts[n] = 1
                n += 1
                break
            if hashes[j] == hashes[c] and _same(keys, 0, c, moved, j):
                counts[j] += 1
                break
            i = (i + np.uint64(1)) & mask
    return n - lo


@jit(parallel=True)
def _gather_found(moved, counts, bounds, at, distinct, counted):  # pragma: no cover
    """Partition p's distinct rows and counts to ``at[p]`` on of the output."""
    for p in numba.prange(len(at) - 1):
        lo = bounds[p]
        for i in range(at[p + 1] - at[p]):
            for w in range(moved.shape[1]):
                distinct[at[p] + i, w] = moved[lo + i, w]
            counted[at[p] + i] = counts[lo + i]


def _number_one(keys: np.ndarray, credit: np.ndarray, room: int = 1 << 10) -> np.ndarray:
    """:func:`number_sets` in one pass, on one thread."""
    distinct = np.zeros((room, keys.shape[2]), dtype=np.uint64)
    n, done = 1, 0
    while True:
        table = _table(distinct, n)
        n, done = _number_from(keys, credit, distinct, table, n, done)
        if done == credit.size:
            return distinct[:n].copy()
        # Out of room: the same sets, numbered as they are, in room for eight times as
        # many, and on from the first key not numbered.
        distinct = np.concatenate([distinct, np.zeros((7 * len(distinct), keys.shape[2]),
                                                      dtype=np.uint64)])


@jit(parallel=True)
def _shared_sets(keys, ids, tables, sets, found, done, full):  # pragma: no cover
    """Share f of ``keys`` (n, W; ``len(found)`` shares in order): each key's id among the
    share's sets into ``ids`` (which may be the keys' memory), its distinct sets in order
    of first sight into ``sets[f]`` (``found[f]`` of them, id'd in ``tables[f]``), and in
    ``done[f]`` the end of the keys numbered. Where a share has more sets than ``sets``
    has room for, it stops there and sets ``full[0]``, and the others stop too."""
    shares, n = len(found), len(keys)
    for f in numba.prange(shares):
        lo, hi = f * n // shares, (f + 1) * n // shares
        found[f], done[f] = _share_sets(keys.reshape(1, n, keys.shape[1]), ids, lo, hi,
                                        tables[f], sets[f], full)


@jit()
def _share_sets(keys, ids, lo, hi, table, known, full):  # pragma: no cover
    # (Its own function, not the parallel loop's body: there the probe compiles slower.)
    table[:] = -1
    count = 0
    for c in range(lo, hi):
        i = _slot(keys, 0, c, table, known)
        if table[i] < 0:
            if count == len(known) or full[0]:
                full[0] = 1
                return count, c
            for w in range(keys.shape[2]):
                known[count, w] = keys[0, c, w]
            table[i] = count
            count += 1
        ids[c] = table[i]
    return count, hi


@jit(parallel=True)
def _put_back(keys, ids, sets, done):  # pragma: no cover
    """The keys :func:`_shared_sets` numbered, back from their ids (where ``ids`` is the
    keys' memory they were written over)."""
    shares, n = len(done), len(keys)
    for f in numba.prange(shares):
        for c in range(f * n // shares, done[f]):
            j = ids[c]
            for w in range(keys.shape[1]):
                keys[c, w] = sets[f, j, w]


@jit(parallel=True)
def _renumber(ids, starts, first):  # pragma: no cover
    """Each key of share f (as :func:`_shared_sets` cut them) from its id among the share's
    sets to ``first[starts[f] + id]``."""
    shares, n = len(starts), len(ids)
    for f in numba.prange(shares):
        _share_ids(ids[f * n // shares:(f + 1) * n // shares], first[starts[f]:])


@jit()
def _share_ids(ids, first):  # pragma: no cover
    for c in range(len(ids)):
        ids[c] = first[ids[c]]


@jit()
def _table(distinct, n):  # pragma: no cover
    """An open-addressed table (ids into ``distinct``, -1 free) of twice ``distinct``'s
    room, holding its first ``n`` sets (the empty one too)."""
    table = np.full(2 * len(distinct), -1, dtype=np.int64)
    rows = distinct.reshape(1, len(distinct), distinct.shape[1])
    for j in range(n):
        table[_slot(rows, 0, j, table, distinct)] = j
    return table


@jit()
def _number_from(keys, credit, distinct, table, n, done):  # pragma: no cover
    # From key ``done`` (in order: slot by slot, cell by cell) on, with ``n`` sets known:
    # each key's id, new sets added as first seen; stops where ``distinct`` is full.
    # Returns the sets known and the keys numbered. (Fixed arrays: ones reassigned here
    # would be reference-counted at every call.)
    S, M, W = keys.shape
    for s in range(done // M, S):
        for c in range(done % M if s == done // M else 0, M):
            i = _slot(keys, s, c, table, distinct)
            if table[i] < 0:
                if n == len(distinct):
                    return n, s * M + c
                for w in range(W):
                    distinct[n, w] = keys[s, c, w]
                table[i] = n
                n += 1
            credit[s, c] = table[i]
    return n, S * M


@jit()
def _same(keys, s, c, distinct, j):  # pragma: no cover
    """Whether key (s, c) is set ``j`` of ``distinct``."""
    for w in range(keys.shape[2]):
        if keys[s, c, w] != distinct[j, w]:
            return False
    return True


@jit(inline=True)
def _hash(keys, s, c):  # pragma: no cover
    """Key (s, c)'s hash: its words mixed in turn (SplitMix64's finalizer)."""
    h = GAMMA
    for w in range(keys.shape[2]):
        h = mix(h ^ keys[s, c, w])
    return h


@jit(inline=True)
def _slot(keys, s, c, table, distinct):  # pragma: no cover
    """Where in ``table`` (ids into ``distinct``, -1 free) key (s, c) is, or the free
    entry where it goes."""
    h = _hash(keys, s, c)
    mask = np.uint64(len(table) - 1)
    i = h & mask
    while table[i] >= 0 and not _same(keys, s, c, distinct, table[i]):
        i = (i + np.uint64(1)) & mask
    return i
