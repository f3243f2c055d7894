"""Compiled kernels: the gate backend's netlist, ports and partner exchange, and the
harness's execution draws.

Every net is a row of lane words (:mod:`._lanes`): ``nets[n, w]`` holds net n of the
64 cells of word w. The kernels are numba functions (a well-kept wheel that compiles
at import time with LLVM, so users need no C compiler):

- :func:`evaluate` runs the gates in evaluation order over blocks of
  :data:`BLOCK_WORDS` words, so that a block's rows stay in the core's cache while
  every gate is applied to them, and blocks run on several threads (``prange``);
- :func:`pack_values` / :func:`unpack_values` move integers per cell (a port's value)
  into and out of a port's rows: for byte values eight cells at a time (a table spreads
  a row's byte over eight cells' bytes; a multiply gathers eight bytes' bit j into a
  byte), else cell by cell; :func:`pack_lookup` packs a table's entries looked up per
  cell (the credit sets), :func:`pack_columns` a boolean matrix column by column;
- :func:`exchange_words` gives every cell its partner's ``tx`` word, and ``rx_valid`` and
  ``listen`` as flags (then packed into rows); for ports too wide for a word,
  :func:`exchange` fills the ``rx_*`` rows from the partners' ``tx_*`` rows for a set
  of pairs, with ``rx_valid`` and ``listen``: each word gathers its cells' partners'
  bits, so no two threads write one word;

Every kernel's result is a function of its inputs only, so any number of threads gives
the same lanes bit for bit (numba's ``set_num_threads`` chooses how many).
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit

__all__ = ["GATE_CODES", "BLOCK_WORDS", "evaluate", "evaluate_repeatedly", "pack_values",
           "unpack_values", "pack_columns", "pack_lookup", "exchange", "exchange_words",
           "partners"]

_ONES = np.uint64(0xFFFF_FFFF_FFFF_FFFF)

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
def evaluate(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, block):  # pragma: no cover
    """Every gate g (``kind[g]`` on nets ``a[g]``, ``b[g]``, ``s[g]`` into ``y[g]``), block by
    block of ``block`` words, the blocks on several threads; a faulted net is forced on
    entry (``faulted``) and after its gate (``fault_of[g]`` >= 0 names its row of
    ``clear``/``set_``)."""
    W = nets.shape[1]
    blocks = (W + block - 1) // block
    for blk in numba.prange(blocks):
        lo = blk * block
        if len(faulted):
            _gates_faulted(nets, kind, a, b, s, y, faulted, fault_of, clear, set_, lo,
                           min(W, lo + block))
        else:
            _gates(nets, kind, a, b, s, y, lo, min(W, lo + block))


@jit()
def evaluate_repeatedly(nets, kind, a, b, s, y, repeats, block):  # pragma: no cover
    """:func:`evaluate`, block by block on one thread, ``repeats`` times, with no fault:
    the benchmark's kernel figure (on one block: the kernel's cache-resident ceiling)."""
    W = nets.shape[1]
    for _ in range(repeats):
        for lo in range(0, W, block):
            _gates(nets, kind, a, b, s, y, lo, min(W, lo + block))


@jit(parallel=True)
def _pack_values(nets, ids, values):  # pragma: no cover
    """Rows ``ids`` (bit j of the port first) from one integer per cell, ``values`` (M,).

    A transpose per word: its 64 cells' values are read once, then each row is gathered
    from them (a loop over the 64 lanes that LLVM vectorizes); threads take blocks of
    words, each with its own scratch row."""
    W, M = nets.shape[1], len(values)
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        v = np.zeros(64, dtype=np.uint64)
        for w in range(blk * BLOCK_WORDS, min(W, (blk + 1) * BLOCK_WORDS)):
            n = min(64, M - 64 * w)
            for c in range(n):
                v[c] = values[64 * w + c]
            for c in range(n, 64):
                v[c] = 0
            for j in range(len(ids)):
                acc = np.uint64(0)
                for c in range(64):
                    acc |= ((v[c] >> np.uint64(j)) & np.uint64(1)) << np.uint64(c)
                nets[ids[j], w] = acc


@jit(parallel=True)
def _unpack_values(nets, ids, out):  # pragma: no cover
    """Into ``out`` (cells,), any integer type wide enough: one integer per cell from rows
    ``ids`` (bit j of the port first); the transpose of :func:`pack_values`."""
    W, M = nets.shape[1], len(out)
    for blk in numba.prange((W + BLOCK_WORDS - 1) // BLOCK_WORDS):
        acc = np.zeros(64, dtype=np.uint64)
        for w in range(blk * BLOCK_WORDS, min(W, (blk + 1) * BLOCK_WORDS)):
            for c in range(64):
                acc[c] = 0
            for j in range(len(ids)):
                row = nets[ids[j], w]
                for c in range(64):
                    acc[c] |= ((row >> np.uint64(c)) & np.uint64(1)) << np.uint64(j)
            for c in range(min(64, M - 64 * w)):
                out[64 * w + c] = acc[c]


#: Byte b spread over eight bytes: byte k of ``_SPREAD[b]`` is bit k of b.
_SPREAD = np.array([sum(((b >> k) & 1) << (8 * k) for k in range(8)) for b in range(256)],
                   dtype=np.uint64)
_LSB = np.uint64(0x0101_0101_0101_0101)
_NO_TABLE = np.zeros(1, dtype=np.uint8)
#: Multiplying eight 0/1 bytes by this gathers byte k's bit into bit 56 + k (no two
#: partial products meet, so nothing carries).
_GATHER = np.uint64(0x0102_0408_1020_4080)


@jit(parallel=True)
def _pack_bytes(nets, ids, groups, table, lookup, cells):  # pragma: no cover
    """:func:`pack_values` for byte values, eight cells (``groups[g]``: cells 8g..8g+7 as
    the bytes of a uint64) at a time: row j's byte g gathers bit j of the eight bytes. With
    ``lookup`` the bytes are indices and ``table[index]`` is packed instead; lanes past
    ``cells`` stay 0 either way."""
    W, G = nets.shape[1], len(groups)
    for w in numba.prange(W):
        rows = np.zeros(8, dtype=np.uint64)
        for g in range(8 * w, min(G, 8 * w + 8)):
            v = groups[g]
            if lookup:
                v = np.uint64(0)
                for k in range(8):
                    index = (groups[g] >> np.uint64(8 * k)) & np.uint64(0xFF)
                    v |= np.uint64(table[index]) << np.uint64(8 * k)
            for j in range(len(ids)):
                t = (v >> np.uint64(j)) & _LSB
                rows[j] |= ((t * _GATHER) >> np.uint64(56)) << np.uint64(8 * (g - 8 * w))
        live = cells - 64 * w
        keep = _ONES if live >= 64 else (np.uint64(1) << np.uint64(live)) - np.uint64(1)
        for j in range(len(ids)):
            nets[ids[j], w] = rows[j] & keep


@jit(parallel=True)
def _unpack_bytes(nets, ids, groups, spread):  # pragma: no cover
    """:func:`unpack_values` into byte values, eight cells at a time: bit j of byte g of
    row j spread over the eight cells' bytes (``spread``, a table of 256 words)."""
    W, G = nets.shape[1], len(groups)
    for w in numba.prange(W):
        for g in range(8 * w, min(G, 8 * w + 8)):
            acc = np.uint64(0)
            shift = np.uint64(8 * (g - 8 * w))
            for j in range(len(ids)):
                acc |= spread[(nets[ids[j], w] >> shift) & np.uint64(0xFF)] << np.uint64(j)
            groups[g] = acc


