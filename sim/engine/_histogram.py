"""The record's count: alive cells per state word, from the backend's state words.

Blocks of cells count on several threads into histograms of their own where those are
small (size <= 4096), each over interleaved copies (:func:`copies`), so that a run of one
word, the usual case once a population agrees, does not wait on its own last increment. A
:class:`Counting` holds those histograms, so that another compiled loop may fill them
block by block beside its own work (:func:`~._draws.execution`, which counts the last
loop's record beside the next loop's draws) and :func:`counted` sums them after.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ._jit import jit

__all__ = ["Counting", "counting", "counted", "count_words", "count_into", "count_block",
           "NO_COUNTING", "copies"]


def copies(size: int) -> int:
    """The interleaved copies of a block's histogram of ``size`` words (consecutive cells
    count into different ones): eight up to 256 words, else four.

    At 10^6 cells, a population that mostly agrees (95 % of its cells on one word) of 128
    words counted in 0.67 ms over four copies and 0.49 over eight (random words 0.34
    either way; sixteen gained nothing more); of 1 024 words or more, zeroing and summing
    eight copies cost more than they saved (0.73 against 0.97 ms).

    >>> copies(128), copies(4096)
    (8, 4)
    """
    return 8 if size <= 256 else 4


class Counting(NamedTuple):
    """A count to make: ``words`` (one a cell) by blocks of ``chunk`` cells, block b into
    ``counts[b]`` ((blocks, :func:`copies`, size + 1), zero; the last column the dead
    cells'); with ``everyone``, every cell is alive, and the count reads no alive flags (a
    converged population's count went from 0.68 to 0.61 ms at 10^6 cells)."""

    words: np.ndarray
    chunk: int
    counts: np.ndarray
    everyone: bool = False


def counting(words: np.ndarray, size: int, everyone: bool = False) -> Counting:
    """The :class:`Counting` of ``words`` over ``size`` state words, its counts zero
    (``everyone``: every cell is alive, as the count is made).

    >>> c = counting(np.array([1, 1, 3], dtype=np.uint8), 4)
    >>> c.chunk, c.counts.shape
    (65536, (1, 8, 5))
    """
    chunk = 1 << 16 if size <= 4096 else max(1, len(words))
    blocks = max(1, -(-len(words) // chunk))
    return Counting(words, chunk, np.zeros((blocks, copies(size), size + 1), dtype=np.int64),
                    everyone)


def counted(count: Counting) -> np.ndarray:
    """The alive cells per state word of a filled :class:`Counting`, shape (size,)."""
    return count.counts.sum(axis=(0, 1))[:count.counts.shape[2] - 1]


def count_words(words: np.ndarray, alive: np.ndarray, size: int) -> np.ndarray:
    """Alive cells per state word, shape (size,).

    >>> count_words(np.array([1, 1, 3, 2], dtype=np.uint8), np.array([1, 1, 1, 0], bool), 4)
    array([0, 2, 0, 1])
    """
    count = counting(words, size)
    count_into(count, alive)
    return counted(count)


def count_into(count: Counting, alive: np.ndarray) -> None:
    """Fill a :class:`Counting`'s histograms with its words' alive cells."""
    _count_words(count.words, alive, count.chunk, count.counts, count.everyone)


#: No count to make (:func:`~._draws.execution`'s default).
NO_COUNTING = Counting(np.empty(0, dtype=np.uint8), 1, np.zeros((0, copies(0), 1),
                                                                   dtype=np.int64))


@jit(parallel=True)
def _count_words(words, alive, chunk, counts, everyone):  # pragma: no cover
    for b in numba.prange(counts.shape[0]):
        count_block(words, alive, chunk, counts, everyone, b)


@jit()
def count_block(words, alive, chunk, counts, everyone, b):  # pragma: no cover
    """Block ``b`` of a :class:`Counting`'s cells counted into ``counts[b]``."""
    if everyone:
        _histogram_all(words[b * chunk:(b + 1) * chunk], counts[b])
    else:
        _histogram(words[b * chunk:(b + 1) * chunk], alive[b * chunk:(b + 1) * chunk],
                   counts[b])


@jit()
def _histogram(words, alive, counts):  # pragma: no cover
    if counts.shape[0] == 8:           # the copies a constant, so the loop is unrolled
        _counted(words, alive, counts, 8)
    else:
        _counted(words, alive, counts, 4)


@jit(inline=True)
def _counted(words, alive, counts, K):  # pragma: no cover
    # Branch-free: a dead cell counts in the last bucket, which is dropped.
    dead = np.uint64(counts.shape[1] - 1)
    for i in range(len(words) // K):
        for k in range(K):
            a = np.uint64(alive[K * i + k])
            counts[k, np.uint64(words[K * i + k]) * a + dead * (np.uint64(1) - a)] += 1
    for c in range(len(words) // K * K, len(words)):
        a = np.uint64(alive[c])
        counts[0, np.uint64(words[c]) * a + dead * (np.uint64(1) - a)] += 1


@jit()
def _histogram_all(words, counts):  # pragma: no cover
    # Every cell alive: its word alone is its bucket.
    if counts.shape[0] == 8:
        _counted_all(words, counts, 8)
    else:
        _counted_all(words, counts, 4)


@jit(inline=True)
def _counted_all(words, counts, K):  # pragma: no cover
    for i in range(len(words) // K):
        for k in range(K):
            counts[k, words[K * i + k]] += 1
    for c in range(len(words) // K * K, len(words)):
        counts[0, words[c]] += 1
