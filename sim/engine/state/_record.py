"""The record of a run, loop by loop: alive cells, per-field counts and tallies of words.

:class:`HistoryBuilder` takes each loop's state words of the alive cells as a backend gives
them (:meth:`~cellsynth.sim.engine.CellBackend.words`: one integer a cell up to 64 bits,
64-bit limbs past) and keeps what docs/ensemble.md's "Histories" lists: the alive count,
``fields[k, v, s]`` and the tallies of state and policy words (:class:`~._history.Tally`).
How a loop's words are counted depends on B alone:

- B <= :data:`~._history.DENSE_BITS`: a histogram over every state word
  (:func:`count_words`);
- B <= 64: the alive words sorted once, the distinct ones and their counts read off;
- past 64 bits: the rows of limbs counted through hash tables
  (:func:`~._numbering.count_rows`).

The policy words, the fields and their success bits then follow from the distinct words
and their counts.
"""

from __future__ import annotations

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze

from .._execution import shares
from .._jit import jit, shared
from ..config._params import Params
from ._history import DENSE_BITS, History, Tally, tally_limbs, tally_words
from ._layout import WORD_BITS, StateLayout, States

__all__ = ["HistoryBuilder", "count_words"]

#: Cells per block of :func:`count_words` (each block counts into a table of its own).
_CELLS = 1 << 16
#: Distinct words a block of the field counts takes (they stay in a core's cache while
#: they are passed once a field).
_WORDS = 1 << 12


