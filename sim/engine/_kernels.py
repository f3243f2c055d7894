"""Compiled kernels: the gate backend's netlist, ports and partner exchange, and the
harness's execution draws.

Every net is a row of lane words (:mod:`._lanes`): ``nets[n, w]`` holds net n of the
64 cells of word w. The kernels are numba functions (a well-kept wheel that compiles
at import time with LLVM, so users need no C compiler):

- :func:`evaluate` runs the gates in evaluation order over blocks of
  :data:`BLOCK_WORDS` words, so that a block's rows stay in the core's cache while
  every gate is applied to them, and blocks run on several threads (``prange``), with
  the clock edge (D rows into Q rows) in the same pass;
- :func:`pack_values` / :func:`unpack_values` move integers per cell (a port's value)
  into and out of a port's rows, 64 cells a vector operation (:mod:`._planes`: a row's
  word is one vector compare of 64 values); :func:`pack_lookup` packs a table's entries
  looked up per cell (the credit sets) by comparing the indices with each entry,
  :func:`pack_columns` a boolean matrix column by column;
- the encounter's exchange is :mod:`._exchange`'s.

Every kernel's result is a function of its inputs only, so any number of threads gives
the same lanes bit for bit (numba's ``set_num_threads`` chooses how many).
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit
from ._planes import equal, plane, spread

__all__ = ["GATE_CODES", "BLOCK_WORDS", "evaluate", "evaluate_any", "evaluate_repeatedly",
           "evaluate_each",
           "pack_values", "pack_any", "pack_from_any", "unpack_values", "unpack_any",
           "pack_columns", "unpack_columns",
           "pack_lookup", "compared", "pack_table_any", "zero_rows", "drive_rows", "ONES"]

#: A lane word with every cell's bit set (a row driven to 1, the constant-1 net).
ONES = np.uint64(0xFFFF_FFFF_FFFF_FFFF)

#: Gate kinds by their code in the compiled plan.
GATE_CODES = {"NOT": 0, "AND": 1, "NAND": 2, "OR": 3, "NOR": 4, "XOR": 5, "XNOR": 6,
              "ANDNOT": 7, "ORNOT": 8, "MUX": 9}

#: Words per block: 256 words are 16 384 cells, 2 KiB a net, so the nets of a cell of a
#: few hundred gates stay in a core's L2 cache while the block is evaluated.
BLOCK_WORDS = 256


@jit(inline=True)
def _gate(k, o, p, q, m):  # pragma: no cover
    """One gate of kind ``k`` on row slices: ``o`` from inputs ``p``, ``q`` (and select ``m``
    for MUX). The loops run from index 0, which numba knows to be non-negative, so LLVM
    vectorizes them (with the words' absolute index it would keep a negative-index check
    per access)."""
    n = len(o)
    if k == 0:
        for w in range(n):
            o[w] = ~p[w]
    elif k == 1:
        for w in range(n):
            o[w] = p[w] & q[w]
    elif k == 2:
        for w in range(n):
            o[w] = ~(p[w] & q[w])
    elif k == 3:
        for w in range(n):
            o[w] = p[w] | q[w]
    elif k == 4:
        for w in range(n):
            o[w] = ~(p[w] | q[w])
    elif k == 5:
        for w in range(n):
            o[w] = p[w] ^ q[w]
    elif k == 6:
        for w in range(n):
            o[w] = ~(p[w] ^ q[w])
    elif k == 7:
        for w in range(n):
            o[w] = p[w] & ~q[w]
    elif k == 8:
        for w in range(n):
            o[w] = p[w] | ~q[w]
    else:                                   # MUX: s ? b : a
        for w in range(n):
            o[w] = p[w] ^ ((p[w] ^ q[w]) & m[w])


@jit(inline=True)
def _force(row, clear, set_):  # pragma: no cover
    """A faulted net's row held: its stuck-at-0 lanes cleared, its stuck-at-1 lanes set."""
    for w in range(len(row)):
        row[w] = (row[w] & clear[w]) | set_[w]


@jit()
def _gates(nets, kind, a, b, s, y, lo, hi):  # pragma: no cover
    """Every gate on words lo..hi−1 (see :func:`evaluate`); faults take
    :func:`_gates_faulted`, so that this loop carries nothing else."""
    for g in range(len(kind)):
        _gate(kind[g], nets[y[g], lo:hi], nets[a[g], lo:hi], nets[b[g], lo:hi],
              nets[s[g], lo:hi])


