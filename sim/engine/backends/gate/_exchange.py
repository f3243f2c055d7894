"""The gate backend's encounter exchange: every met cell's ``rx`` from its partner's ``tx``,
for a set of disjoint pairs.

:func:`exchange_words` hands each cell its partner's ``tx`` word, ``rx_valid`` and
``listen`` above it: a pair reads two cells' tx words and writes their rx words, in
random places, each line prefetched some pairs ahead (:data:`AHEAD`) where the words
pass a core's cache. That is a loop's costliest access, and its cost is the lines it
touches, so where both words fit in half a word (32 bits), a cell's two are one word of
twice the width (:func:`paired_dtype`), tx in its low half and rx in its high half, and
a pair touches two lines, not four (:func:`exchange_paired`). The pairs are read as one
(P, 2) array, a view where ``a`` and ``b`` are the columns of one, as the matching gives
them (``ids[0::2]``, ``ids[1::2]``): two strided columns read slower.

From :data:`SHARE_LEAST` pairs each thread takes a share of them, all writing the one
array: every met cell is written once, by one thread, so the result is the same on any
number of threads (with a zeroed copy a thread, ORed after, the lines written would be
twice as many, and the OR would read the other cores'). :func:`exchange_plan` and
:func:`scatter_into` are the same in two parts, for a caller that runs the exchange
inside compiled code of its own (:mod:`._steps`).
:func:`exchange_rows` serves ports too wide for a word: each cell's partner
(:func:`partners`), and each pair's tx limbs swapped in place.
"""

from __future__ import annotations

import sys
from typing import NamedTuple

import numba
import numpy as np

from ..._execution import shares
from ..._jit import PREFETCH_PAST, jit, prefetch_read, prefetch_write
from ...state._layout import state_dtype
from ...state._transpose import limbs_to_rows, rows_to_limbs, swap_limbs
from ._kernels import pack_values

__all__ = ["exchange_words", "exchange_paired", "paired_dtype", "ExchangeWords",
           "exchange_words_of", "Exchange", "exchange_plan",
           "scatter_into", "exchange_rows", "partners", "pair_array",
           "SHARE_LEAST"]

#: Pairs below which one thread takes them all (a share of so few costs more in the
#: threads' start than it saves).
SHARE_LEAST = 1 << 12

#: Pairs ahead whose lines the exchange prefetches, where the words pass
#: :data:`~cellsynth.sim.engine._jit.PREFETCH_PAST` bytes.
AHEAD = 16

#: Which half of a paired word is its low one, as its halves lie in memory.
_LOW = 0 if sys.byteorder == "little" else 1


def exchange_words(tx: np.ndarray, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray,
                   rx: np.ndarray, width: int, valid: bool = True) -> None:
    """For pairs ``a[i]``, ``b[i]`` (all distinct): each cell's ``rx`` word is its partner's
    ``tx`` word with, above its ``width`` bits, 1 (``rx_valid``) and 2 for the listener
    (``a[i]`` when ``listen_a[i]``); without ``valid``, 1 for the listener and no
    ``rx_valid`` bit (the caller knows who met). Cells that meet no one get 0 (``rx`` is
    zeroed first). From :data:`SHARE_LEAST` pairs, on as many threads as numba has.

    >>> rx = np.ones(4, dtype=np.uint16)
    >>> exchange_words(np.array([1, 2, 3, 0], dtype=np.uint8), np.array([0]), np.array([2]),
    ...                np.array([True]), rx, 2)
    >>> [bin(w) for w in rx]
    ['0b1111', '0b0', '0b101', '0b0']
    """
    rx[:] = 0
    scatter_into(tx, rx, exchange_plan(a, b, listen_a, tx.nbytes + rx.nbytes, width, valid))


def paired_dtype(tx_bits: int, rx_bits: int) -> np.dtype | None:
    """The word a cell that holds its tx word (``tx_bits``) in its low half and its rx word
    (``rx_bits``) in its high half, each half the narrowest type that holds both; None
    where they need more than 32 bits (no integer type holds two such halves).

    >>> paired_dtype(7, 8), paired_dtype(7, 9), paired_dtype(33, 2)
    (dtype('uint16'), dtype('uint32'), None)
    """
    half = state_dtype(max(tx_bits, rx_bits, 1)).itemsize * 8
    return None if half > 32 else state_dtype(2 * half)


