"""Rows of lanes to words per cell and back, 64 rows × 64 cells at a time.

A state or a port wider than a few bits moves between the lanes (row j: bit j of 64 cells a
word) and one word per cell by transposing 64 × 64 bit matrices: the matrix of rows j0..j0
+ 63 at word w is the matrix of cells 64w..64w + 63's limbs. :func:`_transpose` does one
in six rounds of masked swaps (Hacker's Delight, 7-3), a few operations a bit, where the
plane-by-plane moves of the gate backend's kernels take one vector operation a row and 64 cells.
Limbs are the most significant first, as the record counts them: limb L − 1 − i holds rows
64i..64i + 63.
"""

from __future__ import annotations

import numba
import numpy as np

from .._jit import jit

__all__ = ["rows_to_limbs", "limbs_to_rows", "swap_limbs"]

#: Words (64 cells) per block of the transposes' parallel loops, and per tile within one:
#: a tile's 64 rows of one limb are 64 cache lines of 8 words each, read while in L1, and
#: its cells' limbs a few kilobytes written while in L2.
_BLOCK = 64
_TILE = 8


@jit(inline=True)
def _transpose(a):  # pragma: no cover
    """Transpose the 64 × 64 bit matrix ``a`` (64 uint64, bit j of a[i] its entry (i, j))
    in place: six rounds, each swapping the off-diagonal quarters of every block."""
    j = 32
    m = np.uint64(0x0000_0000_FFFF_FFFF)
    while j:
        s = np.uint64(j)
        for k in range(0, 64, 2 * j):
            for i in range(k, k + j):
                t = ((a[i] >> s) ^ a[i + j]) & m
                a[i] ^= t << s
                a[i + j] ^= t
        j //= 2
        m ^= m << np.uint64(j)


@jit(parallel=True)
def rows_to_limbs(nets, ids, out):  # pragma: no cover
    """Every cell's word from rows ``ids`` (bit r of the word from row ``ids[r]``) as limbs:
    out (M, L) uint64, ``out[c, L − 1 − i]`` holding rows 64i..64i + 63 (rows past
    ``len(ids)`` read as 0)."""
    W = nets.shape[1]
    for blk in numba.prange((W + _BLOCK - 1) // _BLOCK):
        _rows_block(nets, ids, out, blk * _BLOCK, min(W, (blk + 1) * _BLOCK))


@jit()
def _rows_block(nets, ids, out, lo, hi):  # pragma: no cover
    M, L = out.shape
    a = np.empty(64, dtype=np.uint64)
    for t in range(lo, hi, _TILE):
        for i in range(L):
            rows = min(64, len(ids) - 64 * i)
            for w in range(t, min(t + _TILE, hi)):
                for r in range(rows):
                    a[r] = nets[ids[64 * i + r], w]
                for r in range(rows, 64):
                    a[r] = 0
                _transpose(a)
                for c in range(min(64, M - 64 * w)):
                    out[64 * w + c, L - 1 - i] = a[c]


@jit(parallel=True)
def limbs_to_rows(nets, ids, limbs):  # pragma: no cover
    """The inverse of :func:`rows_to_limbs`: rows ``ids`` from every cell's limbs (M, L),
    the most significant first (a limb's bits past ``len(ids)`` are dropped)."""
    W = nets.shape[1]
    for blk in numba.prange((W + _BLOCK - 1) // _BLOCK):
        _limbs_block(nets, ids, limbs, blk * _BLOCK, min(W, (blk + 1) * _BLOCK))


@jit()
def _limbs_block(nets, ids, limbs, lo, hi):  # pragma: no cover
    M, L = limbs.shape
    a = np.empty(64, dtype=np.uint64)
    for t in range(lo, hi, _TILE):
        for i in range(L):
            for w in range(t, min(t + _TILE, hi)):
                n = min(64, M - 64 * w)
                for c in range(n):
                    a[c] = limbs[64 * w + c, L - 1 - i]
                for c in range(n, 64):
                    a[c] = 0
                _transpose(a)
                for r in range(min(64, len(ids) - 64 * i)):
                    nets[ids[64 * i + r], w] = a[r]


@jit(parallel=True)
def swap_limbs(limbs, a, b, partner):  # pragma: no cover
    """Rows ``a[i]`` and ``b[i]`` of ``limbs`` (M, L) swapped for every pair i (all cells
    distinct, so the pairs are swapped on any threads at once), and zeroed for every cell
    c with ``partner[c]`` < 0: each cell then holds its partner's limbs, in place."""
    M, L = limbs.shape
    for i in numba.prange(len(a)):
        p, q = a[i], b[i]
        for j in range(L):
            limbs[p, j], limbs[q, j] = limbs[q, j], limbs[p, j]
    for blk in numba.prange((M + 4095) // 4096):
        for c in range(blk * 4096, min(M, (blk + 1) * 4096)):
            if partner[c] < 0:
                for j in range(L):
                    limbs[c, j] = 0