@jit()
def _gates_faulted(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, lo,
                   hi):  # pragma: no cover
    """:func:`_gates` with faulted nets forced on entry and after their gates."""
    for f in range(len(faulted)):
        _force(nets[faulted[f], lo:hi], clear[f, lo:hi], set_[f, lo:hi])
    for g in range(len(kind)):
        _gate(kind[g], nets[y[g], lo:hi], nets[a[g], lo:hi], nets[b[g], lo:hi],
              nets[s[g], lo:hi])
        f = fault_of[g]
        if f >= 0:
            _force(nets[y[g], lo:hi], clear[f, lo:hi], set_[f, lo:hi])


@jit(parallel=True)
def evaluate(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, d, q,
             block):  # pragma: no cover
    """Every gate g (``kind[g]`` on nets ``a[g]``, ``b[g]``, ``s[g]`` into ``y[g]``), block by
    block of ``block`` words, the blocks on several threads; a faulted net is forced on
    entry (``faulted``) and after its gate (``fault_of[g]`` >= 0 names its row of
    ``clear``/``set_``). Then, with flip-flops given (D nets ``d``, Q nets ``q``; none with
    faults, whose clock edge forces them after), a clock edge: each block's D rows into
    its Q rows while the block is in cache."""
    W = nets.shape[1]
    blocks = (W + block - 1) // block
    for blk in numba.prange(blocks):
        lo = blk * block
        _evaluate_block(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, d, q, lo,
                        min(W, lo + block))


@jit()
def _evaluate_block(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, d, q, lo,
                    hi):  # pragma: no cover
    if len(faulted):
        _gates_faulted(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, lo, hi)
    else:
        _gates(nets, kind, a, b, s, y, lo, hi)
    for f in range(len(d)):
        nets[q[f], lo:hi] = nets[d[f], lo:hi]


# One block of words needs no threads: these take a kernel's block function straight
# where there is one (an ensemble of up to 16 384 cells), else the kernel, whose threads
# cost about a microsecond to start; on a small ensemble a loop's cost is such calls.

@jit()
def evaluate_any(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, d, q,
                 block):  # pragma: no cover
    """:func:`evaluate`, with no threads started for one block."""
    if nets.shape[1] <= block:
        _evaluate_block(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, d, q, 0,
                        nets.shape[1])
    else:
        evaluate(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, d, q, block)


@jit()
def pack_any(nets, ids, values):  # pragma: no cover
    """:func:`pack_values`' kernel, with no threads started for one block."""
    pack_from_any(nets, ids, values, 0)


@jit()
def pack_from_any(nets, ids, values, first):  # pragma: no cover
    """:func:`pack_any` of ``values``' bits from bit ``first`` up: row ``ids[j]`` takes
    bit first + j (the exchange's rx words, the high halves of paired words,
    :func:`~._exchange.exchange_paired`)."""
    if nets.shape[1] <= BLOCK_WORDS:
        _pack_block(nets, ids, values, first, 0, nets.shape[1])
    else:
        _pack(nets, ids, values, first)


@jit()
def unpack_any(nets, ids, out):  # pragma: no cover
    """:func:`unpack_values`' kernel, with no threads started for one block."""
    if nets.shape[1] <= BLOCK_WORDS:
        _unpack_block(nets, ids, out, 0, nets.shape[1])
    else:
        _unpack(nets, ids, out)


@jit()
def pack_table_any(nets, ids, table, index):  # pragma: no cover
    """:func:`pack_lookup`'s comparisons, with no threads started for one block."""
    if nets.shape[1] <= BLOCK_WORDS:
        _pack_table_block(nets, ids, _selects(table, len(ids)), index, 0, nets.shape[1])
    else:
        _pack_table(nets, ids, table, index)


@jit()
def evaluate_repeatedly(nets, kind, a, b, s, y, repeats, block):  # pragma: no cover
    """:func:`evaluate`, block by block on one thread, ``repeats`` times, with no fault
    and no clock: the benchmark's kernel figure (on one block: the kernel's
    cache-resident ceiling)."""
    W = nets.shape[1]
    for _ in range(repeats):
        for lo in range(0, W, block):
            _gates(nets, kind, a, b, s, y, lo, min(W, lo + block))


@jit(parallel=True)
def evaluate_each(nets, kind, a, b, s, y, repeats):  # pragma: no cover
    """:func:`evaluate_repeatedly` on each of the (T, nets, words) rows ``nets[t]`` at once,
    one a thread (no fault, no clock): with one block each, the kernel's cache-resident
    ceiling on T threads, the benchmark's measure of how the cores scale."""
    for t in numba.prange(nets.shape[0]):
        for _ in range(repeats):
            _gates(nets[t], kind, a, b, s, y, 0, nets.shape[2])


