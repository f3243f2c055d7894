"""The record of a run, loop by loop: alive cells, per-field counts and tallies of words.

:class:`HistoryBuilder` takes each loop's state words of the alive cells as a backend gives
them (:meth:`~cellsynth.sim.engine.CellBackend.words`: one integer a cell up to 64 bits,
bit planes past) and keeps what docs/ensemble.md's "Histories" lists: the alive count,
``fields[k, v, s]`` and the tallies of state and policy words (:class:`~._history.Tally`).
How a loop's words are counted depends on B alone:

- B <= :data:`~._history.DENSE_BITS`: a histogram over every state word
  (:func:`count_words`);
- B <= 64: the alive words sorted once, the distinct ones and their counts read off;
- past 64 bits (the words as bit planes): the per-field counts by popcounts over the
  planes, and the words, transposed into limbs, sorted once (:func:`~._history.tally_rows`).

Up to 64 bits the policy words, the fields and their success bits follow from the
distinct words and their counts.
"""

from __future__ import annotations

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze

from .._execution import shares
from .._jit import jit, popcount, shared
from ..config._params import Params
from ._history import DENSE_BITS, History, Tally, tally_rows, tally_words
from ._lanes import pack
from ._layout import WORD_BITS, StateLayout, States
from ._transpose import rows_to_limbs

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
        self.steps: list[int] = []
        self.mean_loops: list[float] = []
        self._limbs = np.empty((0, 0), dtype=np.uint64)

    def add_cells(self, words: np.ndarray, alive: np.ndarray) -> None:
        """Record the alive cells (``alive`` (M,) bool) whose state words are ``words`` as
        :meth:`~cellsynth.sim.engine.CellBackend.words` gives them: (M,) unsigned up to 64
        bits, (B, ⌈M/64⌉) bit planes past."""
        B = self.layout.B
        if B <= DENSE_BITS:
            self.add_dense(count_words(words, alive, 1 << B))
            return
        if B > WORD_BITS:
            self.add_planes(words, alive)
            return
        # One copy at most (the alive cells' words), sorted in place.
        ordered = (words if alive.all() else words[alive]).astype(np.uint64, copy=True)
        ordered.sort()
        distinct, counts = np.empty_like(ordered), np.empty(len(ordered), dtype=np.int64)
        n = _runs(ordered, np.ones(0, dtype=np.int64), distinct, counts)
        self.add_words(distinct[:n], counts[:n])

    def add(self, states: States, alive: np.ndarray) -> None:
        """Record the alive cells of ``states``."""
        lay = self.layout
        self.add_cells(lay.words(states, np.uint64) if lay.B <= WORD_BITS
                       else lay.planes(states), alive)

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

    def add_planes(self, planes: np.ndarray, alive: np.ndarray) -> None:
        """Record the alive cells (``alive`` (M,) bool) whose state words are the bit planes
        ``planes`` (B, ⌈M/64⌉), row j bit j of every cell's word: the fields counted over
        the planes, the words transposed into limbs and sorted once for both tallies."""
        lay, M = self.layout, len(alive)
        present = pack(alive[None, :], M)[0]
        success = (lay.S - 1 - lay.columns).astype(np.int64)
        if lay.t > 1:          # a timer's field is set where any of its planes is: one more
            ors = np.bitwise_or.reduce(planes[:lay.S].reshape(lay.F, lay.t, -1), axis=1)
            planes = np.concatenate([planes, ors])          # plane a field, the lowest last
            success = (lay.B + lay.F - 1 - lay.columns).astype(np.int64)
        out = np.zeros((lay.I, 2 * self.values), dtype=np.int64)
        _planes_fields(planes, present, self._shifts, self._widths, success, out,
                       shares(lay.I * planes.shape[1], _WORDS))
        limbs = self._scratch(M, -(-lay.B // 64))
        rows_to_limbs(planes, np.arange(lay.B, dtype=np.int64), limbs)
        if not alive.all():
            limbs = limbs[alive]
        states, policies = tally_rows(limbs, lay.key_bytes, lay.S, self._bits)
        self.alive.append(len(limbs))
        self.fields.append(out.reshape(lay.I, self.values, 2))
        self.states.append(states)
        self.policies.append(policies)

    def _scratch(self, cells: int, limbs: int) -> np.ndarray:
        """A (cells, limbs) uint64 array kept from loop to loop (the words' limbs): a fresh
        array of megabytes each loop would cost its pages' first touch every time."""
        if self._limbs.shape != (cells, limbs):
            self._limbs = np.empty((cells, limbs), dtype=np.uint64)
        return self._limbs

    def _fields(self, rows: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """(I, V, 2): cells per field code and success bit, of words as rows of limbs (n,
        L), each counted ``counts`` times (empty: once)."""
        I, V, lay = self.layout.I, self.values, self.layout
        parts = max(1, min(-(-len(rows) // _WORDS), 4 * shares(len(rows), _WORDS)))
        tables = np.zeros((parts, I, 2 * V), dtype=np.int64)
        # Each field's success field: its lowest bit in the word, and its bits.
        at = ((lay.F - 1 - lay.columns) * lay.t).astype(np.int64)
        _field_counts(rows, counts, self._shifts, self._widths, at, lay.t, tables, parts)
        return tables.sum(axis=0).reshape(I, V, 2)

    def mark(self, step: int, mean_loops: float) -> None:
        """The step of the record just added and its alive cells' mean loops completed
        (transit physics: a loop run's records are its loops)."""
        self.steps.append(step)
        self.mean_loops.append(mean_loops)

    def build(self, params: Params, backend: str) -> History:
        steps = np.array(self.steps, dtype=np.int64) if self.steps else None
        mean = np.array(self.mean_loops, dtype=np.float64) if self.steps else None
        return History(self.compiled, params, backend, np.array(self.alive, dtype=np.int64),
                       np.array(self.fields, dtype=np.int64), tuple(self.states),
                       tuple(self.policies), steps, mean)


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
def _field_counts(rows, counts, shifts, widths, at, t, tables, parts):  # pragma: no cover
    """Share f of the words ``rows`` (n, L) into ``tables[f]`` (I, 2V), :data:`_WORDS` at
    a time: per field k, the count of 2·code + success (field k at bit ``shifts[k]`` of
    the word, ``widths[k]`` bits; its success field the ``t`` bits from bit ``at[k]``,
    set where any is)."""
    n = len(rows)
    for f in numba.prange(parts):
        for lo in range(f * n // parts, (f + 1) * n // parts, _WORDS):
            hi = min((f + 1) * n // parts, lo + _WORDS)
            _field_block(rows[lo:hi], counts[lo:hi] if len(counts) else counts, shifts,
                         widths, at, t, tables[f])


@jit()
def _field_block(rows, counts, shifts, widths, at, t, table):  # pragma: no cover
    bins = np.empty(len(rows), dtype=np.int64)
    L = rows.shape[1]
    for k in range(len(shifts)):
        for i in range(len(rows)):
            code = _bits(rows, i, L, shifts[k], widths[k])
            bins[i] = 2 * code + np.int64(_bits(rows, i, L, at[k], t) != 0)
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


#: Field bits up to which :func:`_planes_fields` counts a field's codes by popcounts.
_POPCOUNTED = 5


@shared
def _planes_fields(planes, present, shifts, widths, success, out, parts):  # pragma: no cover
    """Into ``out`` (I, 2V), per field k (at bit plane ``shifts[k]``, ``widths[k]`` planes,
    its success bit at plane ``success[k]``) the cells of each 2·code + bit among those of
    ``present`` (W,) lanes, over bit planes (B, W); fields in shares."""
    I = len(shifts)
    for f in numba.prange(parts):
        for k in range(f * I // parts, (f + 1) * I // parts):
            if widths[k] <= _POPCOUNTED:
                _field_by_planes(planes, present, shifts[k], widths[k], success[k], out[k])
            else:
                _field_by_cells(planes, present, shifts[k], widths[k], success[k], out[k])


@jit()
def _field_by_planes(planes, present, shift, width, bit, out):  # pragma: no cover
    # The code masks of a word by halving: start from the cells present, and each plane
    # splits every mask in two (its cells without, then with, that bit).
    V = 1 << width
    masks = np.empty(V, dtype=np.uint64)
    for w in range(planes.shape[1]):
        masks[0] = present[w]
        n = 1
        for j in range(width):
            p = planes[shift + j, w]
            for v in range(n):
                masks[v + n] = masks[v] & p
                masks[v] &= ~p
            n *= 2
        s = planes[bit, w]
        for v in range(V):
            out[2 * v + 1] += np.int64(popcount(masks[v] & s))
            out[2 * v] += np.int64(popcount(masks[v] & ~s))


@jit()
def _field_by_cells(planes, present, shift, width, bit, out):  # pragma: no cover
    for w in range(planes.shape[1]):
        for c in range(64):
            if (present[w] >> np.uint64(c)) & np.uint64(1):
                code = np.int64(0)
                for j in range(width):
                    code |= np.int64((planes[shift + j, w] >> np.uint64(c)) & np.uint64(1)) << j
                out[2 * code + np.int64((planes[bit, w] >> np.uint64(c)) & np.uint64(1))] += 1
