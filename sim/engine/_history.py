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

from ._errors import ScenarioError
from ._jit import jit
from ._params import Params
from ._state import WORD_BITS, StateLayout, States, key_value, words_to_keys
from ._walker import unique_rows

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
        if len(self.counts) <= n:
            return self
        keep = np.sort(np.argsort(-self.counts, kind="stable")[:n])
        rest = int(self.counts.sum() - self.counts[keep].sum())
        return Tally(self.keys[keep], self.counts[keep], self.other + rest, self.distinct)

    def same(self, other: Tally) -> bool:
        return (self.other == other.other and self.distinct == other.distinct
                and np.array_equal(self.keys, other.keys)
                and np.array_equal(self.counts, other.counts))


def tally_keys(keys: np.ndarray) -> Tally:
    """Count the rows of ``keys`` (n, bytes)."""
    if len(keys) == 0:
        return Tally(keys.reshape(0, keys.shape[1]), np.zeros(0, dtype=np.int64))
    unique, counts = unique_rows(keys, counts=True)
    return Tally(unique, counts.astype(np.int64), 0, len(unique)).top(MAX_TALLY)


class HistoryBuilder:
    """Collects a run's record loop by loop."""

    def __init__(self, compiled: CompiledMaze) -> None:
        self.compiled, self.layout = compiled, StateLayout(compiled)
        self.values = 1 << max(self.layout.widths, default=0)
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
        chosen = States(states.fields[alive], states.success[alive])
        # One field at a time: memory a few bytes a cell, whatever I is.
        counts = np.zeros((I, 2 * V), dtype=np.int64)
        for k, column in enumerate(lay.columns.tolist()):
            code = 2 * chosen.fields[:, k].astype(np.int32) + chosen.success[:, column]
            counts[k] = np.bincount(code, minlength=2 * V)
        self.fields.append(counts.reshape(I, V, 2))
        self.alive.append(int(alive.sum()))
        self.states.append(tally_keys(lay.keys(chosen)))
        self.policies.append(tally_keys(lay.policy_keys(chosen)))

    def add_state_words(self, words: np.ndarray, alive: np.ndarray) -> None:
        """Record the alive cells whose state words (B <= 64) are ``words``: counted
        densely where B <= :data:`DENSE_BITS`, else sorted once (the policy words, the
        fields and the success bits all follow from the distinct words and their
        counts)."""
        chosen = np.asarray(words)[alive]
        if self.layout.B <= DENSE_BITS:
            self.add_dense(np.bincount(chosen.astype(np.int64), minlength=1 << self.layout.B))
            return
        self.add_words(*np.unique(chosen, return_counts=True))

    def add_dense(self, counts: np.ndarray) -> None:
        """Record a dense count vector over every state word (the count backend)."""
        occupied = np.flatnonzero(counts)
        self.add_words(occupied.astype(np.uint64), counts[occupied])

    def add_words(self, words: np.ndarray, counts: np.ndarray) -> None:
        """Record distinct state words (B <= 64, ascending) with their counts."""
        cm, I, V, lay = self.compiled, self.compiled.I, self.values, self.layout
        words, counts = np.asarray(words, dtype=np.uint64), np.asarray(counts, dtype=np.int64)
        self.alive.append(int(counts.sum()))
        nbytes = max(1, -(-cm.B // 8))
        self.states.append(Tally(words_to_keys(words, nbytes), counts, 0, len(words))
                           .top(MAX_TALLY))
        fields = np.zeros((I, 2 * V), dtype=np.int64)
        policies = np.zeros(len(words), dtype=np.int64)
        policy = words >> np.uint64(lay.S)             # ascending too, as the words are
        starts = _split_words(words, counts, policy, np.array(lay.shifts, dtype=np.int64),
                              np.array(lay.widths, dtype=np.int64), lay.columns, lay.S, fields,
                              policies)
        self.policies.append(Tally(words_to_keys(policy[starts], max(1, -(-cm.policy_bits // 8))),
                                   policies[:len(starts)], 0, len(starts)).top(MAX_TALLY))
        self.fields.append(fields.reshape(I, V, 2))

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


@jit()
def _split_words(words, counts, policy, shifts, widths, columns, S, fields,
                 policies):  # pragma: no cover
    """From distinct ascending state words and their counts: the counts per field code
    and success bit (``fields[k, 2·code + bit]``), and per policy word (``policies``, one
    entry per run of equal ``policy``, whose first indices are returned)."""
    starts = np.empty(len(words), dtype=np.int64)
    runs = 0
    for i in range(len(words)):
        if i == 0 or policy[i] != policy[i - 1]:
            starts[runs] = i
            runs += 1
        policies[runs - 1] += counts[i]
        for k in range(len(shifts)):
            code = (words[i] >> np.uint64(shifts[k])) & ((np.uint64(1) << np.uint64(widths[k]))
                                                        - np.uint64(1))
            bit = (words[i] >> np.uint64(S - 1 - columns[k])) & np.uint64(1)
            fields[k, 2 * code + bit] += counts[i]
    return starts[:runs]