@jit(parallel=True)
def _pack(nets, ids, values, first):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        _pack_block(nets, ids, values, first, blk * BLOCK_WORDS,
                    min(W, (blk + 1) * BLOCK_WORDS))


@jit()
def _pack_block(nets, ids, values, first, lo, hi):  # pragma: no cover
    full = len(values) // 64                      # words whose 64 cells all exist
    for w in range(lo, min(hi, full)):
        for j in range(len(ids)):
            nets[ids[j], w] = plane(values, w, first + j)
    for w in range(max(lo, full), hi):            # the tail word, cell by cell
        for j in range(len(ids)):
            acc = np.uint64(0)
            for c in range(len(values) - 64 * w):
                bit = (np.uint64(values[64 * w + c]) >> np.uint64(first + j)) & np.uint64(1)
                acc |= bit << np.uint64(c)
            nets[ids[j], w] = acc


@jit(parallel=True)
def _pack_table(nets, ids, table, index):  # pragma: no cover
    W = nets.shape[1]
    select = _selects(table, len(ids))
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        _pack_table_block(nets, ids, select, index, blk * BLOCK_WORDS,
                          min(W, (blk + 1) * BLOCK_WORDS))


@jit()
def _selects(table, bits):  # pragma: no cover
    # Row j's entries, the entries e whose value has bit j, as rows of a CSR: row j is
    # the OR of their hits, with no bit test per word (and no AND of the entries that
    # lack the bit: a credit set has a few of a maze's many bits).
    starts = np.zeros(bits + 1, dtype=np.int64)
    for j in range(bits):
        for e in range(len(table)):
            starts[j + 1] += (table[e] >> j) & 1
    starts = np.cumsum(starts)
    entries = np.empty(starts[-1], dtype=np.int64)
    at = 0
    for j in range(bits):
        for e in range(len(table)):
            if (table[e] >> j) & 1:
                entries[at] = e
                at += 1
    return starts, entries, len(table)


@jit()
def _pack_table_block(nets, ids, select, index, lo, hi):  # pragma: no cover
    # Row j is the OR, over the entries e whose value has bit j, of the cells whose index
    # is e: one vector compare per entry and word.
    starts, entries, K = select
    full = len(index) // 64
    hits = np.empty(K, dtype=np.uint64)
    for w in range(lo, min(hi, full)):
        for e in range(K):
            hits[e] = equal(index, w, e)
        _select_rows(nets, ids, starts, entries, hits, w)
    for w in range(max(lo, full), hi):            # the tail word, cell by cell
        for e in range(K):
            hits[e] = 0
            for c in range(len(index) - 64 * w):
                hits[e] |= np.uint64(index[64 * w + c] == e) << np.uint64(c)
        _select_rows(nets, ids, starts, entries, hits, w)


@jit(inline=True)
def _select_rows(nets, ids, starts, entries, hits, w):  # pragma: no cover
    for j in range(len(ids)):
        row = np.uint64(0)
        for i in range(starts[j], starts[j + 1]):
            row |= hits[entries[i]]
        nets[ids[j], w] = row


@jit(parallel=True)
def _unpack(nets, ids, out):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        _unpack_block(nets, ids, out, blk * BLOCK_WORDS, min(W, (blk + 1) * BLOCK_WORDS))


@jit()
def _unpack_block(nets, ids, out, lo, hi):  # pragma: no cover
    full = len(out) // 64
    for w in range(lo, min(hi, full)):
        out[64 * w:64 * w + 64] = 0
        for j in range(len(ids)):
            spread(out, w, nets[ids[j], w], j)
    for w in range(max(lo, full), hi):
        for c in range(len(out) - 64 * w):
            acc = np.uint64(0)
            for j in range(len(ids)):
                acc |= ((nets[ids[j], w] >> np.uint64(c)) & np.uint64(1)) << np.uint64(j)
            out[64 * w + c] = acc


@jit(parallel=True)
def unpack_columns(nets, ids, starts, out):  # pragma: no cover
    """Into ``out`` (M, K), column k one integer per cell from rows
    ``ids[starts[k]:starts[k + 1]]`` (bit j of the value from the j-th): a register's
    fields at once, block by block of words on several threads, so that the block's rows
    of ``out`` stay in cache while every column is written (column by column over the
    whole ensemble, each would pass all of ``out``)."""
    W = nets.shape[1]
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        _unpack_columns_block(nets, ids, starts, out, blk * BLOCK_WORDS,
                              min(W, (blk + 1) * BLOCK_WORDS))


