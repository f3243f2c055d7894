"""The behavioural ``model`` backend: the cell's rule on its field codes, all cells at once.

It implements :class:`~cellsynth.sim.engine.CellBackend` over all cells at once
(numpy, and no Python loop over cells), holding :class:`~cellsynth.sim.engine.States`:
field codes (M, I) and success bits (M, S). The encounter rule is stated here once for
the model, as a compiled loop over the pairs (numba; several threads, any number giving
the same states): field k is taken from the partner where "partner's bit k set and (own bit k
clear or listening)"; under ``keep`` without "or listening", and under
``whole`` and ``teach`` every field reads the one success field (docs/cell.md). A cell
with a timer (or the ``teach`` rule's "only a policy that differs", which only a timer can
tell from ``whole``) runs :mod:`._timers`' plain numpy statement of the same rule.

The pairs' random reads and writes have their lines prefetched some pairs ahead where the
states pass a core's cache (a pair's cells are random, so each would otherwise wait on
memory in turn).
"""

from __future__ import annotations

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze

from .._execution import Execution, shares
from .._jit import PREFETCH_PAST, jit, prefetch_read, prefetch_write, shared
from ..state._layout import StateLayout, States, state_dtype
from ._timers import timer_decay, timer_detect, timer_encounter, timer_home, timer_tick

__all__ = ["ModelBackend"]


class ModelBackend:
    """The behavioural model: the cell's rule as numpy operations on field codes.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> model = ModelBackend(cm, 2)
    >>> model.load(StateLayout(cm).from_words(np.array([0b01, 0b10])))  # (0, success), (1, none)
    >>> model.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> StateLayout(cm).words(model.read()).tolist()                  # cell 1 took cell 0's
    [1, 0]
    """

    name = "model"

    def __init__(self, compiled: CompiledMaze, cells: int, *,
                 execution: Execution | None = None) -> None:
        self.layout = StateLayout(compiled)
        self.compiled = compiled
        self.listen_when_successful = compiled.successful_listen
        self.charge = compiled.charge
        self.timed = compiled.timer > 0
        self.states = self.layout.empty(cells)
        self.counts = np.zeros((cells, self.layout.F), dtype=np.int64)

    def initialize(self, states: States) -> None:
        self.load(states)

    def load(self, states: States) -> None:
        self.states = self.layout.coerce(states).copy()
        if self.timed:        # a timer cell's counts are kept as counts (module _timers)
            self.counts = self.layout.timers(self.states.success)

    def read(self) -> States:
        if self.timed:
            return States(self.states.fields.copy(), self.layout.from_timers(self.counts))
        return self.states.copy()

    def words(self) -> np.ndarray:
        states = self.read() if self.timed else self.states
        if self.layout.B > 64:
            return self.layout.planes(states)
        return self.layout.words(states, state_dtype(self.layout.B))

    def decay(self, clear: np.ndarray) -> None:
        if self.timed:
            timer_decay(self.counts, clear)
            return
        success = self.states.success
        _decay(success, np.ascontiguousarray(np.atleast_2d(clear), dtype=np.bool_),
               shares(len(success), _PAIRS))

    def direction(self, region: np.ndarray | int) -> np.ndarray:
        if isinstance(region, (int, np.integer)):     # every cell in one region: a column
            if region == 0 or self.layout.I == 0:
                return np.zeros(len(self.states.fields), dtype=np.int64)
            return self.states.fields[:, int(region) - 1]
        region = np.asarray(region, dtype=np.int64)
        if self.layout.I == 0:
            return np.zeros(len(region), dtype=np.int64)
        codes = self.states.fields[np.arange(len(region)), np.maximum(region, 1) - 1]
        return np.where(region > 0, codes, 0).astype(np.int64)

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        if self.timed:
            timer_detect(self.counts, credit, sets, self.compiled.timer)
            return
        success = self.states.success
        _detect(success, np.asarray(credit), np.asarray(sets, dtype=np.bool_),
                shares(len(success), _PAIRS))

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        if self.timed:
            timer_encounter(self.compiled, self.states.fields, self.counts,
                            self.layout.columns, a, b, listen_a)
            return
        _encounter(self.states.fields, self.states.success, self.layout.columns,
                   np.asarray(a), np.asarray(b), np.asarray(listen_a, dtype=np.bool_),
                   self.listen_when_successful, self.charge, shares(len(a), _PAIRS))

    def tick(self) -> None:
        if self.timed:
            timer_tick(self.counts)

    def home(self, cells: np.ndarray, codes: np.ndarray) -> None:
        if self.compiled.rerandomize:
            counts = self.counts if self.timed else self.states.success.astype(np.int64)
            timer_home(self.states.fields, counts, self.layout.columns, cells, codes)

    def close(self) -> None:
        pass


#: Pairs per block of :func:`_encounter` (a block is one thread's work).
_PAIRS = 1 << 14
#: Pairs ahead whose cells' lines the encounter prefetches (as the gate's exchange does).
_AHEAD = 16


