"""The gate backend's compiled kernels: a plan's gates over lanes, and the ports' moves.

Every net is a row of lane words (:mod:`~cellsynth.sim.engine.state._lanes`): ``nets[n,
w]`` holds net n of the 64 cells of word w (nets 0 and 1 are the constants). The kernels:

- :func:`evaluate` runs a :class:`~._plans.GatePlan`'s gates in order over blocks of
  words, so that a block's rows stay in a core's cache while every gate is applied to
  them, blocks on the run's threads, with the clock edge (D rows into Q rows) in the same
  pass;
- :func:`pack_values` / :func:`unpack_values` move one integer per cell (a port's value)
  into and out of a port's rows, 64 cells a vector operation (:mod:`._planes`);
  :func:`pack_table` packs a short table's entries looked up per cell (the credit sets)
  by comparing the indices with each entry; :func:`unpack_columns` a register's fields at
  once; :func:`pack_columns` a boolean matrix column by column.

A kernel over one block of words starts no threads (an ensemble of up to 16 384 cells:
there a loop's cost is its calls). Every kernel's result is a function of its inputs
only, so any number of threads gives the same lanes bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

from ..._jit import jit
from ._planes import equal, plane, spread

__all__ = ["ONES", "PORT_BLOCK", "evaluate", "pack_values", "pack_words", "unpack_values",
           "pack_table", "pack_sets", "unpack_columns", "pack_columns", "drive_rows",
           "compared"]

#: A lane word with every cell's bit set (a row driven to 1, the constant-1 net).
ONES = np.uint64(0xFFFF_FFFF_FFFF_FFFF)

#: Words per block of the port kernels (their rows of a block stay in L1).
PORT_BLOCK = 256


@jit(inline=True)
def _gate(k, o, p, q, m):  # pragma: no cover
    """One gate of kind ``k`` (:data:`~._plans.GATE_CODES`) on row slices: ``o`` from
    inputs ``p``, ``q`` (and select ``m`` for MUX). The loops run from index 0, which
    numba knows to be non-negative, so that LLVM vectorizes them."""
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
def _evaluate_block(nets, plan, faults, lo, hi):  # pragma: no cover
    # Faulted nets forced on entry and after their gates (fault_of -1: none), in one loop
    # of the gates (every step kernel compiles this one into itself); then the clock
    # edge's copies, word by word (not a slice assignment: see _jit).
    for f in range(len(faults.nets)):
        _force(nets[faults.nets[f], lo:hi], faults.clear[f, lo:hi], faults.set[f, lo:hi])
    kind, a, b, s, y, fault_of = plan.kind, plan.a, plan.b, plan.s, plan.y, plan.fault_of
    for g in range(len(kind)):
        _gate(kind[g], nets[y[g], lo:hi], nets[a[g], lo:hi], nets[b[g], lo:hi],
              nets[s[g], lo:hi])
        f = fault_of[g]
        if f >= 0:
            _force(nets[y[g], lo:hi], faults.clear[f, lo:hi], faults.set[f, lo:hi])
    for f in range(len(plan.d)):
        q, d = plan.q[f], plan.d[f]
        for w in range(lo, hi):
            nets[q, w] = nets[d, w]


@jit(parallel=True)
def _evaluate_blocks(nets, plan, faults, block):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + block - 1) // block):
        lo = blk * block
        _evaluate_block(nets, plan, faults, lo, min(W, lo + block))


@jit()
def evaluate(nets, plan, faults, block):  # pragma: no cover
    """Every gate g of ``plan`` (a :class:`~._plans.GatePlan`: ``kind[g]`` on nets ``a[g]``,
    ``b[g]``, ``s[g]`` into ``y[g]``), block by block of ``block`` words, the blocks on the
    run's threads; a faulted net (:class:`~._plans.Faults`) forced on entry and after its
    gate; then the plan's clock edge, each block's D rows into its Q rows while the block
    is in cache.

    nets : (N, W) uint64, updated.
    """
    if nets.shape[1] <= block:
        _evaluate_block(nets, plan, faults, np.int64(0), nets.shape[1])
    else:
        _evaluate_blocks(nets, plan, faults, block)


@jit()
def pack_values(nets, ids, values, first):  # pragma: no cover
    """Rows ``ids[j]`` take bit first + j of one integer per cell: values (M,), any
    unsigned type, C-contiguous; a transpose, 64 cells a vector operation."""
    W = nets.shape[1]
    if W <= PORT_BLOCK:
        _pack_block(nets, ids, values, first, np.int64(0), W)
    else:
        _pack(nets, ids, values, first)


@jit(parallel=True)
def _pack(nets, ids, values, first):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + PORT_BLOCK - 1) // PORT_BLOCK):
        _pack_block(nets, ids, values, first, blk * PORT_BLOCK,
                    min(W, (blk + 1) * PORT_BLOCK))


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


def pack_words(nets: np.ndarray, ids: np.ndarray, words: np.ndarray) -> None:
    """Rows ``ids`` (bit 0 first) from one word per cell: (M,) unsigned, or (M, L) uint64
    limbs, the most significant first (rows 64i to 64i + 63 from limb L − 1 − i)."""
    if words.ndim == 1:
        pack_values(nets, ids, np.ascontiguousarray(words), 0)
        return
    L = words.shape[1]
    for i in range(-(-len(ids) // 64)):
        pack_values(nets, ids[64 * i:64 * (i + 1)],
                    np.ascontiguousarray(words[:, L - 1 - i]), 0)


@jit()
def unpack_values(nets, ids, out):  # pragma: no cover
    """Into ``out`` (M,), any unsigned type wide enough, C-contiguous: one integer per cell
    from rows ``ids`` (bit j from row ``ids[j]``); the transpose of :func:`pack_values`."""
    W = nets.shape[1]
    if W <= PORT_BLOCK:
        _unpack_block(nets, ids, out, np.int64(0), W)
    else:
        _unpack(nets, ids, out)


@jit(parallel=True)
def _unpack(nets, ids, out):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + PORT_BLOCK - 1) // PORT_BLOCK):
        _unpack_block(nets, ids, out, blk * PORT_BLOCK, min(W, (blk + 1) * PORT_BLOCK))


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


#: Entries up to which :func:`pack_table` compares every cell's index with each entry.
_COMPARED = 64


def compared(table: np.ndarray, index: np.ndarray) -> bool:
    """Whether :func:`pack_table` takes ``table`` and ``index``: a short table, unsigned
    indices."""
    return len(table) <= _COMPARED and index.dtype.kind == "u"


@jit()
def pack_table(nets, ids, table, index):  # pragma: no cover
    """Rows ``ids[j]`` take bit j of ``table[index[c]]`` for every cell c: index (M,)
    unsigned, table (K,) of at most 64 entries. Row j is the OR, over the entries whose
    value has bit j, of the cells whose index is that entry: one vector compare per entry
    and word, no look-up."""
    select = _selects(table, len(ids))
    W = nets.shape[1]
    if W <= PORT_BLOCK:
        _pack_table_block(nets, ids, select, index, 0, W)
    else:
        _pack_table(nets, ids, select, index)


@jit(parallel=True)
def _pack_table(nets, ids, select, index):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + PORT_BLOCK - 1) // PORT_BLOCK):
        _pack_table_block(nets, ids, select, index, blk * PORT_BLOCK,
                          min(W, (blk + 1) * PORT_BLOCK))


@jit()
def _selects(table, bits):  # pragma: no cover
    # Row j's entries (those whose value has bit j) as rows of a CSR: row j is the OR of
    # their hits, with no bit test per word.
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
def pack_sets(nets, clear, starts, members, index):  # pragma: no cover
    """Rows ``clear`` cleared, then for every cell c the rows ``members[starts[e]:starts[e +
    1]]`` of its set e = ``index[c]`` set in its lane: a table of many sets packed a cell
    at a time, each cell's few rows (the credit ports of a large maze's detection)."""
    W, M = nets.shape[1], len(index)
    for blk in numba.prange((W + PORT_BLOCK - 1) // PORT_BLOCK):
        for w in range(blk * PORT_BLOCK, min(W, (blk + 1) * PORT_BLOCK)):
            for r in range(len(clear)):
                nets[clear[r], w] = 0
            for c in range(64 * w, min(M, 64 * w + 64)):
                e = np.uint64(index[c])
                bit = np.uint64(1) << np.uint64(c & 63)
                for i in range(starts[e], starts[e + 1]):
                    nets[members[i], w] |= bit


@jit(parallel=True)
def unpack_columns(nets, ids, starts, out):  # pragma: no cover
    """Into ``out`` (M, K), column k one integer per cell from rows ``ids[starts[k]:
    starts[k + 1]]`` (bit j of the value from the j-th): a register's fields at once,
    block by block of words, so that the block's rows of ``out`` stay in cache while
    every column is written."""
    W = nets.shape[1]
    for blk in numba.prange((W + PORT_BLOCK - 1) // PORT_BLOCK):
        _unpack_columns_block(nets, ids, starts, out, blk * PORT_BLOCK,
                              min(W, (blk + 1) * PORT_BLOCK))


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


@jit()
def drive_rows(nets, clear, ones):  # pragma: no cover
    """Rows ``clear`` of ``nets`` cleared, then rows ``ones`` set."""
    W = nets.shape[1]
    if W <= PORT_BLOCK:
        _drive_block(nets, clear, ones, 0, W)
    else:
        _drive(nets, clear, ones)


@jit(parallel=True)
def _drive(nets, clear, ones):  # pragma: no cover
    W = nets.shape[1]
    for blk in numba.prange((W + PORT_BLOCK - 1) // PORT_BLOCK):
        _drive_block(nets, clear, ones, blk * PORT_BLOCK, min(W, (blk + 1) * PORT_BLOCK))


@jit()
def _drive_block(nets, clear, ones, lo, hi):  # pragma: no cover
    for i in range(len(clear)):
        nets[clear[i], lo:hi] = 0
    for i in range(len(ones)):
        nets[ones[i], lo:hi] = ONES