@jit()
def _unpack_columns_block(nets, ids, starts, out, lo, hi):  # pragma: no cover
    M = out.shape[0]
    values = np.zeros(64, dtype=out.dtype)
    for w in range(lo, hi):
        n = min(64, M - 64 * w)
        for k in range(out.shape[1]):
            values[:] = 0
            if n == 64:
                for j in range(starts[k + 1] - starts[k]):
                    spread(values, 0, nets[ids[starts[k] + j], w], j)
            else:                                     # the tail word, cell by cell
                for j in range(starts[k + 1] - starts[k]):
                    word = nets[ids[starts[k] + j], w]
                    for c in range(n):
                        values[c] |= ((word >> np.uint64(c)) & np.uint64(1)) << j
            for c in range(n):
                out[64 * w + c, k] = values[c]


#: Entries up to which :func:`pack_lookup` compares every cell's index with each entry.
_COMPARED = 64


def pack_values(nets: np.ndarray, ids: np.ndarray, values: np.ndarray) -> None:
    """Rows ``ids`` (bit j of the port first) from one integer per cell, ``values`` (M,),
    any integer type: a transpose in compiled code, 64 cells a vector operation
    (:mod:`._planes`)."""
    pack_any(nets, ids, np.ascontiguousarray(values))


def pack_words(nets: np.ndarray, ids: np.ndarray, words: np.ndarray) -> None:
    """:func:`pack_values` of one integer per cell (M,), or of words given as limbs (M, L),
    the most significant first (past 64 bits): rows 64i to 64i + 63 from limb L − 1 − i,
    each 64 rows one pass; the top rows take their word's or limb's low bits."""
    if words.ndim == 1:
        pack_values(nets, ids, words)
        return
    L = words.shape[1]
    for i in range(-(-len(ids) // 64)):
        pack_values(nets, ids[64 * i:64 * (i + 1)], words[:, L - 1 - i])


def pack_lookup(nets: np.ndarray, ids: np.ndarray, table: np.ndarray,
                index: np.ndarray) -> None:
    """:func:`pack_values` of ``table[index]``: for a short table, every row straight from
    comparisons of the indices with each entry; else looked up first."""
    index = np.ascontiguousarray(index)
    if compared(table, index):
        pack_table_any(nets, ids, np.ascontiguousarray(table), index)
        return
    pack_values(nets, ids, np.take(table, index))


def compared(table: np.ndarray, index: np.ndarray) -> bool:
    """Whether :func:`pack_lookup` packs ``table[index]`` by comparing the indices with
    each entry (:func:`pack_table_any`): a short table, unsigned indices."""
    return len(table) <= _COMPARED and index.dtype.kind == "u"


def unpack_values(nets: np.ndarray, ids: np.ndarray, out: np.ndarray) -> None:
    """Into ``out`` (cells,), any integer type wide enough: one integer per cell from rows
    ``ids`` (bit j of the port first); the transpose of :func:`pack_values`."""
    if out.flags.c_contiguous:
        unpack_any(nets, ids, out)
        return
    values = np.empty(len(out), dtype=out.dtype)
    unpack_any(nets, ids, values)
    out[:] = values


@jit()
def zero_rows(nets, ids):  # pragma: no cover
    """Rows ``ids`` of ``nets`` cleared (a call costs less than numpy's indexed assignment
    on a small ensemble, where a loop clears a few rows many times)."""
    drive_rows(nets, ids, ids[:0])


@jit()
def drive_rows(nets, clear, ones):  # pragma: no cover
    """Rows ``clear`` of ``nets`` cleared, then rows ``ones`` set: a block of words at a
    time on several threads past one block (on one thread, a loop's drives were a tenth
    of a millisecond at 10^6 cells that two threads did not share)."""
    if nets.shape[1] <= BLOCK_WORDS:
        _drive_block(nets, clear, ones, 0, nets.shape[1])
    else:
        _drive(nets, clear, ones)


@jit(parallel=True)
def _drive(nets, clear, ones):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        _drive_block(nets, clear, ones, blk * BLOCK_WORDS, min(W, (blk + 1) * BLOCK_WORDS))


@jit()
def _drive_block(nets, clear, ones, lo, hi):  # pragma: no cover
    for i in range(len(clear)):
        nets[clear[i], lo:hi] = 0
    for i in range(len(ones)):
        nets[ones[i], lo:hi] = ONES


@jit(parallel=True)
def pack_columns(nets, ids, matrix):  # pragma: no cover
    """Row ``ids[j]`` from column j of a (M, n) boolean matrix."""
    W, M = nets.shape[1], matrix.shape[0]
    for w in numba.prange(W):
        for j in range(len(ids)):
            acc = np.uint64(0)
            for c in range(min(64, M - 64 * w)):      # branch-free: the bits are random
                acc |= np.uint64(matrix[64 * w + c, j]) << np.uint64(c)
            nets[ids[j], w] = acc
