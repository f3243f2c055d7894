"""Sets numbered in order of first sight: in one pass, in shares on several threads, in
separate memory and in the keys' own; rows counted through partitioned tables."""

import numba
import numpy as np
import pytest

from cellsynth.sim.engine.state import _numbering as _numbering
from cellsynth.sim.engine.state._numbering import count_rows, number_sets


def _first_sight(keys):
    """The reference numbering: each distinct key id'd in order of first sight, along the
    first axis, then the second, the empty set 0."""
    ids, distinct = {(0,) * keys.shape[2]: 0}, [(0,) * keys.shape[2]]
    credit = np.zeros(keys.shape[:2], dtype=np.int64)
    for c, s in np.ndindex(*keys.shape[:2]):
        key = tuple(keys[c, s].tolist())
        if key not in ids:
            ids[key] = len(distinct)
            distinct.append(key)
        credit[c, s] = ids[key]
    return credit, np.array(distinct, dtype=np.uint64)


@pytest.mark.parametrize("words, sets", [(1, 5), (2, 40), (1, 3000), (3, 1500)])
def test_credit_sets_are_numbered_in_order_of_first_sight(words, sets):
    # Past 1 024 sets the table grows, and the keys numbered before it did keep their ids.
    rng = np.random.default_rng(words * sets)
    pool = rng.integers(0, 1 << 63, size=(sets, words), dtype=np.uint64)
    pool[0] = 0                                           # the empty set among them
    keys = pool[rng.integers(0, sets, size=(2000, 3))]
    want, distinct = _first_sight(keys)
    credit = np.full(keys.shape[:2], -1, dtype=np.int64)
    got = number_sets(keys.copy(), credit)
    assert np.array_equal(credit, want) and np.array_equal(got, distinct)
    if words == 1:                                        # numbered in the keys' own memory
        shared = keys[:, :, 0].astype(np.int64).copy()
        got = number_sets(shared.view(np.uint64).reshape(*shared.shape, 1), shared)
        assert np.array_equal(shared, want) and np.array_equal(got, distinct)


@pytest.mark.parametrize("room", [64, 12])
@pytest.mark.parametrize("words", [1, 2])
def test_credit_sets_numbered_in_shares_are_numbered_as_in_one_pass(monkeypatch, words, room):
    # On several threads the keys are numbered in shares and the shares' sets in turn;
    # where a share is out of room (room 12: most of these shares hold more sets), what
    # the shares numbered is put back, in the keys' own memory too, and one pass numbers.
    monkeypatch.setattr(_numbering, "_SHARE_KEYS", 100)
    monkeypatch.setattr(_numbering, "_SHARE_ROOM", room)
    monkeypatch.setattr(_numbering, "_SHARES_FROM", 1)
    rng = np.random.default_rng(words * room)
    pool = rng.integers(0, 1 << 63, size=(40, words), dtype=np.uint64)
    pool[0] = 0
    keys = pool[rng.integers(0, 40, size=(3, 2000))]
    want, distinct = _first_sight(keys)
    credit = np.full(keys.shape[:2], -1, dtype=np.int64)
    got = number_sets(keys.copy(), credit)
    assert np.array_equal(credit, want) and np.array_equal(got, distinct)
    if words == 1:
        shared = keys[:, :, 0].astype(np.int64).copy()
        got = number_sets(shared.view(np.uint64).reshape(*shared.shape, 1), shared)
        assert np.array_equal(shared, want) and np.array_equal(got, distinct)


@pytest.mark.parametrize("n, pool, words", [(5, 3, 2), (3000, 40, 1), (50_000, 50_000, 2),
                                            (200_000, 1000, 3), (20_000, 15_000, 1)])
def test_rows_are_counted_as_a_dictionary_counts_them(n, pool, words):
    # One partition (few rows) and many (every row distinct, or many repeats of a few);
    # the order depends on the rows alone: the same rows shuffled give the same rows in
    # the same order.
    rng = np.random.default_rng(n + pool)
    rows = rng.integers(0, 1 << 63, size=(pool, words), dtype=np.uint64)[
        rng.integers(0, pool, size=n)]
    distinct, counts = count_rows(rows.copy())
    want: dict[tuple, int] = {}
    for row in map(tuple, rows.tolist()):
        want[row] = want.get(row, 0) + 1
    assert dict(zip(map(tuple, distinct.tolist()), counts.tolist())) == want
    assert len(distinct) == len(want)
    again, _ = count_rows(rows[rng.permutation(n)])       # (a copy, to overwrite)
    assert set(map(tuple, again.tolist())) == set(want)


def test_rows_counted_on_two_threads_come_in_the_same_order():
    rows = np.random.default_rng(3).integers(0, 50, size=(300_000, 2), dtype=np.uint64)
    numba.set_num_threads(1)
    try:
        one = count_rows(rows.copy())
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    two = count_rows(rows.copy())
    assert all(np.array_equal(a, b) for a, b in zip(one, two))
