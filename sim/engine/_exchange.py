"""The gate backend's encounter exchange: every met cell's ``rx`` from its partner's ``tx``,
for a set of disjoint pairs.

:func:`exchange_words` hands each cell its partner's ``tx`` word, ``rx_valid`` and
``listen`` above it: two random reads and two random writes a pair, each line prefetched
some pairs ahead (:data:`AHEAD`) where the words pass a core's cache. The pairs are read
as one (P, 2) array, a view where ``a`` and ``b`` are the columns of one, as the matching
gives them (``ids[0::2]``, ``ids[1::2]``): two strided columns read measurably slower.
On several threads each takes a share of the pairs and writes its own zeroed copy of
``rx`` (the first thread ``rx`` itself), whose OR is the exchange: straight through on
one array, every written line would pass between the cores that write it. Every met cell
is written once, in one copy, so the result is the same on any number of threads.
:func:`exchange_plan` and :func:`scatter_into` are the same in two parts, for a caller
that runs the exchange inside compiled code of its own (:mod:`._steps`), and leave the
copies unmerged, for a caller that ORs them as it reads them (the gate backend's packing
into rows: a pass over ``rx`` fewer, 0.1 ms a round at 10^6 cells on two threads).
:func:`exchange_rows` serves ports too wide for a word: each cell's partner
(:func:`partners`), and each cell's word of 64 tx bits gathered from its partner's
(:func:`gather_words`).
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import PREFETCH_PAST, jit, prefetch_read, prefetch_write, threads_past
from ._kernels import pack_values, unpack_values

__all__ = ["exchange_words", "exchange_plan", "scatter_into", "exchange_rows", "gather_words",
           "partners", "pair_array", "PARTS", "SHARE_LEAST"]

#: Threads at most that take a share of the pairs, each but the first with a copy of rx:
#: so an ensemble's rx words cost at most PARTS − 1 copies more, whatever the machine.
PARTS = 4

#: Pairs below which one thread takes them all (a share of so few costs more in its copy
#: of rx, zeroed and ORed, than it saves).
SHARE_LEAST = 1 << 12

#: Pairs ahead whose lines the exchange prefetches (measured best from 8 to 32 at 10^6
#: cells: 2.4 -> 1.8 ms a round), where ``tx`` and ``rx`` together pass
#: :data:`~._jit.PREFETCH_PAST` bytes.
AHEAD = 16


def exchange_words(tx: np.ndarray, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray,
                   rx: np.ndarray, width: int, valid: bool = True) -> None:
    """For pairs ``a[i]``, ``b[i]`` (all distinct): each cell's ``rx`` word is its partner's
    ``tx`` word with, above its ``width`` bits, 1 (``rx_valid``) and 2 for the listener
    (``a[i]`` when ``listen_a[i]``); without ``valid``, 1 for the listener and no
    ``rx_valid`` bit (the caller knows who met). Cells that meet no one get 0 (``rx`` is
    zeroed first). From :data:`SHARE_LEAST` pairs, on as many threads as numba has
    (:data:`PARTS` at most), each with a copy of ``rx`` but the first.

    >>> rx = np.ones(4, dtype=np.uint16)
    >>> exchange_words(np.array([1, 2, 3, 0], dtype=np.uint8), np.array([0]), np.array([2]),
    ...                np.array([True]), rx, 2)
    >>> [bin(w) for w in rx]
    ['0b1111', '0b0', '0b101', '0b0']
    """
    plan = exchange_plan(tx, a, b, listen_a, rx, width, valid)
    scatter_into(tx, rx, *plan)
    for copy in plan[-1]:
        rx |= copy


def exchange_plan(tx: np.ndarray, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray,
                  rx: np.ndarray, width: int, valid: bool = True) -> tuple:
    """The arguments of :func:`scatter_into` after ``tx`` and ``rx``, for the exchange
    :func:`exchange_words` describes: the pairs as one array, ``listen_a``, the flags'
    bits, the pairs the loop prefetches ahead and the threads' copies of ``rx`` (none
    on one thread)."""
    flag, hear = (np.uint64(1) << np.uint64(width) if valid else np.uint64(0),
                  np.uint64(1 + valid) << np.uint64(width))
    ahead = AHEAD if tx.nbytes + rx.nbytes > PREFETCH_PAST else 0
    parts = min(threads_past(len(a), SHARE_LEAST - 1), PARTS)
    return (pair_array(a, b), np.asarray(listen_a, dtype=np.bool_), flag, hear, ahead,
            np.empty((parts - 1, len(rx)), rx.dtype))


@jit()
def scatter_into(tx, rx, pairs, listen_a, valid, hear, ahead, spare):  # pragma: no cover
    """The exchange with :func:`exchange_plan`'s arguments, its copies left as they are:
    ``rx`` and each of ``spare`` zeroed and given a share of the pairs, so that the
    exchange is their OR."""
    if len(spare):
        _copies(tx, pairs, listen_a, rx, valid, hear, ahead, spare)
    else:
        rx[:] = 0
        _straight(tx, pairs, listen_a, rx, valid, hear, ahead)


def pair_array(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The pairs as one (P, 2) C-contiguous array: a view where ``a`` and ``b`` are the
    two columns of one such array (``ids[0::2]`` and ``ids[1::2]``, or the columns of a
    (P, 2) array), else a copy.

    >>> ids = np.arange(6)
    >>> pairs = pair_array(ids[0::2], ids[1::2])
    >>> pairs.tolist(), np.shares_memory(pairs, ids)
    ([[0, 1], [2, 3], [4, 5]], True)
    """
    base = a.base
    if (isinstance(base, np.ndarray) and base is b.base and base.dtype == a.dtype
            and a.ndim == b.ndim == 1 and base.flags.c_contiguous):
        flat = base.reshape(-1)
        first = _first(a, b, flat)
        if first >= 0:
            return flat[first:first + 2 * len(a)].reshape(-1, 2)
    return np.stack([np.asarray(a), np.asarray(b).astype(a.dtype)], axis=1)


