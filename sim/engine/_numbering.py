"""Sets of bits numbered in order of first sight, through open-addressed hash tables.

The walker numbers each loop's credit sets with :func:`number_sets` (a slot's set of
intersections, a word per 64), and the record counts the distinct states of wide words
with :func:`first_sight` (a word's 64-bit limbs): rows of uint64 words, each given the id
of its row's first sighting, so that the ids need no sort and are the same on any number
of threads.
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit
from ._stream import GAMMA, mix

__all__ = ["number_sets", "first_sight"]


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


def first_sight(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each row of ``rows`` (n, W) uint64 (overwritten) its id in order of first sight,
    and the distinct rows in id order, the all-zero row first (id 0) whether it occurs or
    not: :func:`number_sets`' hash table, on several threads, for rows of any width.

    >>> ids, distinct = first_sight(np.array([[5], [0], [7], [5]], dtype=np.uint64))
    >>> ids.tolist(), distinct.ravel().tolist()
    ([1, 0, 2, 1], [0, 5, 7])
    """
    n, W = rows.shape
    ids = np.empty(n, dtype=np.int64)
    # Room for every row from the start where one share could not hold them: each time
    # the table grows, it is built again.
    room = 1 << 10 if n <= _SHARE_ROOM else 1 << n.bit_length()
    return ids, number_sets(rows.reshape(1, n, W), ids.reshape(1, n), room)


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
def _slot(keys, s, c, table, distinct):  # pragma: no cover
    """Where in ``table`` (ids into ``distinct``, -1 free) key (s, c) is, or the free
    entry where it goes."""
    h = GAMMA
    for w in range(keys.shape[2]):
        h = mix(h ^ keys[s, c, w])
    mask = np.uint64(len(table) - 1)
    i = h & mask
    while table[i] >= 0 and not _same(keys, s, c, distinct, table[i]):
        i = (i + np.uint64(1)) & mask
    return i
