"""The harness's draws, compiled: each one a function of its key and index (:mod:`._stream`).

Plain functions over arrays, one per phase of a loop (docs/ensemble.md, "Randomness"):

- :func:`initial_fields`, :func:`initial_success`: the initial states;
- :func:`bernoulli`: an (M, n) matrix of independent events (decay, flips);
- :func:`add_codes`: a cell's walk index, one intersection's ``direction`` codes at a time;
- :func:`execution`: the execution's losses and every slot's detections;
- :func:`alive_ids`, :func:`match`: the alive cells, and the matching of them (who of
  them meets, and who listens, is :mod:`._meetings`').

Loops over cells run on several threads (``prange``) wherever cells are independent;
as every draw depends on its key and index only, any number of threads gives the same
numbers. The matching's draws run on several threads too; only its swaps are sequential
(each step depends on the last), so :func:`execution` can make a matching beside its own
draws: one thread swaps while the others draw. It can also count the last loop's record
(:mod:`._histogram`) beside them, so that the loop has one parallel region fewer and its
threads balance their work between the three.

A parallel loop's body is a function of its own (``_…_block``), called per block of
cells: inlined into the parallel loop, LLVM leaves loops scalar that it vectorizes
alone. Indices are unsigned where they can be, so that no access carries numba's
negative-index check, and the loops are branch-free where the data are random.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ._histogram import NO_COUNTING, Counting, copies, count_block, count_into
from ._jit import (
    PREFETCH_PAST,
    claim,
    jit,
    next_block,
    prefetch_write,
    publish,
    published,
    threads_past,
)
from ._stream import GAMMA, _mul32, below, mix, uniform

__all__ = ["initial_fields", "initial_success", "bernoulli", "add_codes", "execution", "Matching",
           "ExecutionPlan", "plan_execution", "execute_plan", "alive_ids", "match"]


#: Cells per block of the per-cell loops (:func:`execution`'s draws, 8 bytes a cell,
#: stay in L1).
_BLOCK = 2048
#: Steps ahead whose ids the matching's swaps prefetch (measured best from 32 to 64), where
#: the ids pass :data:`~._jit.PREFETCH_PAST` bytes.
_AHEAD = 32


@jit(parallel=True)
def initial_fields(fields, radix, key):  # pragma: no cover
    """Field k of cell c uniform over 0..radix[k] − 1: draw c·I + k of ``key`` (as
    :func:`~._stream.below`), block by block of cells on several threads."""
    M = fields.shape[0]
    for blk in numba.prange((M + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        _fields_block(fields[lo:lo + _BLOCK], radix, key, lo)


@jit()
def _fields_block(fields, radix, key, first):  # pragma: no cover
    # A field at a time: Lemire's multiply in a loop that vectorizes, then :func:`below`
    # again (with its rejection) where a low word says it might reject, or for all where
    # the radix is past _mul32's range.
    n, I = fields.shape
    column = np.empty(n, dtype=np.uint64)
    for k in range(I):
        m = np.uint64(radix[k])
        again = m > np.uint64(0xFFFF_FFFF)
        if not again:
            z = (np.uint64(first) * np.uint64(I) + np.uint64(k + 1)) * GAMMA
            for c in range(n):
                high, low = _mul32(mix(key ^ z), m)
                column[c] = high
                again |= low < m
                z += np.uint64(I) * GAMMA
        if again:
            for c in range(n):
                column[c] = below(key, (first + c) * I + k, radix[k])
        for c in range(n):
            fields[c, k] = column[c]


@jit(parallel=True)
def initial_success(success, key):  # pragma: no cover
    """Success column j of cell c a fair coin: draw c·S + j of ``key`` (its top bit)."""
    M = success.shape[0]
    for blk in numba.prange((M + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        _success_block(success[lo:lo + _BLOCK], key, lo)


@jit()
def _success_block(success, key, first):  # pragma: no cover
    # Flat: column j of cell c is element c·S + j of the block and draw first·S + c·S + j,
    # so one loop writes the bytes in order and vectorizes (column by column, S apart,
    # it did not: 2.4 -> 1.25 ms at 10^6 cells and S = 2), its (i + 1)·γ kept as a sum.
    flat = success.reshape(-1).view(np.uint8)
    z = (np.uint64(first) * np.uint64(success.shape[1]) + np.uint64(1)) * GAMMA
    for i in range(len(flat)):
        flat[i] = np.uint8(mix(key ^ z) >> np.uint64(63))
        z += GAMMA


@jit(parallel=True)
def bernoulli(out, p, key):  # pragma: no cover
    """``out[c, j]`` set with probability ``p``: draw c·n + j of ``key`` below p."""
    M, n = out.shape
    for c in numba.prange(M):
        for j in range(n):
            out[c, j] = uniform(key, c * n + j) < p


@jit(parallel=True)
def add_codes(walk, code, share, first):  # pragma: no cover
    """``walk[c] += share[code[c]]`` (``=`` when ``first``, so that the index needs no
    zeroing): one intersection's share of the walk index, (code mod P_k) · W_k, looked up
    for every code the ``direction`` output can show."""
    for blk in numba.prange((len(walk) + _BLOCK - 1) // _BLOCK):
        lo, hi = blk * _BLOCK, (blk + 1) * _BLOCK
        _add_codes(walk[lo:hi], code[lo:hi], share, first)


#: Codes up to which :func:`add_codes` selects each code's share by comparisons.
_SELECTED = 16


@jit()
def _add_codes(walk, code, share, first):  # pragma: no cover
    # Outside the parallel loop, with an unsigned index: so it compiles tight. A short
    # table, the codes side by side in memory, is a pass per code, each a compare and a
    # multiply that vectorize (twice as fast as the look-up, which LLVM leaves scalar;
    # over a column of the model's fields, strided, many times slower).
    if len(share) <= _SELECTED and code.strides[0] == code.itemsize:
        if first:
            walk[:] = 0
        for v in range(len(share)):
            s, at = share[v], code.dtype.type(v)
            for c in range(len(walk)):
                walk[c] += s * (code[c] == at)
        return
    if first:
        for c in range(len(walk)):
            walk[c] = share[np.uint64(code[c])]
    else:
        for c in range(len(walk)):
            walk[c] += share[np.uint64(code[c])]


class Matching(NamedTuple):
    """A matching for :func:`execution` to make beside its draws: ``ids`` (of ``base``'s
    type, as long as it is) becomes :func:`match`'s matching of ``base`` (an empty
    ``base``: of 0, 1, …, len(ids) − 1) with keys ``leftout`` and ``key``; ``positions``,
    len(ids) // 2 of the same type, holds its steps' draws. Both are arrays a caller
    keeps from loop to loop: fresh ones cost their pages' first touch on the swapping
    thread (at 10^7 cells, 3.5 ms a loop)."""

    ids: np.ndarray
    positions: np.ndarray
    base: np.ndarray
    leftout: np.uint64
    key: np.uint64


def execution(hits: np.ndarray, alive: np.ndarray, walk: np.ndarray, survive: np.ndarray,
              detect: np.ndarray, credit: np.ndarray, loss_key: np.uint64,
              detect_key: np.uint64,
              matching: Matching | None = None, count: Counting | None = None) -> bool:
    """One loop's losses and detections, every probability p given as its threshold
    ⌈p·2^53⌉ (a uniform is below p exactly when its top 53 bits are below that): alive
    cell c survives when draw c of ``loss_key`` is below ``survive[walk[c]]``, and, alive,
    hits in slot s when draw c·slots + s of ``detect_key`` is below ``detect[walk[c], s]``;
    ``hits[s, c]`` is then its credit set ``credit[walk[c], s]``, else 0 (empty). A draw
    with a threshold of 0 or 2^53 decides as it would undrawn.

    With a :class:`Matching`, its ``ids`` are also made :func:`match`'s matching: on
    several threads one thread swaps while the others draw, and then draws with them
    (a loop's only sequential work runs beside its widest, instead of after it). With a
    :class:`~._histogram.Counting` of the cells as ``alive`` holds them now, its blocks
    are counted too (before the losses, where a cell can be lost).

    Block by block of cells, on several threads (each takes its own share of the blocks,
    then, as it comes free, what is left of the others': :func:`~._jit.next_block`),
    branch-free. Where a slot's walks (at most 64) show two (threshold, credit
    set) pairs at most, as a maze's tables do (a segment holds a target or not), the pair
    is told by one bit of a mask, ``(mask >> walk) & 1``: then the draws and the look-ups
    are one loop that vectorizes, with no gather (LLVM makes none here). Else a block's
    draws come first, in a loop that vectorizes (the multiplies are the cost), then the
    look-ups against them, by slot (``detect.T``), so that each look-up reads one row.
    Where no walk can be lost (every threshold 2^53), no loss is drawn; returns whether
    that is so (and so no cell was lost)."""
    return execute_plan(hits, alive, walk, plan_execution(survive, detect, credit), loss_key,
                        detect_key, matching, count)


class ExecutionPlan(NamedTuple):
    """What :func:`execution` derives from its walks' thresholds and credit sets, made
    once by :func:`plan_execution` for a run whose walks' facts hold from loop to loop
    (a small ensemble's loop took a tenth of its time to derive them again): whether no
    walk can be lost, the thresholds and sets slot-major, and their two-valued form."""

    certain: bool
    survive: np.ndarray
    detect: np.ndarray
    credit: np.ndarray
    coded: tuple


def plan_execution(survive: np.ndarray, detect: np.ndarray,
                   credit: np.ndarray) -> ExecutionPlan:
    """The :class:`ExecutionPlan` of :func:`execution`'s ``survive``, ``detect`` and
    ``credit``."""
    detect, credit = np.ascontiguousarray(detect.T), np.ascontiguousarray(credit.T)
    return ExecutionPlan(bool(np.all(survive >= np.uint64(1 << 53))), survive, detect,
                         credit, _two_valued(detect, credit))


def execute_plan(hits: np.ndarray, alive: np.ndarray, walk: np.ndarray, plan: ExecutionPlan,
                 loss_key: np.uint64, detect_key: np.uint64,
                 matching: Matching | None = None, count: Counting | None = None) -> bool:
    """:func:`execution` from its :class:`ExecutionPlan`."""
    if matching is None:
        none = np.empty(0, dtype=np.int32)
        matching = Matching(none, none, none, np.uint64(0), np.uint64(0))
    ids, positions, base, leftout, key = matching
    # The kernel indexes these unchecked: their shapes are checked here.
    if (len(positions) != len(ids) // 2 or len(base) not in (0, len(ids))
            or not ids.dtype == positions.dtype == base.dtype):
        raise ValueError(f"A matching of {len(ids)} ids takes {len(ids) // 2} positions and "
                         f"0 or {len(ids)} base ids of one type, not {len(positions)} and "
                         f"{len(base)}")
    count = NO_COUNTING if count is None else count
    if len(count.counts) and (len(count.words) != len(alive) or count.chunk < 1
                              or count.counts.shape[1] != copies(count.counts.shape[2] - 1)
                              or len(count.counts) != -(-len(alive) // count.chunk)):
        raise ValueError(f"A count beside an execution of {len(alive)} cells takes a word "
                         f"a cell, not {len(count.words)}, in blocks that cover them")
    certain = plan.certain
    if not certain and len(count.counts):      # counted before any cell can be lost
        count_into(count, alive)
        count = NO_COUNTING
    _execution(hits, alive, walk, plan.survive, plan.detect, plan.credit, loss_key,
               detect_key, certain, *plan.coded, ids, base, np.uint64(leftout), np.uint64(key),
               positions, np.zeros(-(-len(positions) // _STEPS), np.int64),
               np.zeros(1, dtype=np.int64), *count, threads_past(len(alive), _BLOCK))
    return certain


@jit()
def _two_valued(detect, credit):  # pragma: no cover
    """Per slot s (a row), its pairs (``detect[s, j]``, ``credit[s, j]``) as ``lo + bit·d``
    and ``set_lo + bit·set_d`` (wrapping) with bit = (mask >> j) & 1, and whether every
    slot has two pairs at most over 64 walks at most (else the rest is unused). A pair
    with the empty set (0) is read with threshold 0: it hits nothing either way."""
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


@jit(parallel=True)
def _execution(hits, alive, walk, survive, detect, credit, loss_key, detect_key, certain,
               coded, lo, d, mask, set_lo, set_d, ids, base, leftout, key, positions,
               drawn, claims, words, chunk, counts, everyone, tasks):  # pragma: no cover
    # One task a thread (``tasks`` given: numba's own count here makes the function
    # uncacheable). With a matching, the first swaps it while the others draw its runs'
    # positions (:func:`_beside`); then each takes blocks of cells, then blocks of the
    # count (none where ``counts`` is empty), its own share first (:func:`next_block`:
    # the cells whose walks, states and alive flags the last loops over them left in
    # its core's cache, as the next will look for its hits there), then the others'.
    blocks = (len(alive) + _BLOCK - 1) // _BLOCK
    taken = np.zeros(blocks + len(counts), dtype=np.int64)
    cells, counted = taken[:blocks], taken[blocks:]
    for task in numba.prange(tasks):
        if len(ids):
            _beside(task, ids, base, leftout, key, positions, drawn, claims)
        blk, k, i = next_block(cells, task, tasks, 0, 0)
        while blk >= 0:
            _execution_block(hits, alive, walk, survive, detect, credit, loss_key,
                             detect_key, certain, coded, lo, d, mask, set_lo, set_d, blk)
            blk, k, i = next_block(cells, task, tasks, k, i)
        blk, k, i = next_block(counted, task, tasks, 0, 0)
        while blk >= 0:
            count_block(words, alive, chunk, counts, everyone, blk)
            blk, k, i = next_block(counted, task, tasks, k, i)


@jit()
def _execution_block(hits, alive, walk, survive, detect, credit, loss_key, detect_key,
                     certain, coded, lo, d, mask, set_lo, set_d, blk):  # pragma: no cover
    a, b = blk * _BLOCK, min(len(alive), (blk + 1) * _BLOCK)
    drawn = np.empty(b - a, dtype=np.uint64)
    if not certain:
        _losses(alive[a:b], walk[a:b], survive, loss_key, drawn, a)
    for s in range(detect.shape[0]):
        first = np.uint64(a) * np.uint64(detect.shape[0]) + np.uint64(s)
        if coded:
            _hits_coded(hits[s, a:b], alive[a:b], walk[a:b], detect_key, first,
                        np.uint64(detect.shape[0]), lo[s], d[s], mask[s], set_lo[s],
                        set_d[s])
        else:
            _uniform_bits(drawn, detect_key, first, np.uint64(detect.shape[0]))
            _hits(hits[s, a:b], alive[a:b], walk[a:b], drawn, detect[s], credit[s])


@jit()
def _losses(alive, walk, survive, key, drawn, lo):  # pragma: no cover
    # Its own function, not inlined into the parallel loop: there LLVM would not vectorize
    # the draws. Indices unsigned, so no look-up carries a negative-index check.
    _uniform_bits(drawn, key, np.uint64(lo), np.uint64(1))
    for c in range(len(alive)):
        alive[c] = alive[c] & (drawn[c] < survive[np.uint64(walk[c])])


@jit()
def _hits(row, alive, walk, drawn, table, sets):  # pragma: no cover
    for c in range(len(alive)):
        j = np.uint64(walk[c])
        row[c] = sets[j] * (alive[c] & (drawn[c] < table[j]))


@jit()
def _hits_coded(row, alive, walk, key, first, step, lo, d, mask, set_lo,
                set_d):  # pragma: no cover
    # The draw (as :func:`_uniform_bits`) and the two-valued look-up in one loop, its
    # choices masks, not multiplies (a 64-bit multiply is several instructions a lane in
    # AVX2), and a slot whose walks share one pair (mask 0) its own loop, which reads no
    # walks: at 10^6 cells, two slots, 2.4 -> 1.65 ms.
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


@jit(parallel=True)
def _flags_count(alive, chunk):  # pragma: no cover
    chunks = (len(alive) + chunk - 1) // chunk
    counts = np.zeros(chunks + 1, dtype=np.int64)
    for b in numba.prange(chunks):
        counts[b + 1] = _count(alive[b * chunk:(b + 1) * chunk])
    return counts


@jit()
def _count(alive):  # pragma: no cover
    # Outside the parallel loop, as bytes, so that the sum vectorizes.
    n = np.int64(0)
    for c in range(len(alive)):
        n += np.uint8(alive[c])
    return n


@jit(parallel=True)
def _flags_fill(alive, chunk, starts, ids):  # pragma: no cover
    for b in numba.prange(len(starts) - 1):
        lo = b * chunk
        _fill(alive[lo:lo + chunk], lo, ids[starts[b]:starts[b + 1]])


@jit()
def _fill(alive, first, ids):  # pragma: no cover
    if len(ids) == len(alive):                     # all alive (no loss): a range
        for c in range(len(alive)):
            ids[c] = first + c
        return
    last = len(alive) - 1
    while last >= 0 and not alive[last]:
        last -= 1
    n = np.int64(0)
    for c in range(last + 1):                      # branch-free: a dead cell's id is
        ids[n] = first + c                         # overwritten by the next alive one
        n += np.uint8(alive[c])


def alive_ids(alive: np.ndarray) -> np.ndarray:
    """The indices of the alive cells, ascending, as int32 (int64 past 2^31 cells)."""
    chunk = 1 << 16
    starts = np.cumsum(_flags_count(alive, chunk))
    ids = np.empty(int(starts[-1]), dtype=np.int32 if len(alive) < 1 << 31 else np.int64)
    _flags_fill(alive, chunk, starts, ids)
    return ids


#: Matching steps whose draws :func:`match` makes at once (256 KiB of positions).
_STEPS = 1 << 16


def match(ids: np.ndarray, leftout: np.uint64, key: np.uint64) -> None:
    """Reorder ``ids`` in place so that (ids[2p], ids[2p + 1]) are a uniformly random
    perfect matching of them (with an odd count, the last is left out, chosen uniformly
    by draw 0 of ``leftout``): for i = m − 1, m − 3, …, 1 the cell at i is paired with
    position j, uniform in [0, i) by draw i of ``key``, which moves to i − 1.

    The steps depend on each other only through ``ids``, their draws not at all: so
    the draws of a run of steps are made first (the first run's on several threads),
    and the swaps then follow in order, one thread swapping a run while another draws
    the next run's (on one thread, in turn)."""
    n = len(ids)
    if n % 2 == 1:
        _leave_out(ids, leftout)
        n -= 1
    if n < 2:
        return
    positions = np.empty((2, min(_STEPS, n // 2)), dtype=ids.dtype)
    _positions(positions[0], key, n - 1)
    _overlapped(ids, positions, key, n - 1)


@jit(parallel=True)
def _overlapped(ids, positions, key, top):  # pragma: no cover
    # Run r's swaps (from positions[r % 2], drawn already) on one thread while run r + 1's
    # positions are drawn on another, into the other row.
    runs = (top + 2 * _STEPS - 1) // (2 * _STEPS)
    for r in range(runs):
        at, after = top - 2 * _STEPS * r, top - 2 * _STEPS * (r + 1)
        for task in numba.prange(2):
            if task == 0:
                _swaps(ids, positions[r % 2, :min(_STEPS, (at + 1) // 2)], at)
            elif after > 0:
                out = positions[(r + 1) % 2, :min(_STEPS, (after + 1) // 2)]
                for lo in range(0, len(out), _BLOCK):
                    _positions_block(out[lo:lo + _BLOCK], key, after - 2 * lo)


@jit()
def _beside(task, ids, base, leftout, key, positions, drawn, claims):  # pragma: no cover
    """:func:`match`'s matching of ``base`` (an empty ``base``: of 0, 1, …) into ``ids``,
    made by the parallel loop's tasks together: task 0 copies ``base``, leaves one out and
    swaps, run by run of :data:`_STEPS` steps, each once its positions are drawn; the
    others draw the runs not yet claimed (``claims``), flagging each in ``drawn``. Task 0
    draws a run itself rather than wait on one no one has claimed, and waits only on one
    claimed, and so being drawn: the result is :func:`match`'s on any number of threads,
    one included. (Copying ``base`` on several threads was measured slower: the swaps
    then fetch half the lines from the other core.)"""
    if task:
        _draw_runs(positions, drawn, key, claims, len(drawn))
        return
    if len(base):
        ids[:] = base
    else:
        for c in range(len(ids)):
            ids[c] = c
    if len(ids) % 2 == 1:
        _leave_out(ids, leftout)
    top = 2 * len(positions) - 1
    for r in range(len(drawn)):
        while not published(drawn, r):
            _draw_runs(positions, drawn, key, claims, 1)   # or run r is being drawn: wait
        lo = r * _STEPS
        _swaps(ids, positions[lo:lo + _STEPS], top - 2 * lo)


@jit()
def _draw_runs(positions, drawn, key, claims, most):  # pragma: no cover
    # Up to ``most`` runs not yet claimed, their positions drawn and flagged.
    top, done = 2 * len(positions) - 1, 0
    while done < most:
        r = claim(claims)
        if r >= len(drawn):
            return
        out = positions[r * _STEPS:(r + 1) * _STEPS]
        for lo in range(0, len(out), _BLOCK):
            _positions_block(out[lo:lo + _BLOCK], key, top - 2 * (r * _STEPS + lo))
        publish(drawn, r)
        done += 1


@jit()
def _leave_out(ids, key):  # pragma: no cover
    j = below(key, 0, len(ids))
    ids[j], ids[len(ids) - 1] = ids[len(ids) - 1], ids[j]


@jit(parallel=True)
def _positions(out, key, top):  # pragma: no cover
    """Step t of a run from i = ``top`` down: i = top − 2t pairs with draw i below i."""
    for blk in numba.prange((len(out) + _BLOCK - 1) // _BLOCK):
        lo = blk * _BLOCK
        _positions_block(out[lo:lo + _BLOCK], key, top - 2 * lo)


@jit()
def _positions_block(out, key, top):  # pragma: no cover
    # Lemire's multiply for every step in a loop that vectorizes, then :func:`below` again
    # (with its rejection) for the rare steps whose low word says it might reject.
    if top >= 1 << 32:                       # past _mul32's range (never at 2^31 cells)
        for t in range(len(out)):
            out[t] = below(key, top - 2 * t, top - 2 * t)
        return
    again = False
    z, step = (np.uint64(top) + np.uint64(1)) * GAMMA, np.uint64(2) * GAMMA
    for t in range(len(out)):
        i = np.uint64(top - 2 * t)
        high, low = _mul32(mix(key ^ z), i)     # draw i of key, its (i + 1)·γ as a sum
        out[t] = high
        again |= low < i                        # an OR (1.4 µs a block; counted, 1.9)
        z -= step
    if again:
        for t in range(len(out)):
            i = top - 2 * t
            out[t] = below(key, i, i)


@jit()
def _swaps(ids, positions, top):  # pragma: no cover
    # The positions are drawn already: their lines are prefetched some steps ahead, where
    # ids pass a core's cache (in it, the prefetches only cost).
    ahead = _AHEAD if ids.nbytes > PREFETCH_PAST else 0
    for t in range(len(positions)):
        if ahead and t + ahead < len(positions):
            prefetch_write(ids, positions[t + ahead])
        i, j = top - 2 * t, positions[t]
        ids[j], ids[i - 1] = ids[i - 1], ids[j]
