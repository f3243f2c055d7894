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

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from cellsynth.compiler import SCHEMA_VERSION, CompiledMaze

from .._errors import ScenarioError
from .._jit import bswap, jit
from ..config._params import Params
from ._layout import key_value, words_to_keys

__all__ = ["History", "Tally", "tally_words", "tally_rows", "ascending_rows", "most_common",
           "MAX_TALLY", "DENSE_BITS", "LISTED"]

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


def tally_rows(rows: np.ndarray, nbytes: int, shift: int,
               policy_bytes: int) -> tuple[Tally, Tally]:
    """The tallies of words given as rows of limbs (n, L) uint64, the most significant
    first, and of those words shifted right by ``shift`` bits (the policy words of state
    words), as keys of ``nbytes`` and ``policy_bytes`` bytes.

    One order serves both: the rows sorted as the words they spell
    (:func:`ascending_rows`) are sorted by their high bits too, so the distinct words and
    the distinct shifted words are runs of that order (:func:`_runs_rows`), each tally the
    :data:`MAX_TALLY` most common of its runs (ties to the smaller word: the earlier run).
    The rows are read through the order, never copied in it: a copy would cost as much
    memory again as the words.

    >>> rows = np.array([[5], [4], [5]], dtype=np.uint64)
    >>> states, policies = tally_rows(rows, 1, 1, 1)
    >>> states.keys.ravel().tolist(), states.counts.tolist(), policies.counts.tolist()
    ([4, 5], [1, 2], [3])
    """
    if len(rows) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return (Tally(np.zeros((0, nbytes), dtype=np.uint8), empty),
                Tally(np.zeros((0, policy_bytes), dtype=np.uint8), empty))
    order = ascending_rows(rows, 8 * nbytes)
    L = rows.shape[1]
    # Each limb's mask of the shifted words' bits (limb L − 1 − i holds bits 64i..64i + 63).
    masks = np.full(L, ~np.uint64(0), dtype=np.uint64)
    for i in range(L):
        low = shift - 64 * i
        if low >= 64:
            masks[L - 1 - i] = 0
        elif low > 0:
            masks[L - 1 - i] = ~np.uint64(0) << np.uint64(low)
    starts, policy_starts = _runs_rows(rows, order, masks)
    states = _kept(rows, order, starts, nbytes, 0)
    return states, _kept(rows, order, policy_starts, policy_bytes, shift)


def _kept(rows: np.ndarray, order: np.ndarray, starts: np.ndarray, nbytes: int,
          shift: int) -> Tally:
    """The :class:`Tally` of the runs that begin at positions ``starts`` of ``rows`` in
    ``order`` (the last run ends with them), their words shifted right by ``shift`` bits."""
    counts = np.diff(np.append(starts, len(order)))
    keep = most_common(counts, MAX_TALLY)
    chosen = order[starts if keep is None else starts[keep]]
    other = 0 if keep is None else int(len(order) - counts[keep].sum())
    words = np.empty((len(chosen), rows.shape[1]), dtype=np.uint64)
    _gathered(rows, chosen, shift, sys.byteorder == "little", words)
    raw = words.view(np.uint8)                      # big-endian bytes, limb by limb
    return Tally(raw[:, raw.shape[1] - nbytes:], counts if keep is None else counts[keep],
                 other, len(starts))


@jit()
def _gathered(rows, chosen, shift, swap, out):  # pragma: no cover
    """Row ``chosen[i]``'s word shifted right by ``shift`` bits into ``out[i]`` (limbs, the
    most significant first), each limb's bytes reversed with ``swap`` (so that they lie in
    memory big-endian)."""
    # The rows copied first, then shifted in place from the last limb down (limb j of the
    # shifted word comes from limbs j − q and j − q − 1): a plain copy keeps many reads of
    # scattered rows in flight at once, which the shifts' dependent loads would not.
    L = rows.shape[1]
    for i in range(len(chosen)):
        row = chosen[i]
        for limb in range(L):
            out[i, limb] = rows[row, limb]
    q, r = shift // 64, np.uint64(shift % 64)
    for i in range(len(chosen)):
        for limb in range(L - 1, -1, -1):
            j = limb - q
            value = np.uint64(0)
            if j >= 0:
                value = out[i, j] >> r
                if r and j >= 1:
                    value |= out[i, j - 1] << (np.uint64(64) - r)
            out[i, limb] = bswap(value) if swap else value


