"""The record of an ensemble run, loop by loop, in memory that never grows with 2^B.

Per loop t (0 = the start) a :class:`History` holds

- ``alive[t]``, and so the cells lost up to t;
- ``fields[t, k, v, s]``: alive cells whose field k holds code v with success bit
  k equal to s (codes up to 2^w − 1, so invalid codes after a flip show) — what
  large mazes are read by;
- ``states[t]`` and ``policies[t]``: the occupied state and policy words as a
  sparse :class:`Tally`, every one of them while there are at most
  :data:`MAX_TALLY`, else the most common :data:`MAX_TALLY` and the count of the
  rest.

Memory grows with cells and loops (at most min(M, 2^B) words a loop), never
with 2^B. Where B is small the dense views (:attr:`History.counts`,
:meth:`History.policy_counts`) are there too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from cellsynth.compiler import SCHEMA_VERSION, CompiledMaze

from ._errors import ScenarioError
from ._jit import jit, threads_past
from ._numbering import count_rows
from ._params import Params
from ._state import WORD_BITS, StateLayout, States, key_value, words_to_keys

__all__ = ["History", "Tally", "HistoryBuilder", "MAX_TALLY", "DENSE_BITS", "LISTED"]

#: Distinct words a loop's tally keeps exactly; past it, the most common and a remainder.
MAX_TALLY = 1 << 16
#: Dense views of states or policies exist up to this many bits.
DENSE_BITS = 20
#: Words per loop the JSON lists (the most common; the rest summed in ``*_other``).
LISTED = 1024


@dataclass(frozen=True)
class Tally:
    """Occupied words: ``keys`` (n, bytes) big-endian rows in ascending order, their
    ``counts``, and ``other`` cells in ``distinct − n`` further words not kept."""

    keys: np.ndarray
    counts: np.ndarray
    other: int = 0
    distinct: int = 0

    @property
    def exact(self) -> bool:
        return self.other == 0

    def words(self) -> np.ndarray:
        """The keys as uint64 words (keys of at most 8 bytes)."""
        pad = np.zeros((len(self.keys), 8 - self.keys.shape[1]), dtype=np.uint8)
        return np.concatenate([pad, self.keys], axis=1).view(">u8").ravel().astype(np.uint64)

    def top(self, n: int) -> Tally:
        """The ``n`` most common words (ties: the smaller word), the rest as ``other``."""
        keep = most_common(self.counts, n)
        if keep is None:
            return self
        rest = int(self.counts.sum() - self.counts[keep].sum())
        return Tally(self.keys[keep], self.counts[keep], self.other + rest, self.distinct)

    def same(self, other: Tally) -> bool:
        return (self.other == other.other and self.distinct == other.distinct
                and np.array_equal(self.keys, other.keys)
                and np.array_equal(self.counts, other.counts))


def most_common(counts: np.ndarray, n: int) -> np.ndarray | None:
    """The indices, ascending, of the ``n`` largest of ``counts`` (non-negative; ties: the
    smaller index), or None where there are ``n`` or fewer. Linear: the n-th largest count
    c is at most sum // n (n counts of c or more sum to n·c at least), so a histogram of
    the counts clipped there finds it; the counts above c are kept, then the first of those
    equal to c (a stable sort's choice, without the sort).

    >>> most_common(np.array([1, 3, 1, 2, 1]), 3).tolist()
    [0, 1, 3]
    """
    counts = np.asarray(counts, dtype=np.int64)
    if len(counts) <= n:
        return None
    keep = np.empty(max(n, 0), dtype=np.int64)
    if n > 0:
        _most_common(counts, n, int(counts.sum()) // n + 1, keep)
    return keep


def most_common_rows(rows: np.ndarray, counts: np.ndarray, n: int) -> np.ndarray:
    """:func:`most_common` of distinct ``rows`` (m, W) in any order, ties to the smaller
    row (the words as limbs, most significant first; ``len(counts)`` > n > 0), the indices
    unordered: the counts above the n-th largest, then of those equal to it the smallest
    rows, found by a partition of their first limbs (a sort only among rows whose first
    limbs tie at the cut)."""
    c, ties = _nth_count(counts, n, int(counts.sum()) // n + 1)
    above, equal = np.flatnonzero(counts > c), np.flatnonzero(counts == c)
    if ties < len(equal):
        first = rows[equal, 0]
        cut = np.partition(first, ties - 1)[ties - 1]
        below, at = equal[first < cut], equal[first == cut]
        at = at[np.lexsort(rows[at].T[::-1])[:ties - len(below)]]
        equal = np.concatenate([below, at])
    return np.concatenate([above, equal])


def tally_limbs(rows: np.ndarray, nbytes: int) -> Tally:
    """The :class:`Tally` of words given as rows of limbs (n, W) uint64, most significant
    first (overwritten), as keys of ``nbytes`` bytes: the distinct rows counted through hash
    tables (:func:`~._numbering.count_rows`), the most common :data:`MAX_TALLY` chosen by
    their counts, and only those sorted (any B: a sort of every cell's key took most of a
    large maze's loop)."""
    if len(rows) == 0:
        return Tally(np.zeros((0, nbytes), dtype=np.uint8), np.zeros(0, dtype=np.int64))
    distinct, counts = count_rows(rows)
    held = len(counts)
    other = 0
    if len(counts) > MAX_TALLY:
        keep = most_common_rows(distinct, counts, MAX_TALLY)
        other = int(counts.sum() - counts[keep].sum())
        distinct, counts = distinct[keep], counts[keep]
    order = np.lexsort(distinct.T[::-1])
    raw = distinct[order].astype(">u8").view(np.uint8).reshape(len(order), -1)
    return Tally(np.ascontiguousarray(raw[:, raw.shape[1] - nbytes:]), counts[order], other,
                 held)


def tally_words(words: np.ndarray, counts: np.ndarray, nbytes: int) -> Tally:
    """The :class:`Tally` of distinct ascending ``words`` (uint64) with ``counts``, as keys of
    ``nbytes`` bytes: the most common :data:`MAX_TALLY`, whose keys alone are made."""
    keep = most_common(counts, MAX_TALLY)
    if keep is None:
        return Tally(words_to_keys(words, nbytes), counts, 0, len(words))
    rest = int(counts.sum() - counts[keep].sum())
    return Tally(words_to_keys(words[keep], nbytes), counts[keep], rest, len(words))


class HistoryBuilder:
    """Collects a run's record loop by loop."""

    def __init__(self, compiled: CompiledMaze) -> None:
        self.compiled, self.layout = compiled, StateLayout(compiled)
        self.values = 1 << max(self.layout.widths, default=0)
        self._shifts = np.array(self.layout.shifts, dtype=np.int64)
        self._widths = np.array(self.layout.widths, dtype=np.int64)
        self.alive: list[int] = []
        self.fields: list[np.ndarray] = []
        self.states: list[Tally] = []
        self.policies: list[Tally] = []

    def add(self, states: States, alive: np.ndarray) -> None:
        """Record the alive cells of ``states``."""
        lay, I, V = self.layout, self.compiled.I, self.values
        if lay.B <= WORD_BITS:       # by the words: the rest follows from their counts
            self.add_state_words(lay.words(states), alive)
            return
        # (Every cell alive, as in a run with no loss: the states themselves, not a copy.)
        chosen = states if np.count_nonzero(alive) == len(alive) else States(
            states.fields[alive], states.success[alive])
        fields = _field_tables(len(chosen.fields), I, V)
        _cell_fields(np.asarray(chosen.fields), np.asarray(chosen.success, dtype=bool),
                     lay.columns, fields, _SPLIT_BLOCK)
        self.fields.append(_summed(fields).reshape(I, V, 2))
        self.alive.append(int(alive.sum()))
        limbs = lay.limbs(chosen)
        policies = lay.policy_limbs(limbs)
        self.states.append(tally_limbs(limbs, lay.key_bytes))
        self.policies.append(tally_limbs(policies, max(1, -(-self.compiled.policy_bits // 8))))

    def add_state_words(self, words: np.ndarray, alive: np.ndarray) -> None:
        """Record the alive cells whose state words (B <= 64) are ``words``: counted
        densely where B <= :data:`DENSE_BITS`, else sorted once (the policy words, the
        fields and the success bits all follow from the distinct words and their
        counts)."""
        chosen = np.asarray(words)[alive]
        if self.layout.B <= DENSE_BITS:
            self.add_dense(np.bincount(chosen.astype(np.int64), minlength=1 << self.layout.B))
            return
        chosen = np.sort(chosen.astype(np.uint64, copy=False))
        distinct, counts = np.empty_like(chosen), np.empty(len(chosen), dtype=np.int64)
        n = _runs(chosen, distinct, counts)     # (np.unique's own passes cost twice its sort)
        self.add_words(distinct[:n], counts[:n])

    def add_dense(self, counts: np.ndarray) -> None:
        """Record a dense count vector over every state word (the count backend)."""
        occupied = np.flatnonzero(counts)
        self.add_words(occupied.astype(np.uint64), counts[occupied])

    def add_words(self, words: np.ndarray, counts: np.ndarray) -> None:
        """Record distinct state words (B <= 64, ascending) with their counts."""
        cm, I, V, lay = self.compiled, self.compiled.I, self.values, self.layout
        words, counts = np.asarray(words, dtype=np.uint64), np.asarray(counts, dtype=np.int64)
        self.alive.append(int(counts.sum()))
        self.states.append(tally_words(words, counts, max(1, -(-cm.B // 8))))
        policy = words >> np.uint64(lay.S)             # ascending too, as the words are
        policies, counted = np.empty_like(policy), np.empty(len(policy), dtype=np.int64)
        n = _runs_counted(policy, counts, policies, counted)
        self.policies.append(tally_words(policies[:n], counted[:n],
                                         max(1, -(-cm.policy_bits // 8))))
        fields = _field_tables(len(words), I, V)
        _field_counts(words, counts, self._shifts, self._widths, lay.columns, lay.S, fields,
                      _SPLIT_BLOCK)
        self.fields.append(_summed(fields).reshape(I, V, 2))

    def build(self, params: Params, backend: str) -> History:
        return History(self.compiled, params, backend, np.array(self.alive, dtype=np.int64),
                       np.array(self.fields, dtype=np.int64), tuple(self.states),
                       tuple(self.policies))


@dataclass(frozen=True)
class History:
    """A run's record (see the module docstring); ``lost[t] = cells − alive[t]``."""

    compiled: CompiledMaze
    params: Params
    backend: str
    alive: np.ndarray
    fields: np.ndarray
    states: tuple[Tally, ...]
    policies: tuple[Tally, ...]

    @property
    def lost(self) -> np.ndarray:
        return self.params.cells - self.alive

    @property
    def loops(self) -> int:
        return len(self.alive) - 1

    @property
    def counts(self) -> np.ndarray:
        """Dense counts, shape (loops + 1, 2^B): alive cells per state word."""
        return self._dense(self.states, self.compiled.B, "state")

    def policy_counts(self) -> np.ndarray:
        """Alive cells per policy word, shape (loops + 1, 2^policy_bits)."""
        return self._dense(self.policies, self.compiled.policy_bits, "policy")

    def _dense(self, tallies: tuple[Tally, ...], bits: int, what: str) -> np.ndarray:
        if bits > DENSE_BITS or not all(t.exact for t in tallies):
            raise ScenarioError(f"A {what} word of {bits} bits has no dense table (at most "
                                f"{DENSE_BITS} bits, every loop exact); read the tallies or "
                                f"the per-field counts")
        out = np.zeros((len(tallies), 1 << bits), dtype=np.int64)
        for t, tally in enumerate(tallies):
            out[t, tally.words().astype(np.int64)] = tally.counts
        return out

    @property
    def dense(self) -> bool:
        """Whether the dense policy view exists."""
        return (self.compiled.policy_bits <= DENSE_BITS
                and all(t.exact for t in self.policies))

    def policy_distribution(self) -> np.ndarray:
        """Policy words' shares among the alive cells (rows of zeros when none is alive)."""
        return _shares(self.policy_counts().astype(float))

    def field_distribution(self) -> np.ndarray:
        """Field codes' shares among the alive cells, shape (loops + 1, I, 2^max w)."""
        return _shares(self.fields.sum(axis=3).astype(float))

    def same(self, other: History) -> bool:
        """Identical records in every loop (what bit-exact backends must give)."""
        return (np.array_equal(self.alive, other.alive)
                and np.array_equal(self.fields, other.fields)
                and len(self.states) == len(other.states)
                and all(a.same(b) for a, b in zip(self.states, other.states))
                and all(a.same(b) for a, b in zip(self.policies, other.policies)))

    def as_json(self, listed: int = LISTED) -> dict[str, Any]:
        """docs/formats.md's ``simulate`` JSON (at most ``listed`` words a loop)."""
        cm = self.compiled
        nodes = [str(i.node) for i in cm.intersections]
        history = []
        for t in range(len(self.alive)):
            entry: dict[str, Any] = {"loop": t, "alive": int(self.alive[t]),
                                     "lost": int(self.params.cells - self.alive[t])}
            for name, tally, bits in (("states", self.states[t], cm.B),
                                      ("policies", self.policies[t], cm.policy_bits)):
                shown = tally.top(listed)
                entry[name] = {format(key_value(k), f"0{bits}b"): int(n)
                               for k, n in zip(shown.keys, shown.counts)}
                if not shown.exact:
                    entry[f"{name}_other"] = shown.other
                    entry[f"{name}_distinct"] = shown.distinct
            entry["fields"] = {node: {str(v): [int(c) for c in row]
                                      for v, row in enumerate(self.fields[t, k]) if row.any()}
                               for k, node in enumerate(nodes)}
            history.append(entry)
        return {"schema_version": SCHEMA_VERSION, "maze": cm.maze.name, "backend": self.backend,
                "params": self.params.as_dict(), "history": history}


def _shares(counts: np.ndarray) -> np.ndarray:
    total = counts.sum(axis=-1, keepdims=True)
    return np.divide(counts, total, out=np.zeros_like(counts), where=total > 0)


def _field_tables(n: int, I: int, V: int) -> np.ndarray:
    """Zeroed field counts (shares, I, 2V) for ``n`` words or cells counted in shares on
    several threads (a few a thread, so that one slowed is helped), each share into its
    own table, summed after."""
    shares = max(1, min(-(-n // _SPLIT_BLOCK), 4 * threads_past(n, _SPLIT_BLOCK)))
    return np.zeros((shares, I, 2 * V), dtype=np.int64)


def _summed(fields: np.ndarray) -> np.ndarray:
    """The shares' tables of :func:`_field_tables` summed (one share: itself)."""
    return fields[0] if len(fields) == 1 else fields.sum(axis=0)


#: Distinct words :func:`_field_counts` counts at a time, field by field (their words and
#: counts, 64 kB, stay in the core's cache while it passes them once a field).
_SPLIT_BLOCK = 1 << 12


@jit()
def _nth_count(counts, n, cap):  # pragma: no cover
    """The n-th largest of ``counts`` (``cap`` above it), and how many of the counts equal
    to it the n largest take."""
    seen = np.zeros(cap + 1, dtype=np.int64)        # counts clipped at cap
    for x in counts:
        seen[min(x, cap)] += 1
    c, at_least = cap, seen[cap]
    while at_least < n:
        c -= 1
        at_least += seen[c]
    return c, n - (at_least - seen[c])


@jit()
def _most_common(counts, n, cap, keep):  # pragma: no cover
    """:func:`most_common`'s indices into ``keep`` (n of them), ``cap`` above the n-th
    largest count: two passes."""
    c, ties = _nth_count(counts, n, cap)
    j = 0
    for i in range(len(counts)):
        if counts[i] > c or (counts[i] == c and ties > 0):
            ties -= counts[i] == c
            keep[j] = i
            j += 1


@jit()
def _runs(ordered, distinct, counts):  # pragma: no cover
    """The distinct values of ``ordered`` (ascending) into ``distinct`` and how often each
    occurs into ``counts``; returns how many."""
    return _runs_counted(ordered, np.ones(0, dtype=np.int64), distinct, counts)


@jit()
def _runs_counted(ordered, weights, distinct, counts):  # pragma: no cover
    """:func:`_runs` with each element weighted by ``weights`` (empty: 1 each)."""
    n = 0
    for i in range(len(ordered)):
        if i == 0 or ordered[i] != ordered[i - 1]:
            distinct[n] = ordered[i]
            counts[n] = 0
            n += 1
        counts[n - 1] += weights[i] if len(weights) else 1
    return n


@jit(parallel=True)
def _field_counts(words, counts, shifts, widths, columns, S, fields,
                  block):  # pragma: no cover
    """From distinct state words and their counts, share f of the words (``fields`` has a
    table for each) into ``fields[f]``, ``block`` words at a time: the counts per field code
    and success bit (``fields[f, k, 2·code + bit]``)."""
    shares, n = len(fields), len(words)
    for f in numba.prange(shares):
        for lo in range(f * n // shares, (f + 1) * n // shares, block):
            hi = min((f + 1) * n // shares, lo + block)
            _field_block(words[lo:hi], counts[lo:hi], shifts, widths, columns, S, fields[f])


@jit()
def _field_block(words, counts, shifts, widths, columns, S, fields):  # pragma: no cover
    bins = np.empty(len(words), dtype=np.int64)
    for k in range(len(shifts)):
        shift, bit = np.uint64(shifts[k]), np.uint64(S - 1 - columns[k])
        mask = (np.uint64(1) << np.uint64(widths[k])) - np.uint64(1)
        for i in range(len(words)):
            bins[i] = 2 * ((words[i] >> shift) & mask) + ((words[i] >> bit) & np.uint64(1))
        _count_bins(bins, counts, fields[k])


@jit()
def _count_bins(bins, weights, out):  # pragma: no cover
    # Into four tables in turn, summed into ``out``: the words are sorted, so a field's
    # code is often the last word's, and one table would wait on its own last increment.
    # ``weights`` empty: one each.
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


@jit(parallel=True)
def _cell_fields(codes, success, columns, fields, block):  # pragma: no cover
    """:func:`_field_counts` from every cell's field codes (M, I) and success bits (M, S)
    instead of distinct words (any B), share f of the cells into ``fields[f]``."""
    shares, n = len(fields), len(codes)
    for f in numba.prange(shares):
        for lo in range(f * n // shares, (f + 1) * n // shares, block):
            hi = min((f + 1) * n // shares, lo + block)
            _cell_block(codes[lo:hi], success[lo:hi], columns, fields[f])


@jit()
def _cell_block(codes, success, columns, fields):  # pragma: no cover
    bins = np.empty(len(codes), dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    for k in range(codes.shape[1]):
        for c in range(len(codes)):
            bins[c] = 2 * np.int64(codes[c, k]) + success[c, columns[k]]
        _count_bins(bins, none, fields[k])
