"""The draws of a transit step (docs/transit.md): who dwells, every move's loss and
detections, and who meets at each node.

Plain kernels over the cells' :class:`Positions`, each draw a function of its key and
index (:mod:`._stream`), so that every backend sees the same numbers on any number of
threads:

- :func:`leaving`: each cell at a node dwells (draw c of ``dwell``) or leaves, and the
  ``region`` its logic is asked at (its node's intersection number);
- :func:`move`: each leaving cell's branch, the detection of the segment it ends (draw
  2c of ``detect``), its edge; each arrival's loss (draw c of ``loss``) and, at start,
  the detection of its last segment (draw 2c + 1) and the loop's end;
- :func:`at_nodes`: the alive cells at the nodes where cells meet, grouped by node;
- :func:`node_matchings`: a uniformly random matching at each node, pair q (numbered
  node by node) meeting on draw q of ``meet``, its first listening on coin q of
  ``listen``;
- :func:`node_pairs`: every pair at each node in a uniformly random order (the authors'),
  numbered and drawn the same way.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .._jit import jit
from ._stream import below, coin, draw, subkey, uniform

__all__ = ["Positions", "Moved", "positions_at_start", "leaving", "move", "at_nodes",
           "node_matchings", "node_pairs"]


class Positions(NamedTuple):
    """Where M cells are: ``node`` (M,) int64 the node each is at or bound for, ``left``
    (M,) int64 the steps left on its edge (0: at the node), ``first`` (M,) int64 the first
    node of its segment, ``opened`` (M, W) uint64 its open scopes (its segment's credit
    set, bit k − 1 of word (k − 1) // 64), ``loops`` (M,) int64 the loops it completed."""

    node: np.ndarray
    left: np.ndarray
    first: np.ndarray
    opened: np.ndarray
    loops: np.ndarray


class Moved(NamedTuple):
    """What a step's moves did: ``credited`` (M, W) uint64 the credit sets each cell
    detected in (its segments' that ended and hit), ``arrived`` (M,) bool the cells whose
    loop ended at start."""

    credited: np.ndarray
    arrived: np.ndarray


def positions_at_start(cells: int, start: int, words: int) -> Positions:
    """Every cell at ``start``, no scope open, no loop completed.

    >>> positions_at_start(3, 0, 1).node.tolist()
    [0, 0, 0]
    """
    return Positions(np.full(cells, start, dtype=np.int64), np.zeros(cells, dtype=np.int64),
                     np.full(cells, start, dtype=np.int64),
                     np.zeros((cells, words), dtype=np.uint64),
                     np.zeros(cells, dtype=np.int64))


@jit(parallel=True)
def leaving(plan, at, alive, key, region):  # pragma: no cover
    """Which cells leave their node this step: alive, at a node (``at.left`` 0), and not
    dwelling (draw c of ``key`` below the node's ``plan.dwell``; undrawn at 0). Writes
    ``region`` (M,) uint32, a leaving cell's node's intersection number (0 else), and
    returns (M,) bool.

    plan : TransitPlan; at : Positions; alive : (M,) bool; key : uint64.
    """
    M = len(alive)
    out = np.zeros(M, dtype=np.bool_)
    for c in numba.prange(M):
        region[c] = 0
        if alive[c] and at.left[c] == 0:
            u = at.node[c]
            t = plan.dwell[u]
            stays = t > 0 and (draw(key, c) >> np.uint64(11)) < t
            out[c] = not stays
            if not stays:
                region[c] = plan.number[u]
    return out


# One thread: a parallel loop here left some of the positions its callees wrote unwritten.
@jit()
def move(plan, at, alive, codes, going, reach, hit_miss, keys, moved):  # pragma: no cover
    """One step's moves, in place (see the module docstring); returns the cells lost.

    plan : TransitPlan; at : Positions, updated; alive : (M,) bool, updated; codes : (M,)
    unsigned, each leaving cell's ``direction``; going : (M,) bool, from :func:`leaving`;
    reach : (N,) int64, :func:`~cellsynth.sim.engine.walks._transit.target_reach` of the
    step's targets; hit_miss : (2,) uint64, the thresholds of 1 − p_fn and p_fp; keys :
    (2,) uint64, the step's ``loss`` and ``detect``; moved : Moved, written.
    """
    M, W = at.opened.shape
    lost = 0
    for c in numba.prange(M):
        for w in range(W):
            moved.credited[c, w] = 0
        moved.arrived[c] = False
        if not alive[c]:
            continue
        if going[c]:
            _depart(plan, at, c, codes[c], reach, hit_miss, keys[1], moved)
        if at.left[c] > 0:
            at.left[c] -= 1
            if at.left[c] == 0 and not _arrive(plan, at, c, reach, hit_miss, keys, moved):
                alive[c] = False
                lost += 1
                for w in range(W):
                    moved.credited[c, w] = 0
    return lost


@jit()
def _depart(plan, at, c, code, reach, hit_miss, key, moved):  # pragma: no cover
    # The walker's move (walks/_nodes.py, _walk_block) for one cell: a cut where an
    # intersection is left, at start, or where an open scope closes; the segment it ends
    # detected (if a scope is open) against the targets now; then its scopes updated.
    W = at.opened.shape[1]
    u = at.node[c]
    k = plan.number[u]
    branch = np.uint64(code) % np.uint64(plan.degree[u]) if k > 0 else np.uint64(0)
    v = plan.succ[u, branch]
    cut = k > 0 or u == plan.start
    any_open = False
    for w in range(W):
        any_open |= at.opened[c, w] != 0
        if plan.scope:
            cut |= (at.opened[c, w] & plan.closes[v, w]) != 0
    if cut and any_open:
        _detect(at, c, reach[at.first[c]] >= plan.end[u], hit_miss, key, 2 * c, moved)
    if k > 0:
        if not plan.scope:
            for w in range(W):
                at.opened[c, w] = 0
        at.opened[c, (k - 1) >> 6] |= np.uint64(1) << np.uint64((k - 1) & 63)
    if plan.scope:
        for w in range(W):
            at.opened[c, w] &= ~plan.closes[v, w]
    if cut:
        at.first[c] = v
    at.node[c] = v
    at.left[c] = plan.length[u, branch]


@jit()
def _arrive(plan, at, c, reach, hit_miss, keys, moved):  # pragma: no cover
    # Entering a node: lost (draw c of the loss key), or at start the loop's last segment
    # detected (under scope every scope has closed by then) and the loop ended.
    v = at.node[c]
    if (draw(keys[0], c) >> np.uint64(11)) >= plan.keep[v]:
        return False
    if v == plan.start:
        W = at.opened.shape[1]
        any_open = False
        for w in range(W):
            any_open |= at.opened[c, w] != 0
        if any_open:
            _detect(at, c, reach[at.first[c]] >= 0, hit_miss, keys[1], 2 * c + 1, moved)
        for w in range(W):
            at.opened[c, w] = 0
        at.first[c] = v
        at.loops[c] += 1
        moved.arrived[c] = True
    return True


@jit()
def _detect(at, c, hit, hit_miss, key, i, moved):  # pragma: no cover
    t = hit_miss[0] if hit else hit_miss[1]
    if (draw(key, i) >> np.uint64(11)) < t:
        for w in range(at.opened.shape[1]):
            moved.credited[c, w] |= at.opened[c, w]


@jit()
def at_nodes(plan, at, alive):  # pragma: no cover
    """The alive cells at nodes where cells meet (``plan.meets``), grouped by node in node
    order, ascending within a node: returns (ids (n,) int64, offsets (N + 1,) int64), node
    u's cells ``ids[offsets[u]:offsets[u + 1]]``."""
    N, M = len(plan.meets), len(alive)
    offsets = np.zeros(N + 1, dtype=np.int64)
    for c in range(M):
        if alive[c] and at.left[c] == 0 and plan.meets[at.node[c]]:
            offsets[at.node[c] + 1] += 1
    for u in range(N):
        offsets[u + 1] += offsets[u]
    ids = np.empty(offsets[N], dtype=np.int64)
    fill = offsets[:N].copy()
    for c in range(M):
        if alive[c] and at.left[c] == 0 and plan.meets[at.node[c]]:
            ids[fill[at.node[c]]] = c
            fill[at.node[c]] += 1
    return ids, offsets


@jit()
def node_matchings(ids, offsets, keys, p_meet):  # pragma: no cover
    """At each node u, a uniformly random matching of its cells (``ids`` grouped by
    ``offsets``, reordered in place) drawn as :func:`~._matching.match` draws one, with
    node u's keys (draw u of ``leftout`` and of ``match``); pair q, numbered node by node,
    meets on draw q of ``meet`` below ``p_meet`` (every pair at 1), its first listening
    on coin q of ``listen``. ``keys`` (4,): leftout, match, listen, meet. Returns
    (a, b, listen_a)."""
    n = 0
    for u in range(len(offsets) - 1):
        n += (offsets[u + 1] - offsets[u]) // 2
    a = np.empty(n, dtype=np.int64)
    b = np.empty(n, dtype=np.int64)
    listen = np.empty(n, dtype=np.bool_)
    q, m = 0, 0
    for u in range(len(offsets) - 1):
        group = ids[offsets[u]:offsets[u + 1]]
        size = len(group)
        if size < 2:
            continue
        if size % 2 == 1:
            j = below(subkey(keys[0], u), 0, size)
            group[j], group[size - 1] = group[size - 1], group[j]
            size -= 1
        key = subkey(keys[1], u)
        for i in range(size - 1, 0, -2):
            j = below(key, i, i)
            group[j], group[i - 1] = group[i - 1], group[j]
        for p in range(size // 2):
            if p_meet >= 1.0 or uniform(keys[3], q) < p_meet:
                a[m], b[m], listen[m] = group[2 * p], group[2 * p + 1], coin(keys[2], q)
                m += 1
            q += 1
    return a[:m], b[:m], listen[:m]


@jit()
def node_pairs(ids, offsets, keys, p_meet):  # pragma: no cover
    """At each node u, every pair of its cells (i < j by position in ``ids``, listed
    row by row) in a uniformly random order: a Fisher–Yates shuffle, position i from the
    last down swapped with draw i of node u's key (draw u of ``order``) below i + 1. Pair
    q, numbered node by node in that order, meets and listens as in
    :func:`node_matchings`. ``keys`` (3,): order, listen, meet. Returns (a, b,
    listen_a), in the order the pairs meet."""
    n = 0
    for u in range(len(offsets) - 1):
        size = offsets[u + 1] - offsets[u]
        n += size * (size - 1) // 2
    a = np.empty(n, dtype=np.int64)
    b = np.empty(n, dtype=np.int64)
    listen = np.empty(n, dtype=np.bool_)
    q, m = 0, 0
    for u in range(len(offsets) - 1):
        group = ids[offsets[u]:offsets[u + 1]]
        size = len(group)
        pairs = size * (size - 1) // 2
        if pairs == 0:
            continue
        first = np.empty(pairs, dtype=np.int64)
        second = np.empty(pairs, dtype=np.int64)
        r = 0
        for i in range(size):
            for j in range(i + 1, size):
                first[r], second[r] = group[i], group[j]
                r += 1
        key = subkey(keys[0], u)
        for i in range(pairs - 1, 0, -1):
            j = below(key, i, i + 1)
            first[i], first[j] = first[j], first[i]
            second[i], second[j] = second[j], second[i]
        for r in range(pairs):
            if p_meet >= 1.0 or uniform(keys[2], q) < p_meet:
                a[m], b[m], listen[m] = first[r], second[r], coin(keys[1], q)
                m += 1
            q += 1
    return a[:m], b[:m], listen[:m]