@shared
def _encounter(fields, success, columns, a, b, listen, successful_listen, charge,
               parts):  # pragma: no cover
    """The rule, pair by pair (the pairs of one call share no cell, so shares of them run
    on several threads): field k is taken from the partner whose success bit (column
    ``columns[k]``) is set when one's own is clear or, if ``successful_listen``, when
    listening; with ``charge`` the bit of every field taken is set after."""
    ahead = _ahead(fields, success)
    n = len(a)
    for f in numba.prange(parts):
        lo, hi = f * n // parts, (f + 1) * n // parts
        _pairs(fields, success, columns, a[lo:hi], b[lo:hi], listen[lo:hi], successful_listen,
               ahead)
        if charge:
            _charge(success, columns, a[lo:hi], b[lo:hi], listen[lo:hi], successful_listen)


@jit()
def _ahead(fields, success):  # pragma: no cover
    # Pairs ahead whose cells' lines are prefetched, where the codes pass a core's cache.
    return _AHEAD if fields.nbytes + success.nbytes > PREFETCH_PAST else 0


@jit()
def _pairs(fields, success, columns, a, b, listen, successful_listen,
           ahead):  # pragma: no cover
    # Branch-free (the coins and the success bits are unpredictable), as 0/1 bytes: a
    # field becomes the partner's where ``take`` is 1 (f ^ (f ^ g)·take). The states are
    # C-contiguous (States'), so their flat views address a cell's row for the prefetch.
    one = np.uint8(1)
    listens = np.uint8(successful_listen)
    I, S, n = fields.shape[1], success.shape[1], len(a)
    codes, bits = fields.reshape(-1), success.reshape(-1)
    for i in range(n):
        if ahead and i + ahead < n:
            u, v = a[i + ahead], b[i + ahead]
            prefetch_write(codes, u * I)
            prefetch_write(codes, v * I)
            prefetch_read(bits, u * S)
            prefetch_read(bits, v * S)
        x, y = np.uint64(a[i]), np.uint64(b[i])
        lx = listens & np.uint8(listen[i])
        ly = listens & (np.uint8(listen[i]) ^ one)
        for k in range(I):
            c = columns[k]
            sx, sy = np.uint8(success[x, c]), np.uint8(success[y, c])
            fx, fy = fields[x, k], fields[y, k]
            take_x = sy & ((sx ^ one) | lx)
            take_y = sx & ((sy ^ one) | ly)
            fields[x, k] = fx ^ ((fx ^ fy) * take_x)
            fields[y, k] = fy ^ ((fx ^ fy) * take_y)


@jit()
def _charge(success, columns, a, b, listen, successful_listen):  # pragma: no cover
    # The success bits of the fields :func:`_pairs` took, from the bits before the pair met
    # (the rule reads them, never the charge's): a column read by one field only is set as
    # its take says; the one column every field reads (``whole``, ``teach``) is read once first.
    one = np.uint8(1)
    listens = np.uint8(successful_listen)
    I, S = len(columns), success.shape[1]
    for i in range(len(a)):
        x, y = a[i], b[i]
        lx = listens & np.uint8(listen[i])
        ly = listens & (np.uint8(listen[i]) ^ one)
        for c in range(S if S == I else min(S, 1)):
            sx, sy = np.uint8(success[x, c]), np.uint8(success[y, c])
            success[x, c] = sx | (sy & ((sx ^ one) | lx))
            success[y, c] = sy | (sx & ((sy ^ one) | ly))


@shared
def _detect(success, credit, sets, parts):  # pragma: no cover
    """Every cell's success bits ORed with its credit set, row ``credit[c]`` of ``sets``."""
    blocks = (len(success) + _PAIRS - 1) // _PAIRS
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            lo, hi = blk * _PAIRS, (blk + 1) * _PAIRS
            _detect_block(success[lo:hi], credit[lo:hi], sets)


@jit()
def _detect_block(success, credit, sets):  # pragma: no cover
    for j in range(success.shape[1]):              # a column at a time, so it vectorizes
        for c in range(len(success)):
            success[c, j] |= sets[np.uint64(credit[c]), j]


@shared
def _decay(success, clear, parts):  # pragma: no cover
    """Success bits cleared where ``clear`` (M, S), or its one row (1, S) for every cell."""
    blocks = (len(success) + _PAIRS - 1) // _PAIRS
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            lo, hi = blk * _PAIRS, (blk + 1) * _PAIRS
            _decay_block(success[lo:hi], clear[lo:hi] if len(clear) > 1 else clear)


@jit()
def _decay_block(success, clear):  # pragma: no cover
    # Flat, so that the loops vectorize (a column at a time, strided, they do not); one row
    # clearing every column (p_decay = 1) is a fill.
    bits = success.reshape(-1)
    if len(clear) > 1:
        gone = clear.reshape(-1)
        for i in range(len(bits)):
            bits[i] &= not gone[i]
        return
    S = success.shape[1]
    keep = np.empty(S, dtype=np.bool_)
    for j in range(S):
        keep[j] = not clear[0, j]
    if not keep.any():
        bits[:] = False
        return
    if keep.all():
        return
    for c in range(len(success)):
        for j in range(S):
            success[c, j] &= keep[j]
