"""The gate backend's encounter exchange: every met cell's ``rx`` from its partner's ``tx``,
for a set of disjoint pairs.

:func:`exchange_words` hands each cell its partner's ``tx`` word, ``rx_valid`` and
``listen`` above it: two random reads and two random writes a pair. The writes are the
cost (a read of each line and its write-back). On one thread they go straight through
the pairs; filing the entries by bucket of cells first, so that the writes stay in
cache, was measured slower (the filing costs about what it saves). On several threads,
straight through, every line would pass between the cores that write it; so the cells
are cut into one part a thread, the pairs are filed by the parts of their two cells (a
count and a fill, on every thread), and each thread writes only its own part's cells
(:func:`_filed`, up to :data:`FILED_CELLS` cells). :func:`exchange` and
:func:`partners` fill rx rows straight from tx rows for ports too wide for a word. Every
cell is written by its one pair, so the result is the same on any number of threads.
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit

__all__ = ["exchange_words", "exchange", "partners", "FILED_CELLS"]

#: Cells up to which several threads file the pairs (a filed cell takes 31 bits): past
#: that the exchange is bound by memory either way (at 10^7 cells, 10 % faster filed,
#: none of it end to end) and the filing's 8 bytes a pair are only memory.
FILED_CELLS = 1 << 23


def exchange_words(tx: np.ndarray, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray,
                   rx: np.ndarray, width: int) -> None:
    """For pairs ``a[i]``, ``b[i]`` (all distinct): each cell's ``rx`` word is its partner's
    ``tx`` word with, above its ``width`` bits, 1 (``rx_valid``) and 2 for the listener
    (``a[i]`` when ``listen_a[i]``); ``rx`` of cells that meet no one is left as it is
    (zero it first). Straight through on one thread, filed by parts on several (up to
    :data:`FILED_CELLS` cells).

    >>> rx = np.zeros(4, dtype=np.uint16)
    >>> exchange_words(np.array([1, 2, 3, 0], dtype=np.uint8), np.array([0]), np.array([2]),
    ...                np.array([True]), rx, 2)
    >>> [bin(w) for w in rx]
    ['0b1111', '0b0', '0b101', '0b0']
    """
    parts = numba.get_num_threads()
    if parts < 2 or len(a) < 2 * parts or len(rx) > FILED_CELLS:
        _straight(tx, a, b, listen_a, rx, width)
        return
    _filed(tx, a, b, listen_a, rx, width, parts, np.uint64((parts << 32) // len(rx)))


@jit()
def _straight(tx, a, b, listen_a, rx, width):  # pragma: no cover
    valid, hear = np.uint64(1) << np.uint64(width), np.uint64(2) << np.uint64(width)
    for i in range(len(a)):
        x, y = a[i], b[i]
        listens = hear * np.uint64(listen_a[i])   # branch-free: the coin is unpredictable
        rx[x] = np.uint64(tx[y]) | valid | listens
        rx[y] = np.uint64(tx[x]) | valid | (hear ^ listens)


@jit(inline=True)
def _part(cell, mult, last):  # pragma: no cover
    """The part of a cell: ⌊cell · parts / cells⌋ by a multiply (``mult`` = ⌊parts · 2^32 /
    cells⌋, so the product cannot overflow and the part never passes the last)."""
    return min((np.uint64(cell) * mult) >> np.uint64(32), last)


@jit(parallel=True)
def _filed(tx, a, b, listen_a, rx, width, parts, mult):  # pragma: no cover
    # Class p·parts + q holds the pairs whose first cell is in part p and second in q,
    # each as one word (first | listen << 31 | second << 32); filer f files pairs
    # f·P/parts.. in order, so a class's entries are in the order of the pairs.
    P, C = len(a), parts * parts
    counts = np.zeros((parts, C), dtype=np.int64)
    for f in numba.prange(parts):
        lo, hi = f * P // parts, (f + 1) * P // parts
        _count(a[lo:hi], b[lo:hi], mult, parts, counts[f])
    offsets, starts = np.empty((parts, C), dtype=np.int64), np.zeros(C + 1, dtype=np.int64)
    for c in range(C):
        starts[c + 1] = starts[c] + counts[:, c].sum()
        offsets[0, c] = starts[c]
        for f in range(1, parts):
            offsets[f, c] = offsets[f - 1, c] + counts[f - 1, c]
    filed = np.empty(P, dtype=np.uint64)
    for f in numba.prange(parts):
        lo, hi = f * P // parts, (f + 1) * P // parts
        _fill(a[lo:hi], b[lo:hi], listen_a[lo:hi], mult, parts, offsets[f], filed)
    for t in numba.prange(parts):                 # thread t writes the cells of part t
        for p in range(parts):
            for q in range(parts):
                if p == t or q == t:
                    c = p * parts + q
                    _apply(tx, filed[starts[c]:starts[c + 1]], rx, width, p == t, q == t)


@jit()
def _count(a, b, mult, parts, counts):  # pragma: no cover
    last = np.uint64(parts - 1)
    if parts == 2:                      # sums of the parts (a loop that vectorizes)
        hx, hy, hb = np.int64(0), np.int64(0), np.int64(0)
        for i in range(len(a)):
            px, py = _part(a[i], mult, last), _part(b[i], mult, last)
            hx += np.int64(px)
            hy += np.int64(py)
            hb += np.int64(px & py)
        counts[0] += len(a) - hx - hy + hb
        counts[1] += hy - hb
        counts[2] += hx - hb
        counts[3] += hb
        return
    for i in range(len(a)):
        counts[_part(a[i], mult, last) * np.uint64(parts) + _part(b[i], mult, last)] += 1


@jit()
def _fill(a, b, listen_a, mult, parts, offsets, filed):  # pragma: no cover
    # The filer's offsets in an array of its own: the filers' rows share a cache line.
    last, offsets = np.uint64(parts - 1), offsets.copy()
    for i in range(len(a)):
        x, y = np.uint64(a[i]), np.uint64(b[i])
        c = _part(x, mult, last) * np.uint64(parts) + _part(y, mult, last)
        o = offsets[c]
        filed[o] = x | (np.uint64(listen_a[i]) << np.uint64(31)) | (y << np.uint64(32))
        offsets[c] = o + 1


@jit()
def _apply(tx, filed, rx, width, first, second):  # pragma: no cover
    # Writes the first cells' rx, the second cells' or both (LLVM takes the flags' tests
    # out of the loop: measured as fast as a loop for each).
    valid, hear = np.uint64(1) << np.uint64(width), np.uint64(2) << np.uint64(width)
    low = np.uint64(0x7FFF_FFFF)
    for i in range(len(filed)):
        x, y = filed[i] & low, filed[i] >> np.uint64(32)
        listens = hear * ((filed[i] >> np.uint64(31)) & np.uint64(1))
        if first:
            rx[x] = np.uint64(tx[y]) | valid | listens
        if second:
            rx[y] = np.uint64(tx[x]) | valid | (hear ^ listens)


@jit(parallel=True)
def exchange(nets, tx, rx, valid, listen_net, partner, listen):  # pragma: no cover
    """For every cell with ``partner[cell]`` >= 0: rows ``rx[j]`` get the partner's bit of
    row ``tx[j]``, ``valid`` is set and ``listen_net`` is ``listen[cell]``; other cells 0.
    Each word gathers its cells' partners' bits, so no two threads write one word."""
    W, M = nets.shape[1], len(partner)
    for w in numba.prange(W):
        acc = np.zeros(len(rx), dtype=np.uint64)
        v = np.uint64(0)
        hear = np.uint64(0)
        for c in range(min(64, M - 64 * w)):
            p = partner[64 * w + c]
            if p < 0:
                continue
            bit = np.uint64(1) << np.uint64(c)
            v |= bit
            if listen[64 * w + c]:
                hear |= bit
            pw, pc = p >> 6, np.uint64(p & 63)
            for j in range(len(tx)):
                acc[j] |= ((nets[tx[j], pw] >> pc) & np.uint64(1)) << np.uint64(c)
        for j in range(len(rx)):
            nets[rx[j], w] = acc[j]
        nets[valid, w] = v
        nets[listen_net, w] = hear


@jit(parallel=True)
def partners(cells, a, b, listen_a):  # pragma: no cover
    """Each cell's partner (-1: none) and ``listen`` for pairs ``a[i]``, ``b[i]`` (all
    distinct): ``a[i]`` listens when ``listen_a[i]``, ``b[i]`` when not."""
    partner = np.empty(cells, dtype=a.dtype)
    listen = np.zeros(cells, dtype=np.bool_)
    for c in numba.prange(cells):
        partner[c] = -1
    for i in numba.prange(len(a)):
        partner[a[i]] = b[i]
        partner[b[i]] = a[i]
        listen[a[i]] = listen_a[i]
        listen[b[i]] = not listen_a[i]
    return partner, listen