def exchange_paired(words: np.ndarray, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray,
                    width: int, valid: bool = True) -> None:
    """:func:`exchange_words` on paired words (:func:`paired_dtype`): each cell's tx word is
    the low half of ``words[c]``, and its rx word is written into the high half, which
    must be 0 (as a transpose of tx rows into ``words`` leaves it).

    >>> words = np.array([1, 2, 3, 0], dtype=np.uint16)
    >>> exchange_paired(words, np.array([0]), np.array([2]), np.array([True]), 2)
    >>> [(int(w) >> 8, int(w) & 0xFF) for w in words]
    [(15, 1), (0, 2), (5, 3), (0, 0)]
    """
    halves = words.view(state_dtype(words.itemsize * 4))
    scatter_into(halves, halves, exchange_plan(a, b, listen_a, words.nbytes, width, valid,
                                               paired=True))


class ExchangeWords(NamedTuple):
    """The words of one exchange inside compiled code (:mod:`._steps`): ``words``, one a
    cell, that the tx rows go into; the exchange from ``src`` into ``dst``; then the bits
    of ``got`` from bit ``first`` into the rx rows. Paired (:func:`paired_dtype`),
    ``src`` and ``dst`` are one view of the words' halves, ``got`` the words themselves
    and ``first`` a half's bits; else ``src`` is the words and ``dst`` and ``got`` the rx
    words, zero, and ``first`` 0."""

    words: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    got: np.ndarray
    first: int

    @property
    def paired(self) -> bool:
        """Whether the words are paired (the rx words their high halves)."""
        return self.first > 0

    @property
    def nbytes(self) -> int:
        """The bytes the exchange reads and writes over."""
        return self.words.nbytes + (0 if self.paired else self.dst.nbytes)


def exchange_words_of(cells: int, tx_bits: int, rx_bits: int) -> ExchangeWords:
    """The :class:`ExchangeWords` of ``cells`` cells: paired where :func:`paired_dtype`
    gives a word.

    >>> w = exchange_words_of(5, 7, 8)
    >>> w.words.dtype, w.src.dtype, len(w.src), w.first, w.paired
    (dtype('uint16'), dtype('uint8'), 10, 8, True)
    """
    paired = paired_dtype(tx_bits, rx_bits)
    if paired is not None:
        words = np.empty(cells, dtype=paired)
        halves = words.view(state_dtype(4 * paired.itemsize))
        return ExchangeWords(words, halves, halves, words, 4 * paired.itemsize)
    words, rx = np.empty(cells, dtype=state_dtype(tx_bits)), np.zeros(cells, state_dtype(rx_bits))
    return ExchangeWords(words, words, rx, rx, 0)


class Exchange(NamedTuple):
    """:func:`scatter_into`'s arguments after its two arrays: the pairs as one (P, 2)
    array, ``listen_a``, the flags' bits, the pairs the loop prefetches ahead, the threads
    that take a share, and whether the words are paired (:func:`exchange_paired`)."""

    pairs: np.ndarray
    listen_a: np.ndarray
    valid: np.uint64
    hear: np.uint64
    ahead: int
    parts: int
    paired: bool


def exchange_plan(a: np.ndarray, b: np.ndarray, listen_a: np.ndarray, nbytes: int,
                  width: int, valid: bool = True, paired: bool = False) -> Exchange:
    """The :class:`Exchange` that :func:`exchange_words` describes, over words of
    ``nbytes`` bytes in all, separate or ``paired`` (:func:`exchange_paired`)."""
    flag, hear = (np.uint64(1) << np.uint64(width) if valid else np.uint64(0),
                  np.uint64(1 + valid) << np.uint64(width))
    ahead = AHEAD if nbytes > PREFETCH_PAST else 0
    return Exchange(pair_array(a, b), np.asarray(listen_a, dtype=np.bool_), flag, hear, ahead,
                    shares(len(a), SHARE_LEAST - 1), paired)