def ascending_rows(rows: np.ndarray, bits: int | None = None) -> np.ndarray:
    """The order that sorts rows of limbs (n, L), the most significant first, as the words
    of ``bits`` bits (default 64·L) they spell: a radix sort by their 64 most significant
    bits (:func:`_radix`), then, only among rows that tie so far, by the next 64, and so
    on (a population's words mostly differ in their top bits, and where they agree there,
    as cells that learned the first fields do, only the tied rows are sorted further).

    >>> ascending_rows(np.array([[2, 0, 1], [1, 9, 0], [1, 3, 5]], dtype=np.uint64)).tolist()
    [2, 1, 0]
    """
    n, L = rows.shape
    bits = 64 * L if bits is None else max(bits, 64 * (L - 1) + 1)
    top = bits - 64 * (L - 1)              # bits the first limb holds
    columns = -(-bits // 64)
    order = _radix(_aligned(rows, 0, top), np.arange(n))
    for done in range(1, columns):
        tied = _tied(rows, order, done, top)
        if not tied.any():
            break
        # The runs of rows equal so far (a position and the tied ones after it), each
        # sorted by the next 64 bits, in its own positions.
        group = np.cumsum(~tied) - 1
        positions = np.flatnonzero(np.bincount(group)[group] > 1)
        members = order[positions]
        part = _radix(_aligned(rows, done, top), members)
        order[positions] = _by_group(part, members, group[positions], n)
    return order


@jit()
def _aligned(rows, j, top):  # pragma: no cover
    """(1, n): every row's bits 64j..64j + 63 counted from the top of a word whose first
    limb holds ``top`` bits (the bits past its end 0), as one uint64 a row."""
    n, L = rows.shape
    out = np.empty((1, n), dtype=np.uint64)
    r = np.uint64(64 - top)
    for i in range(n):
        if top == 64:
            out[0, i] = rows[i, j]
        else:
            value = rows[i, j] << r
            if j + 1 < L:
                value |= rows[i, j + 1] >> (np.uint64(64) - r)
            out[0, i] = value
    return out


@jit()
def _radix(keys, idx):  # pragma: no cover
    """``idx`` in the stable order of the numbers whose limbs, the most significant first,
    are ``keys[:, i]`` for row i (keys (k, n), each limb's column contiguous): a
    least-significant-digit radix sort, 11 bits a pass (a pass's counts stay in L1), each
    pass moving the rows' digits with their ids so that it reads them in order; passes
    where every row has the same digit are skipped."""
    m = len(idx)
    order, other = idx.copy(), np.empty(m, dtype=np.int64)
    value, moved = np.empty(m, dtype=np.uint64), np.empty(m, dtype=np.uint64)
    count = np.zeros(2049, dtype=np.int64)
    digit = np.uint64(2047)
    for limb in range(keys.shape[0] - 1, -1, -1):
        column = keys[limb]
        for i in range(m):
            value[i] = column[order[i]]
        for pass_ in range(6):                  # 6 × 11 bits cover a limb
            shift = np.uint64(11 * pass_)
            count[:] = 0
            for i in range(m):
                count[1 + ((value[i] >> shift) & digit)] += 1
            if count.max() == m:
                continue
            for d in range(2048):
                count[d + 1] += count[d]
            for i in range(m):
                d = (value[i] >> shift) & digit
                at = count[d]
                other[at], moved[at] = order[i], value[i]
                count[d] = at + 1
            order, other = other, order
            value, moved = moved, value
    return order


@jit()
def _by_group(part, members, group, n):  # pragma: no cover
    """The rows of ``part`` (the rows ``members`` of some runs, sorted by later limbs) in
    their runs' order: ``members[i]`` is in run ``group[i]`` (ascending), and a stable
    counting sort of ``part`` by run keeps each run's rows in ``part``'s order (row ids
    below ``n``)."""
    m = len(part)
    if m == 0:
        return part
    first, runs = group[0], group[m - 1] - group[0] + 1
    run_of = np.empty(n, dtype=np.int64)
    for i in range(m):
        run_of[members[i]] = group[i] - first
    count = np.zeros(runs + 1, dtype=np.int64)
    for i in range(m):
        count[1 + run_of[part[i]]] += 1
    for r in range(runs):
        count[r + 1] += count[r]
    out = np.empty(m, dtype=np.int64)
    for i in range(m):
        r = run_of[part[i]]
        out[count[r]] = part[i]
        count[r] += 1
    return out


@jit()
def _tied(rows, order, columns, top):  # pragma: no cover
    """(n,) bool: where a row, in ``order``, equals the one before it in the word's first
    ``columns`` × 64 bits (its first limb holding ``top`` bits)."""
    L = rows.shape[1]
    # The top 64c bits are the first limb, the next c − 1 whole ones, and of limb c the
    # high 64 − top bits (none where the first is whole).
    whole = min(columns, L)
    part = np.uint64(0) if top == 64 or columns >= L else \
        ~np.uint64(0) << np.uint64(top)
    same = np.zeros(len(order), dtype=np.bool_)
    for i in range(1, len(order)):
        a, b = order[i], order[i - 1]
        equal = True
        for limb in range(whole):
            equal &= rows[a, limb] == rows[b, limb]
        if part and whole < L:
            equal &= ((rows[a, whole] ^ rows[b, whole]) & part) == 0
        same[i] = equal
    return same


@jit()
def _runs_rows(rows, order, masks):  # pragma: no cover
    """Where runs of equal rows begin among ``rows`` (n, L) in ``order`` (ascending), and
    where runs of rows equal under ``masks`` (a mask a limb) begin."""
    n, L = rows.shape
    starts = np.empty(n, dtype=np.int64)
    policy = np.empty(n, dtype=np.int64)
    k = m = 0
    for i in range(n):
        new = new_masked = i == 0
        if i:
            a, b = order[i], order[i - 1]
            for limb in range(L):
                differ = rows[a, limb] ^ rows[b, limb]
                new |= differ != 0
                new_masked |= (differ & masks[limb]) != 0
                if new_masked:                  # (then every later limb changes nothing)
                    break
        if new:
            starts[k] = i
            k += 1
        if new_masked:
            policy[m] = i
            m += 1
    return starts[:k], policy[:m]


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
    """A run's record (see the module docstring); ``lost[t] = cells − alive[t]``. Under
    transit physics record t also has its ``steps[t]`` and the alive cells' ``mean_loops[t]``
    (None under the loop model, where record t is loop t)."""

    compiled: CompiledMaze
    params: Params
    backend: str
    alive: np.ndarray
    fields: np.ndarray
    states: tuple[Tally, ...]
    policies: tuple[Tally, ...]
    steps: np.ndarray | None = None
    mean_loops: np.ndarray | None = None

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
                and _same_marks(self, other)
                and len(self.states) == len(other.states)
                and all(a.same(b) for a, b in zip(self.states, other.states))
                and all(a.same(b) for a, b in zip(self.policies, other.policies)))

    def at_loops(self, loops: int) -> History:
        """A transit history read at mean loops k = 0..``loops``, as the loop-indexed
        references are: for each k its first record whose alive cells have completed k
        loops on average (the last record where none has), the others left out. A loop
        run's history is its own reading.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> from cellsynth.sim.engine import simulate
        >>> h = simulate(compile_maze(load_maze("two-path")),
        ...              Params(cells=50, loops=8, physics="transit", record_every=1))
        >>> h.at_loops(3).steps.tolist()
        [0, 2, 4, 6]
        """
        if self.steps is None or self.mean_loops is None:
            return self
        reached = self.mean_loops[None, :] >= np.arange(loops + 1)[:, None] - 1e-9
        picked = np.where(reached.any(axis=1), reached.argmax(axis=1), len(self.steps) - 1)
        return History(self.compiled, self.params, self.backend, self.alive[picked],
                       self.fields[picked], tuple(self.states[i] for i in picked),
                       tuple(self.policies[i] for i in picked), self.steps[picked],
                       self.mean_loops[picked])

    def as_json(self, listed: int = LISTED) -> dict[str, Any]:
        """docs/formats.md's ``simulate`` JSON (at most ``listed`` words a loop)."""
        cm = self.compiled
        nodes = [str(i.node) for i in cm.intersections]
        history = []
        for t in range(len(self.alive)):
            entry: dict[str, Any] = {"loop": t, "alive": int(self.alive[t]),
                                     "lost": int(self.params.cells - self.alive[t])}
            if self.steps is not None and self.mean_loops is not None:
                entry["step"] = int(self.steps[t])
                entry["mean_loops"] = float(self.mean_loops[t])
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


def _same_marks(a: History, b: History) -> bool:
    if a.steps is None or b.steps is None or a.mean_loops is None or b.mean_loops is None:
        return a.steps is None and b.steps is None
    return np.array_equal(a.steps, b.steps) and np.array_equal(a.mean_loops, b.mean_loops)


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
