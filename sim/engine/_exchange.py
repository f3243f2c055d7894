"""The gate backend's encounter exchange: every met cell's ``rx`` from its partner's ``tx``,
for a set of disjoint pairs.

:func:`exchange_words` hands each cell its partner's ``tx`` word, ``rx_valid`` and
``listen`` above it, in one pass over the pairs: two random reads and two random
writes a pair. The writes are the cost (a read of each line, its write-back and, on
several threads, its passing between cores); filing the entries by bucket of cells
first, so that the writes stay in cache, was measured slower (the filing costs about
what it saves). :func:`exchange` and :func:`partners` fill rx rows straight from tx
rows for ports too wide for a word. Every cell is written by its one pair, so the
result is the same on any number of threads.
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit

__all__ = ["exchange_words", "exchange", "partners"]


@jit(parallel=True)
def exchange_words(tx, a, b, listen_a, rx, width):  # pragma: no cover
    """For pairs ``a[i]``, ``b[i]`` (all distinct): each cell's ``rx`` word is its partner's
    ``tx`` word with, above its ``width`` bits, 1 (``rx_valid``) and 2 for the listener;
    ``rx`` of cells that meet no one is left as it is (zero it first)."""
    valid, hear = np.uint64(1) << np.uint64(width), np.uint64(2) << np.uint64(width)
    for i in numba.prange(len(a)):
        x, y = a[i], b[i]
        listens = hear * np.uint64(listen_a[i])   # branch-free: the coin is unpredictable
        rx[x] = np.uint64(tx[y]) | valid | listens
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
