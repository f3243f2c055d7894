"""The draws of a transit step (docs/transit.md): who dwells, every move's loss and
detections, and who meets at each node.

Plain kernels over the cells' :class:`Positions`, each draw a function of its key and
index (:mod:`._stream`), so that every backend sees the same numbers on any number of
threads:

- :func:`leaving`: each cell at a node dwells (draw c of ``dwell``) or leaves, and the
  ``region`` its logic is asked at (its node's intersection number);
- :func:`depart`: each leaving cell's branch, the detection of the segment it ends (draw
  2c of ``detect``), its edge;
- :func:`arrive`: each cell on an edge a step on; each arrival's loss (draw c of
  ``loss``) and, at start, the detection of its last segment (draw 2c + 1) and the loop's
  end;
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

__all__ = ["Positions", "Moved", "positions_at_start", "leaving", "depart", "arrive", "at_nodes",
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


@jit()
def depart(plan, at, alive, codes, going, reach, hit_miss, key, moved):  # pragma: no cover
    """Each leaving cell's move onto its edge (``going`` from :func:`leaving`, ``codes``
    (M,) unsigned its ``direction``), as the walker makes a move (walks/_nodes.py): a cut
    where an intersection is left, at start, or where an open scope closes; the segment it
    ends detected, if a scope is open, against the targets now (``reach``, (N,) int64, and
    ``hit_miss``, (2,) uint64 the thresholds of 1 − p_fn and p_fp; draw 2c of ``key``);
    then its scopes updated. Clears and writes ``moved``; updates ``at``.

    plan : TransitPlan; at : Positions; alive : (M,) bool; key : uint64.
    """
    # Plain locals in one loop, not helper functions reading the tuples' fields: numba
    # compiles the helpers' field accesses into far slower code.
    node, left, first, opened = at.node, at.left, at.first, at.opened
    number, degree, succ, closes = plan.number, plan.degree, plan.succ, plan.closes
    start, scope, end, length = plan.start, plan.scope, plan.end, plan.length
    credited, arrived = moved.credited, moved.arrived
    W = opened.shape[1]
    for c in range(len(alive)):
        for w in range(W):
            credited[c, w] = 0
        arrived[c] = False
        if not going[c]:
            continue
        u = node[c]
        k = number[u]
        branch = np.int64(codes[c]) % degree[u] if k > 0 else 0
        v = succ[u, branch]
        cut = k > 0 or u == start
        any_open = False
        for w in range(W):
            any_open |= opened[c, w] != 0
            if scope:
                cut |= (opened[c, w] & closes[v, w]) != 0
        if cut and any_open:
            t = hit_miss[0] if reach[first[c]] >= end[u] else hit_miss[1]
            if (draw(key, 2 * c) >> np.uint64(11)) < t:
                for w in range(W):
                    credited[c, w] |= opened[c, w]
        if k > 0:
            if not scope:
                for w in range(W):
                    opened[c, w] = 0
            opened[c, (k - 1) >> 6] |= np.uint64(1) << np.uint64((k - 1) & 63)
        if scope:
            for w in range(W):
                opened[c, w] &= ~closes[v, w]
        if cut:
            first[c] = v
        node[c] = v
        left[c] = length[u, branch]


@jit()
def arrive(plan, at, alive, reach, hit_miss, keys, moved):  # pragma: no cover
    """Every alive cell on an edge a step on; one that reaches its node may be lost (draw
    c of ``keys[0]`` against the node's ``plan.keep``), and one that reaches start has
    its last segment detected (draw 2c + 1 of ``keys[1]``; under scope every scope has
    closed by then) and its loop ended (``moved.arrived``). Returns the cells lost.

    plan : TransitPlan; at : Positions, updated; alive : (M,) bool, updated; reach,
    hit_miss : as :func:`depart`; keys : (2,) uint64, the step's ``loss`` and ``detect``.
    """
    node, left, first, opened, loops = at.node, at.left, at.first, at.opened, at.loops
    keep, start = plan.keep, plan.start
    credited, arrived = moved.credited, moved.arrived
    W = opened.shape[1]
    lost = 0
    for c in range(len(alive)):
        if not alive[c] or left[c] == 0:
            continue
        left[c] -= 1
        if left[c] > 0:
            continue
        v = node[c]
        if (draw(keys[0], c) >> np.uint64(11)) >= keep[v]:
            alive[c] = False
            lost += 1
            for w in range(W):
                credited[c, w] = 0
            continue
        if v != start:
            continue
        any_open = False
        for w in range(W):
            any_open |= opened[c, w] != 0
        if any_open:
            t = hit_miss[0] if reach[first[c]] >= 0 else hit_miss[1]
            if (draw(keys[1], 2 * c + 1) >> np.uint64(11)) < t:
                for w in range(W):
                    credited[c, w] |= opened[c, w]
        for w in range(W):
            opened[c, w] = 0
        first[c] = v
        loops[c] += 1
        arrived[c] = True
    return lost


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
def _pairs_out(offsets, every):  # pragma: no cover
    """(a, b, listen) arrays for the most pairs the nodes' groups (``offsets``) can have:
    a matching's, or with ``every`` each group's every pair."""
    n = 0
    for u in range(len(offsets) - 1):
        size = offsets[u + 1] - offsets[u]
        n += size * (size - 1) // 2 if every else size // 2
    return (np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
            np.empty(n, dtype=np.bool_))


@jit()
def node_matchings(ids, offsets, keys, p_meet):  # pragma: no cover
    """At each node u, a uniformly random matching of its cells (``ids`` grouped by
    ``offsets``, reordered in place) drawn as :func:`~._matching.match` draws one, with
    node u's keys (draw u of ``leftout`` and of ``match``); pair q, numbered node by node,
    meets on draw q of ``meet`` below ``p_meet`` (every pair at 1), its first listening
    on coin q of ``listen``. ``keys`` (4,): leftout, match, listen, meet. Returns
    (a, b, listen_a)."""
    a, b, listen = _pairs_out(offsets, False)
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
    a, b, listen = _pairs_out(offsets, True)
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
