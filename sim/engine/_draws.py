"""The harness's draws, compiled: each one a function of its key and index (:mod:`._stream`).

Plain functions over arrays, one per phase of a loop (docs/ensemble.md, "Randomness"):

- :func:`initial_fields`, :func:`initial_success`: the initial states;
- :func:`bernoulli`: an (M, n) matrix of independent events (decay, flips);
- :func:`add_codes`: a cell's walk index, one intersection's ``direction`` codes at a time;
- :func:`execution`: the execution's losses and every slot's detections;
- :func:`alive_ids`, :func:`match`, :func:`meetings`, :func:`random_pairs`: who meets;
- :func:`levels`: a sequence of pairs cut into batches of disjoint pairs;
- :func:`count_words`: the alive cells per state word (the record).

Loops over cells run on several threads (``prange``) wherever cells are independent;
as every draw depends on its key and index only, any number of threads gives the same
numbers. The matching is sequential (each step depends on the last).
"""

from __future__ import annotations

import numba
import numpy as np

from ._jit import jit
from ._stream import below, bit, coin, draw, subkey, uniform

__all__ = ["initial_fields", "initial_success", "bernoulli", "add_codes", "execution",
           "alive_ids", "match", "meetings", "random_pairs", "levels", "count_words",
           "round_keys"]


@jit(parallel=True)
def initial_fields(fields, radix, key):  # pragma: no cover
    """Field k of cell c uniform over 0..radix[k] − 1: draw c·I + k of ``key``."""
    M, I = fields.shape
    for c in numba.prange(M):
        for k in range(I):
            fields[c, k] = below(key, c * I + k, radix[k])


@jit(parallel=True)
def initial_success(success, key):  # pragma: no cover
    """Success column j of cell c a fair coin: draw c·S + j of ``key``."""
    M, S = success.shape
    for c in numba.prange(M):
        for j in range(S):
            success[c, j] = bit(key, c * S + j)


@jit(parallel=True)
def bernoulli(out, p, key):  # pragma: no cover
    """``out[c, j]`` set with probability ``p``: draw c·n + j of ``key`` below p."""
    M, n = out.shape
    for c in numba.prange(M):
        for j in range(n):
            out[c, j] = uniform(key, c * n + j) < p


@jit(parallel=True)
def add_codes(walk, code, share):  # pragma: no cover
    """``walk[c] += share[code[c]]``: one intersection's share of the walk index, (code mod
    P_k) · W_k, looked up for every code the ``direction`` output can show."""
    for c in numba.prange(len(walk)):
        walk[c] += share[code[c]]


@jit(parallel=True)
def execution(hits, alive, walk, survive, detect, credit, loss_key,
              detect_key):  # pragma: no cover
    """One loop's losses and detections, every probability p given as its threshold
    ⌈p·2^53⌉ (a uniform is below p exactly when its top 53 bits are below that): alive
    cell c survives when draw c of ``loss_key`` is below ``survive[walk[c]]``, and, alive,
    hits in slot s when draw c·slots + s of ``detect_key`` is below ``detect[walk[c], s]``;
    ``hits[s, c]`` is then its credit set ``credit[walk[c], s]``, else 0 (empty). A draw
    with a threshold of 0 or 2^53 decides as it would undrawn; the loop is branch-free, so
    it vectorizes."""
    slots = detect.shape[1]
    for c in numba.prange(len(alive)):
        j = walk[c]
        here = alive[c] & ((draw(loss_key, c) >> np.uint64(11)) < survive[j])
        alive[c] = here
        for s in range(slots):
            k = draw(detect_key, c * slots + s) >> np.uint64(11)
            hits[s, c] = credit[j, s] * (here & (k < detect[j, s]))


@jit(parallel=True)
def _flags_count(alive, chunk):  # pragma: no cover
    chunks = (len(alive) + chunk - 1) // chunk
    counts = np.zeros(chunks + 1, dtype=np.int64)
    for b in numba.prange(chunks):
        n = 0
        for c in range(b * chunk, min(len(alive), (b + 1) * chunk)):
            n += alive[c]
        counts[b + 1] = n
    return counts


@jit(parallel=True)
def _flags_fill(alive, chunk, starts, ids):  # pragma: no cover
    for b in numba.prange(len(starts) - 1):
        n = starts[b]
        for c in range(b * chunk, min(len(alive), (b + 1) * chunk)):
            if alive[c]:
                ids[n] = c
                n += 1