@jit()
def scatter_into(tx, rx, exchange):  # pragma: no cover
    """An :class:`Exchange` from ``tx`` into ``rx``, or, paired, within ``tx`` (a view of
    paired words' halves, ``rx`` the same: cell c's tx word at 2c + its low half's place,
    its rx word in the other half); the rx words of cells that meet no one are left as
    they are."""
    e = exchange
    if e.parts > 1:
        _shares(tx, rx, e.pairs, e.listen_a, e.valid, e.hear, e.ahead, e.parts, e.paired)
    else:
        _share(tx, rx, e.pairs, e.listen_a, e.valid, e.hear, e.ahead, e.paired)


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
def _straight(tx, rx, pairs, listen_a, valid, hear, ahead):  # pragma: no cover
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


@jit()
def _paired(halves, pairs, listen_a, valid, hear, ahead):  # pragma: no cover
    # :func:`_straight` within paired words: a cell's tx and rx words share a line, which
    # one write prefetch fetches. (Its own loop, the places constants: with the layout a
    # run-time argument, one loop for both is slower.)
    n = len(pairs)
    for i in range(n):
        if ahead and i + ahead < n:
            prefetch_write(halves, 2 * pairs[i + ahead, 0])
            prefetch_write(halves, 2 * pairs[i + ahead, 1])
        x, y = 2 * pairs[i, 0], 2 * pairs[i, 1]
        listens = hear * np.uint64(listen_a[i])
        tx_x, tx_y = np.uint64(halves[x + _LOW]), np.uint64(halves[y + _LOW])
        halves[x + 1 - _LOW] = tx_y | valid | listens
        halves[y + 1 - _LOW] = tx_x | valid | (hear ^ listens)


@jit(parallel=True)
def _shares(tx, rx, pairs, listen_a, valid, hear, ahead, parts, paired):  # pragma: no cover
    # Thread f takes share f of the pairs; the pairs are disjoint, so no two threads
    # write one word (and lines they both write are rare: the cells are random).
    P = len(pairs)
    for f in numba.prange(parts):
        lo, hi = f * P // parts, (f + 1) * P // parts
        _share(tx, rx, pairs[lo:hi], listen_a[lo:hi], valid, hear, ahead, paired)


@jit()
def _share(tx, rx, pairs, listen_a, valid, hear, ahead, paired):  # pragma: no cover
    # One thread's pairs, within paired words or from tx into rx.
    if paired:
        _paired(tx, pairs, listen_a, valid, hear, ahead)
    else:
        _straight(tx, rx, pairs, listen_a, valid, hear, ahead)


def exchange_rows(nets: np.ndarray, cells: int, tx: np.ndarray, rx: np.ndarray,
                  flags: np.ndarray, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray,
                  room: np.ndarray | None = None) -> None:
    """For pairs ``a[i]``, ``b[i]`` (all distinct) of ``cells`` cells in lanes: rows ``rx``
    of ``nets`` each met cell's partner's rows ``tx``, and the two rows ``flags`` its
    ``rx_valid`` and ``listen`` (0 for cells that meet no one), for ports wider than a
    word: the tx rows transposed into limbs a cell, each pair's limbs swapped in place
    (a cell that meets no one zeroed), and transposed back into the rx rows. ``room``:
    (cells, ⌈tx/64⌉) uint64 for the limbs, a caller's to keep (a fresh array of megabytes
    would cost its pages' first touch at every encounter), or None."""
    ids = np.int32 if cells < 1 << 31 else np.int64
    a, b = a.astype(ids), b.astype(ids)
    partner, listen = partners(cells, a, b, listen_a)
    limbs = np.empty((cells, -(-len(tx) // 64)), dtype=np.uint64) if room is None else room
    rows_to_limbs(nets, tx, limbs)
    swap_limbs(limbs, a, b, partner)
    limbs_to_rows(nets, rx, limbs)
    pack_values(nets, flags, (partner >= 0).view(np.uint8) | (listen.view(np.uint8)
                                                               << np.uint8(1)), 0)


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
