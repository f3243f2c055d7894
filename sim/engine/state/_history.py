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

import numpy as np

from cellsynth.compiler import SCHEMA_VERSION, CompiledMaze

from .._errors import ScenarioError
from .._jit import jit
from ..config._params import Params
from ._layout import key_value, words_to_keys
from ._numbering import count_rows

__all__ = ["History", "Tally", "tally_words", "tally_limbs", "most_common", "MAX_TALLY",
           "DENSE_BITS", "LISTED"]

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