def alive_ids(alive: np.ndarray) -> np.ndarray:
    """The indices of the alive cells, ascending, as int32 (int64 past 2^31 cells)."""
    chunk = 1 << 16
    starts = np.cumsum(_flags_count(alive, chunk))
    ids = np.empty(int(starts[-1]), dtype=np.int32 if len(alive) < 1 << 31 else np.int64)
    _flags_fill(alive, chunk, starts, ids)
    return ids


@jit()
def match(ids, leftout, key):  # pragma: no cover
    """Reorder ``ids`` in place so that (ids[2p], ids[2p + 1]) are a uniformly random
    perfect matching of them (with an odd count, the last is left out, chosen uniformly
    by draw 0 of ``leftout``): for i = m − 1, m − 3, …, 1 the cell at i is paired with
    position j, uniform in [0, i) by draw i of ``key``, which moves to i − 1."""
    n = len(ids)
    if n % 2 == 1:
        j = below(leftout, 0, n)
        ids[j], ids[n - 1] = ids[n - 1], ids[j]
        n -= 1
    for i in range(n - 1, 0, -2):
        j = below(key, i, i)
        ids[j], ids[i - 1] = ids[i - 1], ids[j]


def meetings(ids: np.ndarray, q: float, listen_key: np.uint64,
             meet_key: np.uint64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs (ids[2p], ids[2p + 1]) that meet, as (a, b, listen_a): pair p meets with
    probability q (draw p of ``meet_key`` below q; every pair when q >= 1, as views of
    ``ids``), and its first listens on coin p of ``listen_key``."""
    half = len(ids) // 2
    if q >= 1.0:
        listen = np.empty(half, dtype=np.bool_)
        _coins(listen, listen_key)
        return ids[0:2 * half:2], ids[1:2 * half:2], listen
    return _meetings(ids, half, q, listen_key, meet_key)


@jit(parallel=True)
def _coins(out, key):  # pragma: no cover
    for p in numba.prange(len(out)):
        out[p] = coin(key, p)


@jit()
def _meetings(ids, half, q, listen_key, meet_key):  # pragma: no cover
    n = 0
    for p in range(half):
        n += uniform(meet_key, p) < q
    a = np.empty(n, dtype=ids.dtype)
    b = np.empty(n, dtype=ids.dtype)
    listen = np.empty(n, dtype=np.bool_)
    m = 0
    for p in range(half):
        if uniform(meet_key, p) < q:
            a[m], b[m], listen[m] = ids[2 * p], ids[2 * p + 1], coin(listen_key, p)
            m += 1
    return a, b, listen


@jit(parallel=True)
def random_pairs(ids, pairs, first_key, second_key, listen_key):  # pragma: no cover
    """``pairs`` uniformly random pairs of distinct cells of ``ids`` (the sequential
    scheduler): pair i's first is ids[draw i of ``first_key`` below n], its second another
    cell uniformly (draw i of ``second_key`` below n − 1, shifted past the first); its first
    listens on coin i of ``listen_key``."""
    n = len(ids)
    a = np.empty(pairs, dtype=ids.dtype)
    b = np.empty(pairs, dtype=ids.dtype)
    listen = np.empty(pairs, dtype=np.bool_)
    for i in numba.prange(pairs):
        first = below(first_key, i, n)
        second = below(second_key, i, n - 1)
        if second >= first:
            second += 1
        a[i], b[i], listen[i] = ids[first], ids[second], coin(listen_key, i)
    return a, b, listen


@jit()
def levels(a, b, cells):  # pragma: no cover
    """Each pair's level: one more than the latest level of an earlier pair sharing a cell."""
    last = np.zeros(cells, dtype=np.int64)
    out = np.empty(len(a), dtype=np.int64)
    for j in range(len(a)):
        level = max(last[a[j]], last[b[j]]) + 1
        out[j] = last[a[j]] = last[b[j]] = level
    return out


@jit()
def count_words(words, alive, size):  # pragma: no cover
    """Alive cells per state word, shape (size,)."""
    counts = np.zeros(size, dtype=np.int64)
    for c in range(len(words)):
        if alive[c]:
            counts[words[c]] += 1
    return counts


def round_keys(keys: dict[str, np.uint64], r: int) -> tuple[np.uint64, ...]:
    """Round r's keys (left-out, matching, listen, meet): draw r of each purpose's key."""
    return tuple(np.uint64(subkey(keys[name], r))
                 for name in ("leftout", "match", "listen", "meet"))