def pack_values(nets: np.ndarray, ids: np.ndarray, values: np.ndarray) -> None:
    """Rows ``ids`` (bit j of the port first) from one integer per cell, ``values`` (M,):
    a transpose in compiled code, by eight-cell groups for bytes (at most 8 rows)."""
    if values.dtype == np.uint8 and len(ids) <= 8:
        _pack_bytes(nets, ids, _groups(values), _NO_TABLE, False, len(values))
    else:
        _pack_values(nets, ids, values)


def pack_lookup(nets: np.ndarray, ids: np.ndarray, table: np.ndarray,
                index: np.ndarray) -> None:
    """:func:`pack_values` of ``table[index]``, the look-up done while packing (byte
    values and indices) or compiled apart."""
    if table.dtype == np.uint8 and index.dtype == np.uint8 and len(ids) <= 8:
        _pack_bytes(nets, ids, _groups(index), table, True, len(index))
        return
    values = np.empty(len(index), dtype=table.dtype)
    _take(values, table, index)
    pack_values(nets, ids, values)


@jit(parallel=True)
def _take(out, table, index):  # pragma: no cover
    for c in numba.prange(len(out)):
        out[c] = table[index[c]]


def unpack_values(nets: np.ndarray, ids: np.ndarray, out: np.ndarray) -> None:
    """Into ``out`` (cells,), any integer type wide enough: one integer per cell from rows
    ``ids`` (bit j of the port first); the transpose of :func:`pack_values`."""
    if out.dtype == np.uint8 and len(ids) <= 8 and out.flags.c_contiguous:
        if len(out) % 8 == 0:
            _unpack_bytes(nets, ids, out.view(np.uint64), _SPREAD)
            return
        padded = np.empty(-(-len(out) // 8) * 8, dtype=np.uint8)
        _unpack_bytes(nets, ids, padded.view(np.uint64), _SPREAD)
        out[:] = padded[:len(out)]
    else:
        _unpack_values(nets, ids, out)


def _groups(values: np.ndarray) -> np.ndarray:
    """Byte values as uint64 words of eight (zero-padded)."""
    if len(values) % 8 == 0 and values.flags.c_contiguous:
        return values.view(np.uint64)
    padded = np.zeros(-(-len(values) // 8) * 8, dtype=np.uint8)
    padded[:len(values)] = values
    return padded.view(np.uint64)


@jit(parallel=True)
def exchange_words(tx, a, b, listen_a, rx, flags):  # pragma: no cover
    """For pairs ``a[i]``, ``b[i]`` (all distinct): each cell's ``rx`` word is its partner's
    ``tx`` word, and its ``flags`` are 1 (``rx_valid``) plus 2 for the listener (both
    zero for cells that meet no one). One pass over the pairs, on several threads: every
    cell is written by its one pair only, so any number of threads writes the same."""
    for i in numba.prange(len(a)):
        x, y = a[i], b[i]
        rx[x], rx[y] = tx[y], tx[x]
        hear = np.uint8(listen_a[i])               # branch-free: the coin is unpredictable
        flags[x], flags[y] = np.uint8(1) | (hear << 1), np.uint8(3) ^ (hear << 1)


@jit(parallel=True)
def pack_columns(nets, ids, matrix):  # pragma: no cover
    """Row ``ids[j]`` from column j of a (M, n) boolean matrix."""
    W, M = nets.shape[1], matrix.shape[0]
    for w in numba.prange(W):
        for j in range(len(ids)):
            acc = np.uint64(0)
            for c in range(min(64, M - 64 * w)):
                if matrix[64 * w + c, j]:
                    acc |= np.uint64(1) << np.uint64(c)
            nets[ids[j], w] = acc


@jit(parallel=True)
def exchange(nets, tx, rx, valid, listen_net, partner, listen):  # pragma: no cover
    """For every cell with ``partner[cell]`` >= 0: rows ``rx[j]`` get the partner's bit of
    row ``tx[j]``, ``valid`` is set and ``listen_net`` is ``listen[cell]``; other cells 0."""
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