@jit()
def _first(a, b, flat):  # pragma: no cover
    """Where in ``flat`` (the arrays' own memory, C-contiguous) ``a`` starts when ``a`` and
    ``b`` are ``flat[first::2]`` and ``flat[first + 1::2]``, P elements each; else -1.
    (Here rather than in Python: four attribute reads there cost four times as much.)"""
    step = a.itemsize
    if len(a) != len(b) or len(a) < 2 or a.strides[0] != 2 * step or b.strides[0] != 2 * step:
        return -1
    at, start = a.ctypes.data, flat.ctypes.data
    if b.ctypes.data != at + step or at < start or (at - start) % step:
        return -1
    first = (at - start) // step
    return first if first + 2 * len(a) <= len(flat) else -1


@jit()
def _straight(tx, pairs, listen_a, rx, valid, hear, ahead):  # pragma: no cover
    # ``ahead`` 0: no prefetch (LLVM takes the test out of the loop).
    n = len(pairs)
    for i in range(n):
        if ahead and i + ahead < n:
            u, v = pairs[i + ahead, 0], pairs[i + ahead, 1]
            prefetch_read(tx, u)
            prefetch_read(tx, v)
            prefetch_write(rx, u)
            prefetch_write(rx, v)
        x, y = pairs[i, 0], pairs[i, 1]
        listens = hear * np.uint64(listen_a[i])   # branch-free: the coin is unpredictable
        rx[x] = np.uint64(tx[y]) | valid | listens
        rx[y] = np.uint64(tx[x]) | valid | (hear ^ listens)


@jit(parallel=True)
def _copies(tx, pairs, listen_a, rx, valid, hear, ahead, spare):  # pragma: no cover
    # Thread f's share of the pairs goes into rx (f = 0) or its copy spare[f − 1], zeroed
    # by the thread that writes it (so its lines start in that core's cache).
    parts, P = len(spare) + 1, len(pairs)
    for f in numba.prange(parts):
        lo, hi = f * P // parts, (f + 1) * P // parts
        out = rx if f == 0 else spare[f - 1]
        out[:] = 0
        _straight(tx, pairs[lo:hi], listen_a[lo:hi], out, valid, hear, ahead)


def exchange_rows(nets: np.ndarray, cells: int, tx: np.ndarray, rx: np.ndarray,
                  flags: np.ndarray, a: np.ndarray, b: np.ndarray,
                  listen_a: np.ndarray) -> None:
    """For pairs ``a[i]``, ``b[i]`` (all distinct) of ``cells`` cells in lanes: rows ``rx``
    of ``nets`` each met cell's partner's rows ``tx``, and the two rows ``flags`` its
    ``rx_valid`` and ``listen`` (0 for cells that meet no one), for ports wider than a
    word: 64 tx rows at a time into a word a cell, each cell's word gathered from its
    partner's (no scatter, no copies), then into 64 rx rows."""
    ids = np.int32 if cells < 1 << 31 else np.int64
    partner, listen = partners(cells, a.astype(ids), b.astype(ids), listen_a)
    words, got = np.empty(cells, dtype=np.uint64), np.empty(cells, dtype=np.uint64)
    for i in range(0, len(tx), 64):
        unpack_values(nets, tx[i:i + 64], words)
        gather_words(words, partner, got)
        pack_values(nets, rx[i:i + 64], got)
    pack_values(nets, flags, (partner >= 0).view(np.uint8) | (listen.view(np.uint8)
                                                               << np.uint8(1)))


@jit(parallel=True)
def gather_words(words, partner, out):  # pragma: no cover
    """``out[c]`` = ``words[partner[c]]``, 0 where ``partner[c]`` < 0 (no partner): each cell
    reads its partner's word, so every thread writes its own cells (no copies)."""
    for blk in numba.prange((len(out) + _BLOCK - 1) // _BLOCK):
        _gather_block(words, partner, out, blk * _BLOCK)


@jit()
def _gather_block(words, partner, out, lo):  # pragma: no cover
    # Branch-free (who met is random): a cell with no partner reads word 0 and keeps none.
    for c in range(lo, min(len(out), lo + _BLOCK)):
        p = partner[c]
        out[c] = words[max(p, 0)] * np.uint64(p >= 0)


#: Cells a block of :func:`gather_words` takes.
_BLOCK = 1 << 14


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
