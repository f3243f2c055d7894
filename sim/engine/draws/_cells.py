"""The draws of every cell: initial states, physics, and each loop's losses and detections.

Plain functions over arrays (docs/ensemble.md, "Randomness"), each draw a function of its
key and index (:mod:`._stream`), so that any block of cells draws its own numbers on any
thread and the numbers are the same on any number of threads:

- :func:`initial_fields`, :func:`initial_success`: the initial states;
- :func:`bernoulli`: an (M, n) matrix of independent events (decay, flips);
- :func:`execute`: a loop's losses and every slot's detections, from an
  :class:`ExecutionPlan` (:func:`plan_execution`) of its walks' thresholds and credit sets.

A parallel loop's body is a function of its own (``_…_block``), called per block of
cells: inlined into the parallel loop, LLVM leaves scalar loops it vectorizes alone.
Indices are unsigned where they can be, so that no access carries numba's negative-index
check, and loops over random data are branch-free.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .._execution import shares
from .._jit import jit, shared
from ._stream import GAMMA, _mul32, below, mix, uniform

__all__ = ["initial_fields", "fields_of", "initial_success", "bernoulli", "ExecutionPlan",
           "plan_execution", "execute", "ONE"]

#: The threshold of probability 1: a uniform k·2^-53 is below p exactly when k < ⌈p·2^53⌉.
ONE = np.uint64(1 << 53)

#: Cells per block of the per-cell loops (a block's draws, 8 bytes a cell, stay in L1).
_BLOCK = 2048


@jit(parallel=True)
def initial_fields(fields, radix, key, first):  # pragma: no cover
    """Field k of cell c uniform over 0..radix[k] − 1: draw c·I + k of ``key``, row i of
    ``fields`` being cell ``first`` + i (a share of a run's cells).

    fields : (M, I) unsigned, written; radix : (I,) int64, P_k; key : uint64; first : int.
    """
    M = fields.shape[0]
    for blk in numba.prange((M + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        _fields_block(fields[lo:lo + _BLOCK], radix, key, first + lo)


@jit()
def _fields_block(fields, radix, key, first):  # pragma: no cover
    # Cell by cell, field by field, draw c·I + k is the stream's next and is written where
    # it lies, in a loop that vectorizes (Lemire's multiply, no rejection); only where a
    # low word says a draw might be rejected, or a radix is past _mul32's range, is the
    # block drawn again through :func:`below` (the same numbers where none is rejected).
    n, I = fields.shape
    again: np.bool_ = np.bool_(False)
    for k in range(I):
        again |= np.uint64(radix[k]) > np.uint64(0xFFFF_FFFF)
    if not again:
        z = (np.uint64(first) * np.uint64(I) + np.uint64(1)) * GAMMA
        for c in range(n):
            for k in range(I):
                m = np.uint64(radix[k])
                high, low = _mul32(mix(key ^ z), m)
                fields[c, k] = high
                again |= low < m
                z += GAMMA
    if again:
        for c in range(n):
            for k in range(I):
                fields[c, k] = below(key, (first + c) * I + k, radix[k])


@jit()
def fields_of(ids, radix, key):  # pragma: no cover
    """Fields uniform over 0..radix[k] − 1 for the cells ``ids`` only: row i field k is
    draw ids[i]·I + k of ``key``, as :func:`initial_fields` draws it for cell ids[i].

    ids : (n,) integers; radix : (I,) int64; key : uint64. Returns (n, I) int64.

    >>> import numpy as np
    >>> radix, key = np.array([7, 4]), np.uint64(5)
    >>> every = np.zeros((3, 2), np.uint8)
    >>> initial_fields(every, radix, key, 0)
    >>> bool((fields_of(np.array([2, 0]), radix, key) == every[[2, 0]]).all())
    True
    """
    I = len(radix)
    out = np.empty((len(ids), I), dtype=np.int64)
    for i in range(len(ids)):
        for k in range(I):
            out[i, k] = below(key, np.int64(ids[i]) * I + k, radix[k])
    return out


@jit(parallel=True)
def initial_success(success, key, first):  # pragma: no cover
    """Success column j of cell c a fair coin: the top bit of draw c·S + j of ``key``, row
    i of ``success`` being cell ``first`` + i.

    success : (M, S) bool, C-contiguous, written; key : uint64; first : int.
    """
    M = success.shape[0]
    for blk in numba.prange((M + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        _success_block(success[lo:lo + _BLOCK], key, first + lo)


@jit()
def _success_block(success, key, first):  # pragma: no cover
    # Flat, so that one loop writes the bytes in order and vectorizes: column j of cell c
    # is element c·S + j of the block and draw first·S + c·S + j.
    flat = success.reshape(-1).view(np.uint8)
    z = (np.uint64(first) * np.uint64(success.shape[1]) + np.uint64(1)) * GAMMA
    for i in range(len(flat)):
        flat[i] = np.uint8(mix(key ^ z) >> np.uint64(63))
        z += GAMMA


@jit(parallel=True)
def bernoulli(out, p, key, first):  # pragma: no cover
    """``out[i, j]`` set with probability ``p``: draw c·n + j of ``key`` below p, for cell
    c = ``first`` + i.

    out : (M, n) bool, written; p : float64; key : uint64; first : int.
    """
    M, n = out.shape
    for i in numba.prange(M):
        for j in range(n):
            out[i, j] = uniform(key, (first + i) * n + j) < p


class ExecutionPlan(NamedTuple):
    """A loop's execution as :func:`execute` draws it, over K walks and S slots: every
    probability p as its threshold ⌈p·2^53⌉ (uint64).

    survive : (K,) the walk's survival (global p_lost included); detect : (S, K) a slot's
    detection, 0 where the walk has no such slot; credit : (S, K) unsigned, the slot's
    credit set as a row of the run's table of sets (0, the empty set, where none);
    certain : no walk can be lost; live : the slots some walk has (int64, ascending): the
    others cannot hit, so that nothing is drawn for them.

    Then the slots' two-valued form, where ``two`` says every slot has it: slot s's
    (threshold, credit set) pairs as ``lo[s] + bit·d[s]`` and ``set_lo[s] + bit·set_d[s]``
    (wrapping), bit = (``mask[s]`` >> walk) & 1, the form of a slot whose walks (at most
    64) show two pairs at most, as a maze's tables do (a segment holds a target or not).
    (One flat tuple: numba's parallel loops take no tuple inside a tuple.)
    """

    survive: np.ndarray
    detect: np.ndarray
    credit: np.ndarray
    certain: bool
    live: np.ndarray
    two: bool
    lo: np.ndarray
    d: np.ndarray
    mask: np.ndarray
    set_lo: np.ndarray
    set_d: np.ndarray


def plan_execution(survive: np.ndarray, detect: np.ndarray,
                   credit: np.ndarray) -> ExecutionPlan:
    """The :class:`ExecutionPlan` of walks' thresholds ``survive`` (K,) and ``detect``
    (K, S), and credit set rows ``credit`` (K, S).

    >>> plan = plan_execution(np.array([ONE]), np.array([[ONE // 2]]), np.array([[1]]))
    >>> plan.certain, plan.two
    (True, True)
    """
    detect = np.ascontiguousarray(detect.T, dtype=np.uint64)
    credit = np.ascontiguousarray(credit.T)
    live = np.flatnonzero(credit.any(axis=1)).astype(np.int64)
    return ExecutionPlan(np.ascontiguousarray(survive, dtype=np.uint64), detect, credit,
                         bool(np.all(survive >= ONE)), live, *_two_valued(detect, credit))


def execute(alive: np.ndarray, walk: np.ndarray, plan: ExecutionPlan, loss_key: np.uint64,
            detect_key: np.uint64, first: int = 0) -> np.ndarray:
    """One loop's losses and detections: alive cell c survives when draw c of ``loss_key``
    is below ``plan.survive[walk[c]]`` (no draw where no walk can be lost) and, alive,
    hits in slot s when draw c·S + s of ``detect_key`` is below ``plan.detect[s,
    walk[c]]``; element i of the arrays is cell ``first`` + i (a share of a run's cells).

    alive : (M,) bool, updated; walk : (M,) unsigned walk indices. Returns ``hits``, (S, M)
    of the credit rows' type: ``plan.credit[s, walk[c]]`` where cell c hits in slot s,
    else 0. Blocks of cells on the run's threads.

    >>> plan = plan_execution(np.array([ONE]), np.array([[ONE]]), np.array([[1]],
    ...                                                                   dtype=np.uint8))
    >>> alive = np.array([True, False])
    >>> execute(alive, np.zeros(2, np.uint8), plan, np.uint64(1), np.uint64(2)).tolist()
    [[1, 0]]
    """
    S = plan.detect.shape[0]
    hits = (np.empty if len(plan.live) == S else np.zeros)((S, len(alive)),
                                                           dtype=plan.credit.dtype)
    if len(alive):
        _execute(hits, alive, walk, plan, loss_key, detect_key, np.uint64(first),
                 shares(len(alive), _BLOCK))
    return hits


@jit()
def _two_valued(detect, credit):  # pragma: no cover
    """The two-valued form's fields (:class:`ExecutionPlan`) of slot-major thresholds and
    credit rows. A pair with the empty set (0) is read with threshold 0: it hits nothing
    either way."""
    slots, walks = detect.shape
    lo, d, mask = (np.zeros(slots, dtype=np.uint64), np.zeros(slots, dtype=np.uint64),
                   np.zeros(slots, dtype=np.uint64))
    set_lo, set_d = np.zeros(slots, dtype=credit.dtype), np.zeros(slots, dtype=credit.dtype)
    if walks > 64:
        return False, lo, d, mask, set_lo, set_d
    for s in range(slots):
        t0 = detect[s, 0] if credit[s, 0] else np.uint64(0)
        t1, c1, other = t0, credit[s, 0], False
        for j in range(walks):
            t = detect[s, j] if credit[s, j] else np.uint64(0)
            if t == t0 and credit[s, j] == credit[s, 0]:
                continue
            if not other:
                t1, c1, other = t, credit[s, j], True
            elif t != t1 or credit[s, j] != c1:
                return False, lo, d, mask, set_lo, set_d
            mask[s] |= np.uint64(1) << np.uint64(j)
        lo[s], d[s] = t0, t1 - t0
        set_lo[s], set_d[s] = credit[s, 0], c1 - credit[s, 0]
    return True, lo, d, mask, set_lo, set_d


@shared
def _execute(hits, alive, walk, plan, loss_key, detect_key, first, parts):  # pragma: no cover
    # ``parts`` shares of the blocks, one a thread (numba's own count here would make the
    # function uncacheable).
    blocks = (len(alive) + _BLOCK - 1) // _BLOCK
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            _execute_block(hits, alive, walk, plan, loss_key, detect_key, blk, first)


@jit()
def _execute_block(hits, alive, walk, plan, loss_key, detect_key, blk, cell):  # pragma: no cover
    a, b = blk * _BLOCK, min(len(alive), (blk + 1) * _BLOCK)
    drawn = np.empty(b - a, dtype=np.uint64)
    slots = np.uint64(plan.detect.shape[0])
    if not plan.certain:
        _uniform_bits(drawn, loss_key, cell + np.uint64(a), np.uint64(1))
        _losses(alive[a:b], walk[a:b], plan.survive, drawn)
    for s in plan.live:
        first = (cell + np.uint64(a)) * slots + np.uint64(s)
        if plan.two:
            _hits_two_valued(hits[s, a:b], alive[a:b], walk[a:b], detect_key, first, slots,
                             plan, s)
        else:
            _uniform_bits(drawn, detect_key, first, slots)
            _hits(hits[s, a:b], alive[a:b], walk[a:b], drawn, plan.detect[s], plan.credit[s])


@jit()
def _losses(alive, walk, survive, drawn):  # pragma: no cover
    # Its own function, not inlined into the parallel loop: there LLVM would not vectorize.
    for c in range(len(alive)):
        alive[c] = alive[c] & (drawn[c] < survive[np.uint64(walk[c])])


@jit()
def _hits(row, alive, walk, drawn, table, sets):  # pragma: no cover
    for c in range(len(alive)):
        j = np.uint64(walk[c])
        row[c] = sets[j] * (alive[c] & (drawn[c] < table[j]))


@jit()
def _hits_two_valued(row, alive, walk, key, first, step, plan, s):  # pragma: no cover
    # The draw (as :func:`_uniform_bits`) and slot s's two-valued look-up in one loop that
    # vectorizes: choices by masks, not multiplies (a 64-bit multiply is several
    # instructions a lane in AVX2), and a slot whose walks share one pair (mask 0) a loop
    # of its own that reads no walks.
    lo, d, mask, set_lo, set_d = plan.lo[s], plan.d[s], plan.mask[s], plan.set_lo[s], \
        plan.set_d[s]
    z, delta = (first + np.uint64(1)) * GAMMA, step * GAMMA
    u = row.dtype.type
    if mask == np.uint64(0):
        for c in range(len(alive)):
            x = mix(key ^ z) >> np.uint64(11)
            z += delta
            row[c] = set_lo & (u(0) - u(alive[c] & (x < lo)))
        return
    for c in range(len(alive)):
        x = mix(key ^ z) >> np.uint64(11)
        z += delta
        which = (mask >> np.uint64(walk[c])) & np.uint64(1)
        hit = alive[c] & (x < lo + (d & (np.uint64(0) - which)))
        row[c] = (set_lo + (set_d & (u(0) - u(which)))) & (u(0) - u(hit))


@jit()
def _uniform_bits(out, key, first, step):  # pragma: no cover
    """``out[c]`` = the top 53 bits of draw first + c·step of ``key``: mix(key XOR z) with
    z = (first + c·step + 1)·γ kept as a sum, so the loop multiplies only in ``mix``."""
    z = (first + np.uint64(1)) * GAMMA
    delta = step * GAMMA
    for c in range(len(out)):
        out[c] = mix(key ^ z) >> np.uint64(11)
        z += delta