def count_words(words: np.ndarray, alive: np.ndarray, size: int) -> np.ndarray:
    """Alive cells per state word: ``words`` (M,) unsigned, below ``size``; ``alive`` (M,)
    bool. Returns (size,) int64. Blocks of cells on the run's threads.

    Compiled rather than ``np.bincount(words[alive], minlength=size)``: numpy copies the
    alive words and converts them to intp first, and its one table waits on its own last
    increment where most cells share a word, as a converged population does; here each
    block counts into four tables in turn.

    >>> count_words(np.array([1, 1, 3, 2], dtype=np.uint8), np.array([1, 1, 1, 0], bool), 4)
    array([0, 2, 0, 1])
    """
    blocks = max(1, -(-len(words) // _CELLS))
    tables = np.zeros((blocks, 4, size), dtype=np.int64)
    _count_words(words, alive, tables, shares(len(words), _CELLS))
    return tables.sum(axis=(0, 1))


@shared
def _count_words(words, alive, tables, parts):  # pragma: no cover
    blocks = len(tables)
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            lo = blk * _CELLS
            _count_block(words[lo:lo + _CELLS], alive[lo:lo + _CELLS], tables[blk])


@jit()
def _count_block(words, alive, table):  # pragma: no cover
    # Branch-free, four tables in turn (the unrolled loop's constant).
    quads = len(words) // 4
    for i in range(quads):
        for k in range(4):
            table[k, np.uint64(words[4 * i + k])] += np.int64(alive[4 * i + k])
    for c in range(4 * quads, len(words)):
        table[0, np.uint64(words[c])] += np.int64(alive[c])


class HistoryBuilder:
    """Collects a run's record loop by loop (see the module docstring)."""

    def __init__(self, compiled: CompiledMaze) -> None:
        self.compiled, self.layout = compiled, StateLayout(compiled)
        self.values = 1 << max(self.layout.widths, default=0)
        self._shifts = np.array(self.layout.shifts, dtype=np.int64)
        self._widths = np.array(self.layout.widths, dtype=np.int64)
        self._bits = max(1, -(-self.compiled.policy_bits // 8))
        self.alive: list[int] = []
        self.fields: list[np.ndarray] = []
        self.states: list[Tally] = []
        self.policies: list[Tally] = []

    def add_cells(self, words: np.ndarray, alive: np.ndarray) -> None:
        """Record the alive cells (``alive`` (M,) bool) whose state words are ``words``:
        (M,) unsigned up to 64 bits, (M, L) uint64 limbs past, the most significant first
        (as :meth:`~cellsynth.sim.engine.CellBackend.words` gives them)."""
        B = self.layout.B
        if B <= DENSE_BITS:
            self.add_dense(count_words(words, alive, 1 << B))
            return
        everyone = bool(alive.all())
        chosen = words if everyone else words[alive]
        if B <= WORD_BITS:
            ordered = np.sort(chosen.astype(np.uint64))
            distinct, counts = np.empty_like(ordered), np.empty(len(ordered), dtype=np.int64)
            n = _runs(ordered, np.ones(0, dtype=np.int64), distinct, counts)
            self.add_words(distinct[:n], counts[:n])
            return
        # count_rows overwrites its rows: every cell alive, the backend's own are a copy.
        self.add_limbs(chosen.copy() if everyone else chosen)

    def add(self, states: States, alive: np.ndarray) -> None:
        """Record the alive cells of ``states``."""
        lay = self.layout
        self.add_cells(lay.words(states, np.uint64) if lay.B <= WORD_BITS
                       else lay.limbs(states), alive)

    def add_dense(self, counts: np.ndarray) -> None:
        """Record a dense count vector over every state word (the count backend)."""
        occupied = np.flatnonzero(counts)
        self.add_words(occupied.astype(np.uint64), counts[occupied])

    def add_words(self, words: np.ndarray, counts: np.ndarray) -> None:
        """Record distinct state words (B <= 64, ascending) with their counts."""
        lay = self.layout
        words, counts = np.asarray(words, dtype=np.uint64), np.asarray(counts, dtype=np.int64)
        self.alive.append(int(counts.sum()))
        self.states.append(tally_words(words, counts, lay.key_bytes))
        policy = words >> np.uint64(lay.S)             # ascending too, as the words are
        policies, counted = np.empty_like(policy), np.empty(len(policy), dtype=np.int64)
        n = _runs(policy, counts, policies, counted)
        self.policies.append(tally_words(policies[:n], counted[:n], self._bits))
        self.fields.append(self._fields(words.reshape(-1, 1), counts))

    def add_limbs(self, rows: np.ndarray) -> None:
        """Record the alive cells' state words as limbs (n, L) uint64, the most
        significant first (overwritten)."""
        lay = self.layout
        self.alive.append(len(rows))
        policies = lay.policy_limbs(rows)
        self.policies.append(tally_limbs(policies, self._bits))
        self.fields.append(self._fields(rows, np.ones(0, dtype=np.int64)))
        self.states.append(tally_limbs(rows, lay.key_bytes))

    def _fields(self, rows: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """(I, V, 2): cells per field code and success bit, of words as rows of limbs (n,
        L), each counted ``counts`` times (empty: once)."""
        I, V, lay = self.layout.I, self.values, self.layout
        parts = max(1, min(-(-len(rows) // _WORDS), 4 * shares(len(rows), _WORDS)))
        tables = np.zeros((parts, I, 2 * V), dtype=np.int64)
        _field_counts(rows, counts, self._shifts, self._widths, lay.columns, lay.S, tables,
                      parts)
        return tables.sum(axis=0).reshape(I, V, 2)

    def build(self, params: Params, backend: str) -> History:
        return History(self.compiled, params, backend, np.array(self.alive, dtype=np.int64),
                       np.array(self.fields, dtype=np.int64), tuple(self.states),
                       tuple(self.policies))


@jit()
def _runs(ordered, weights, distinct, counts):  # pragma: no cover
    """The distinct values of ``ordered`` (ascending) into ``distinct`` and their counts,
    each element weighted by ``weights`` (empty: 1 each), into ``counts``; returns how
    many."""
    n = 0
    for i in range(len(ordered)):
        if i == 0 or ordered[i] != ordered[i - 1]:
            distinct[n] = ordered[i]
            counts[n] = 0
            n += 1
        counts[n - 1] += weights[i] if len(weights) else 1
    return n


@shared
def _field_counts(rows, counts, shifts, widths, columns, S, tables, parts):  # pragma: no cover
    """Share f of the words ``rows`` (n, L) into ``tables[f]`` (I, 2V), :data:`_WORDS` at
    a time: per field k, the count of 2·code + success bit (field k at bit ``shifts[k]``
    of the word, ``widths[k]`` bits; its success column ``columns[k]`` at bit S − 1 −
    column)."""
    n = len(rows)
    for f in numba.prange(parts):
        for lo in range(f * n // parts, (f + 1) * n // parts, _WORDS):
            hi = min((f + 1) * n // parts, lo + _WORDS)
            _field_block(rows[lo:hi], counts[lo:hi] if len(counts) else counts, shifts,
                         widths, columns, S, tables[f])


@jit()
def _field_block(rows, counts, shifts, widths, columns, S, table):  # pragma: no cover
    bins = np.empty(len(rows), dtype=np.int64)
    L = rows.shape[1]
    for k in range(len(shifts)):
        bit = S - 1 - columns[k]
        for i in range(len(rows)):
            code = _bits(rows, i, L, shifts[k], widths[k])
            bins[i] = 2 * code + _bits(rows, i, L, bit, 1)
        _count_bins(bins, counts, table[k])


@jit(inline=True)
def _bits(rows, i, L, at, width):  # pragma: no cover
    """Bits at..at + width − 1 (width < 64) of row i's word, limbs most significant first:
    bit p is bit p mod 64 of limb L − 1 − p // 64, and a field may straddle two limbs."""
    limb, offset = L - 1 - at // 64, np.uint64(at % 64)
    value = rows[i, limb] >> offset
    if offset + np.uint64(width) > np.uint64(64):
        value |= rows[i, limb - 1] << (np.uint64(64) - offset)
    return np.int64(value & ((np.uint64(1) << np.uint64(width)) - np.uint64(1)))


@jit()
def _count_bins(bins, weights, out):  # pragma: no cover
    # Into four tables in turn, summed into ``out``: consecutive words often share a code
    # (sorted words, a converged population), and one table would wait on its own last
    # increment. ``weights`` empty: one each.
    tables = np.zeros((4, len(out)), dtype=np.int64)
    quads = len(bins) // 4
    for i in range(quads):
        for j in range(4):
            tables[j, bins[4 * i + j]] += weights[4 * i + j] if len(weights) else 1
    for i in range(4 * quads, len(bins)):
        tables[0, bins[i]] += weights[i] if len(weights) else 1
    for j in range(4):
        for v in range(len(out)):
            out[v] += tables[j, v]
