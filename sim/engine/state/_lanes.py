"""Bit-parallel lanes: one bit of each of M cells packed into ⌈M/64⌉ uint64 words.

Cell c sits in word c // 64, bit c % 64 (little-endian bit order), so numpy's
``packbits``/``unpackbits`` move a whole row of cells at once.
"""

from __future__ import annotations

import numpy as np

__all__ = ["pack", "unpack", "words_for"]


def words_for(cells: int) -> int:
    """⌈cells / 64⌉."""
    return -(-cells // 64)


def pack(bits: np.ndarray, cells: int) -> np.ndarray:
    """Boolean rows (n, M) to lane words (n, ⌈M/64⌉).

    >>> pack(np.array([[True, False, True]]), 3).tolist()
    [[5]]
    """
    bits = np.atleast_2d(bits)
    padded = np.zeros((bits.shape[0], 64 * words_for(cells)), dtype=bool)
    padded[:, :cells] = bits
    return np.packbits(padded, axis=1, bitorder="little").view("<u8")


def unpack(words: np.ndarray, cells: int) -> np.ndarray:
    """Lane words (n, W) back to boolean rows (n, M).

    >>> unpack(np.array([[5]], dtype=np.uint64), 3).tolist()
    [[True, False, True]]
    """
    words = np.ascontiguousarray(np.atleast_2d(words), dtype="<u8")
    return np.unpackbits(words.view(np.uint8), axis=1, bitorder="little")[:, :cells].astype(bool)
