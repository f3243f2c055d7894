"""The ``count`` backend past 10 state bits: counts of the *occupied* states only.

Where 2^B states are too many to tabulate, the ensemble is kept as (state word,
count) pairs for the states some cell is in, and the cell's tables are built
from the gate netlist for just the states and pairs that occur, on demand:
``direction`` of every occupied state (through the walker, so its walk), the
state after each detect pulse, and after each encounter of two occupied states.
It serves large populations whose ensembles occupy few states (a few
intersections, cells agreeing after some loops) and refuses, with the count,
when the occupied states exceed :data:`MAX_OCCUPIED` (its matching rounds cost
O(K²) for K occupied states).

Every step samples exactly, state by state: the initial fields and success
bits by splitting the M cells field by field (multinomial) and bit by bit
(binomial); decay and flips bit by bit; survival binomially and each detection
slot binomially in slot order; a matching round as in :mod:`._dense`. Only the
``matching`` scheduler is offered, and words up to 64 bits.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import synthesized_netlist

from .._errors import ScenarioError
from ..backends.gate._backend import GateBackend
from ..config._params import Params, check_targets
from ..state._history import History
from ..state._layout import WORD_BITS, StateLayout
from ..state._record import HistoryBuilder
from ..walks._choice import walks_for
from ._sampling import multivariate_hypergeometric, pair_counts

__all__ = ["simulate_occupied", "MAX_OCCUPIED"]

#: Most occupied states the sparse count backend follows.
MAX_OCCUPIED = 2048


class _Cells:
    """The cell's logic on demand: a gate backend evaluated on the lanes asked for."""

    def __init__(self, compiled: CompiledMaze, netlist) -> None:
        self.compiled, self.netlist = compiled, netlist
        self.layout = StateLayout(compiled)

    def _gate(self, words: np.ndarray) -> GateBackend:
        gate = GateBackend(self.compiled, len(words), netlist=self.netlist)
        gate.load(self.layout.from_words(words))
        return gate

    def direction(self, words: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        return self._gate(words).direction

    def detect(self, words: np.ndarray, credit: np.ndarray) -> np.ndarray:
        gate = self._gate(words)
        gate.detect(np.arange(len(words)), credit)       # one credit set a word
        return self.layout.words(gate.read())

    def encounter(self, own: np.ndarray, other: np.ndarray, listen: np.ndarray) -> np.ndarray:
        gate = self._gate(own)
        gate.meet(self.layout.from_words(other), listen)
        return self.layout.words(gate.read())


def _merge(words: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sum the counts of equal words; drop empty ones; sorted by word."""
    keep = counts > 0
    unique, inverse = np.unique(words[keep], return_inverse=True)
    total = np.zeros(len(unique), dtype=np.int64)
    np.add.at(total, inverse.ravel(), counts[keep])
    if len(unique) > MAX_OCCUPIED:
        raise ScenarioError(f"The count backend follows at most {MAX_OCCUPIED} occupied "
                            f"states; this ensemble occupies {len(unique)} (use a per-cell "
                            f"backend)")
    return unique, total


def _split_bit(words, counts, bit: int, p: float, rng, only_set: bool = False):
    """Each group's cells with ``bit`` toggled with probability p (``only_set``: only where it
    is set, clearing it): binomial per group."""
    mask = np.uint64(1) << np.uint64(bit)
    eligible = (words & mask) != 0 if only_set else np.ones(len(words), dtype=bool)
    moved = np.where(eligible, rng.binomial(counts, p), 0)
    return _merge(np.concatenate([words, words ^ mask]), np.concatenate([counts - moved, moved]))


def _initial(compiled: CompiledMaze, params: Params, rng) -> tuple[np.ndarray, np.ndarray]:
    layout = StateLayout(compiled)
    words, counts = np.zeros(1, dtype=np.uint64), np.array([params.cells], dtype=np.int64)
    for inter, shift in zip(compiled.intersections, layout.shifts):
        split = np.array([rng.multinomial(int(n), np.full(inter.P, 1.0 / inter.P))
                          for n in counts])                              # (groups, P)
        codes = np.arange(inter.P, dtype=np.uint64) << np.uint64(shift)
        words, counts = _merge((words[:, None] | codes[None, :]).ravel(), split.ravel())
    if params.init_success == "random":
        for bit in range(compiled.success_bits):
            words, counts = _split_bit(words, counts, bit, 0.5, rng)
    return words, counts


def simulate_occupied(compiled: CompiledMaze, params: Params, *, netlist=None,
                      progress: Callable[[int], None] | None = None) -> History:
    """Run the ensemble over its occupied states (see the module docstring)."""
    if compiled.B > WORD_BITS:
        raise ScenarioError(f"The count backend follows state words of at most {WORD_BITS} "
                            f"bits; maze {compiled.maze.name!r} has B = {compiled.B}")
    if params.scheduler != "matching":
        raise ScenarioError(f"Past B = 10 the count backend runs the matching scheduler "
                            f"only; maze {compiled.maze.name!r} has B = {compiled.B}")
    check_targets(compiled, params)
    cells = _Cells(compiled, synthesized_netlist(compiled) if netlist is None else netlist)
    walks = walks_for(compiled, params.credit)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    words, counts = _initial(compiled, params, np.random.default_rng(streams[0]))
    record = HistoryBuilder(compiled)
    record.add_words(words, counts)
    for t in range(1, params.loops + 1):
        phys, exe, comm = (np.random.default_rng(s) for s in streams[t].spawn(3))
        words, counts = _physics(compiled, params, words, counts, phys)
        targets = params.targets_at(t, compiled.maze.targets)
        words, counts = _execute(cells, walks, params, targets, words, counts, exe)
        words, counts = _communicate(cells, params, words, counts, comm)
        record.add_words(words, counts)
        if progress is not None:
            progress(t)
    return record.build(params, "count")


def _physics(compiled, params, words, counts, rng):
    if params.p_decay == 1.0:
        words, counts = _merge(words & ~np.uint64((1 << compiled.success_bits) - 1), counts)
    elif params.p_decay > 0.0:
        for bit in range(compiled.success_bits):
            words, counts = _split_bit(words, counts, bit, params.p_decay, rng, only_set=True)
    if params.p_flip > 0.0:
        for bit in range(compiled.B):
            words, counts = _split_bit(words, counts, bit, params.p_flip, rng)
    return words, counts


def _execute(cells, walks, params, targets, words, counts, rng):
    walked = walks.facts(cells.direction(words), len(words), targets, params.p_fp,
                         params.p_fn)
    alive = rng.binomial(counts, np.minimum(1.0, walked.survive * (1.0 - params.p_lost)))
    # Groups: (current word, original state index, cells); each slot splits them by a
    # binomial, and the hit part takes the detect pulse with that state's credit set.
    state, origin, n = words.copy(), np.arange(len(words)), alive
    masks = cells.layout.credit_columns(walked.masks)     # laid out as the success bits
    for slot in range(walked.detect.shape[1]):
        hit = rng.binomial(n, walked.detect[origin, slot])
        after = cells.detect(state, masks[walked.credit[origin, slot]])
        state = np.concatenate([state, after])
        origin = np.concatenate([origin, origin])
        n = np.concatenate([n - hit, hit])
        state, origin, n = _regroup(state, origin, n)
    return _merge(state, n)


def _regroup(state, origin, n):
    keep = n > 0
    key = np.stack([state[keep], origin[keep].astype(np.uint64)], axis=1)
    unique, inverse = np.unique(key, axis=0, return_inverse=True)
    total = np.zeros(len(unique), dtype=np.int64)
    np.add.at(total, inverse.ravel(), n[keep])
    return unique[:, 0], unique[:, 1].astype(np.int64), total


def _communicate(cells, params, words, counts, rng):
    if params.rho == 0.0:
        return words, counts
    meet = params.rho / params.rounds
    for _ in range(params.rounds):
        n = int(counts.sum())
        if n < 2:
            break
        K = len(words)
        own, other, listen = (g.ravel() for g in np.meshgrid(np.arange(K), np.arange(K),
                                                             [0, 1], indexing="ij"))
        after = cells.encounter(words[own], words[other], listen.astype(bool))
        space, index = np.unique(np.concatenate([words, after]), return_inverse=True)
        index = index.ravel()
        encounter = index[K:].reshape(K, K, 2)
        pool = counts.copy()
        if n % 2:
            pool -= multivariate_hypergeometric(rng, pool, 1)
        first = multivariate_hypergeometric(rng, pool, int(pool.sum()) // 2)
        out = np.zeros(len(space), dtype=np.int64)
        np.add.at(out, index[:K], counts - pool)         # the left-out cell stays as it is
        out += pair_counts(first, pool - first, encounter, index[:K], len(space), rng, meet)
        words, counts = _merge(space, out)
    return words, counts
