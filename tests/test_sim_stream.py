"""The counter-based streams (docs/ensemble.md, "Randomness") and the compiled draws built on
them: values pinned where the layout is the contract, distributions tested where it is not.

Statistical thresholds: a chi-square or a z bound at a false-alarm rate of 1e-4 or less
per test (fixed keys, so each test either always passes or always fails; the bound says how
surprising a failure would be for a sound generator)."""

import math

import numba
import numpy as np
import pytest

from cellsynth.sim.engine.draws import (
    GAMMA,
    PURPOSES,
    alive_ids,
    below,
    bernoulli,
    bit,
    coin,
    draw,
    execute,
    initial_fields,
    initial_success,
    loop_keys,
    match,
    meetings,
    mix,
    plan_execution,
    random_pairs,
    uniform,
)
from cellsynth.sim.engine.draws._cells import _uniform_bits  # the execution's own draws
from cellsynth.sim.engine.state import count_words

KEY = np.uint64(0x1234_5678_9ABC_DEF0)


@numba.njit
def _sample(draw_i, key, n):
    """Draws 0..n−1 of ``key`` by ``draw_i`` (uniform or coin), as float64."""
    out = np.empty(n)
    for i in range(n):
        out[i] = draw_i(key, i)
    return out


@numba.njit
def _below(key, n, bound):
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = below(key, i, bound)
    return out


def _mix(z: int) -> int:
    """SplitMix64's finalizer in Python integers: the reference the compiled one must match."""
    mask = (1 << 64) - 1
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    return z ^ (z >> 31)


def test_a_draw_is_the_documented_function_of_key_and_index():
    mask = (1 << 64) - 1
    for i in (0, 1, 2, 10**9, 2**40 + 3):
        expected = _mix(int(KEY) ^ (((i + 1) * int(GAMMA)) & mask))
        assert int(draw(KEY, i)) == expected
        assert uniform(KEY, i) == (expected >> 11) * 2.0 ** -53
        assert bool(bit(KEY, i)) == bool(expected >> 63)
        assert bool(coin(KEY, 64 * i + 5)) == bool((int(draw(KEY, i)) >> 5) & 1)
    assert int(mix(np.uint64(0))) == 0               # the finalizer is a bijection fixing 0


def test_loop_keys_are_seedsequence_words_in_purpose_order():
    sequence = np.random.SeedSequence(42).spawn(3)[2]
    keys = loop_keys(sequence)
    words = np.random.SeedSequence(42).spawn(3)[2].generate_state(len(PURPOSES), np.uint64)
    assert list(keys) == list(PURPOSES) and [int(keys[p]) for p in PURPOSES] == words.tolist()


def test_uniforms_are_uniform_and_on_the_2_to_53_grid():
    u = _sample(uniform, KEY, 200_000)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert np.all(u * 2.0 ** 53 == np.floor(u * 2.0 ** 53))
    # 100 equal bins: chi-square with 99 degrees of freedom, P(> 160) is about 1e-4.
    counts = np.bincount((u * 100).astype(int), minlength=100)
    assert ((counts - 2000) ** 2 / 2000).sum() < 160
    # Neighbouring draws uncorrelated: r ~ N(0, 1/n), |r| < 4/sqrt(n) (P 6e-5).
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 4 / math.sqrt(len(u))


def test_streams_of_two_keys_are_unrelated():
    a = _sample(uniform, KEY, 100_000)
    b = _sample(uniform, KEY ^ np.uint64(1), 100_000)          # keys one bit apart
    assert abs(np.corrcoef(a, b)[0, 1]) < 4 / math.sqrt(len(a))


@pytest.mark.parametrize("bound", [1, 2, 3, 7, 1000, 2**62 + 1])
def test_below_is_uniform_over_its_range(bound):
    x = _below(KEY, 60_000, bound)
    assert x.min() >= 0 and x.max() < bound
    if bound <= 1000:
        bins = min(bound, 50)
        counts = np.bincount(x * bins // bound, minlength=bins)
        expected = len(x) / bins
        # chi-square, bins - 1 degrees of freedom: below df + 6 sqrt(2 df) + 10 (P < 1e-4).
        df = bins - 1
        assert ((counts - expected) ** 2 / expected).sum() <= df + 6 * math.sqrt(2 * df) + 10
    else:   # 2^62 + 1: the rejection zone is nearly a quarter of the words; halves balance
        half = (x >= bound // 2).mean()
        assert abs(half - 0.5) < 4 * math.sqrt(0.25 / len(x))


def test_coins_are_fair():
    c = _sample(coin, KEY, 640_000)
    assert abs(c.mean() - 0.5) < 4 * math.sqrt(0.25 / len(c))


@pytest.mark.parametrize("first, step", [(0, 1), (12_345, 3), (2**40, 2)])
def test_a_blocks_uniforms_are_the_documented_draws(first, step):
    # The execution's draws keep (i + 1)·γ as a running sum: still draw first + c·step.
    out = np.empty(1000, dtype=np.uint64)
    _uniform_bits(out, KEY, np.uint64(first), np.uint64(step))
    expected = [int(draw(KEY, first + c * step)) >> 11 for c in range(len(out))]
    assert out.tolist() == expected


@pytest.mark.parametrize("pairs", [0, 1, 63, 64, 65, 2047, 2048, 2049, 5000])
def test_listen_coins_are_the_documented_coins(pairs):
    # Pair p's first listens on coin p of the listen key: bit p mod 64 of draw p // 64,
    # each draw made once for its 64 coins, across block and word boundaries.
    ids = np.arange(2 * pairs + 1, dtype=np.int32)
    _, _, listen = meetings(ids, 1.0, KEY, KEY ^ np.uint64(3))
    expected = [bool((int(draw(KEY, p // 64)) >> (p % 64)) & 1) for p in range(pairs)]
    assert listen.tolist() == expected


@pytest.mark.parametrize("size", [1, 128, 256, 257, 1024, 5000, 1 << 13])
@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.threads)])
def test_the_record_counts_the_alive_cells_per_word(size, threads):
    # Branch-free, over interleaved tables and blocks, on one thread or shares of the
    # blocks on two: the same as numpy's bincount, for a population of one word (the
    # usual case late in a run) as for a spread one.
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"the machine runs at most {numba.config.NUMBA_NUM_THREADS} threads")
    rng = np.random.default_rng(size)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        for words in (rng.integers(0, size, 200_003), np.full(70_000, size - 1)):
            words = words.astype(np.uint16)
            alive = rng.random(len(words)) < 0.8
            assert np.array_equal(count_words(words, alive, size),
                                  np.bincount(words[alive], minlength=size))
    finally:
        numba.set_num_threads(before)


def test_bernoulli_rows_follow_the_cell_major_index():
    out = np.empty((1000, 3), dtype=bool)
    bernoulli(out, 0.3, KEY, 0)
    expected = np.array([[uniform(KEY, 3 * c + j) < 0.3 for j in range(3)]
                         for c in range(1000)])
    assert np.array_equal(out, expected)


def test_execution_honours_probabilities_of_zero_and_one_undrawn():
    M = 5000
    alive = np.ones(M, dtype=bool)
    walk = np.repeat(np.arange(3, dtype=np.uint8), [2000, 2000, 1000])
    survive = np.array([2 ** 53, 0, 2 ** 53], dtype=np.uint64)     # walk 1: always lost
    detect = np.array([[2 ** 53], [2 ** 53], [0]], dtype=np.uint64)  # walk 2: never hits
    credit = np.array([[1], [1], [1]], dtype=np.uint8)
    hits = execute(alive, walk, plan_execution(survive, detect, credit), KEY,
                   KEY ^ np.uint64(7))
    assert alive[:2000].all() and not alive[2000:4000].any() and alive[4000:].all()
    assert (hits[0, :2000] == 1).all() and (hits[0, 2000:] == 0).all()


@numba.njit
def _initial_as_documented(fields, success, radix, key):
    for c in range(fields.shape[0]):
        for k in range(fields.shape[1]):
            fields[c, k] = below(key, c * fields.shape[1] + k, radix[k])
        for j in range(success.shape[1]):
            success[c, j] = bit(key ^ GAMMA, c * success.shape[1] + j)


def test_initial_states_are_the_documented_draws():
    # Drawn a block and a field at a time (the rejection redone where it might apply;
    # a radix past 2^32 takes the general path): still field k of cell c is draw c·I + k
    # below P_k and success bit j draw c·S + j's top bit.
    radix = np.array([7, 4, 3, 2 ** 40 + 1], dtype=np.int64)
    M = 5000                                                  # over two blocks of cells
    fields, success = np.empty((M, 4), dtype=np.uint64), np.empty((M, 3), dtype=bool)
    initial_fields(fields, radix, KEY, 0)
    initial_success(success, KEY ^ GAMMA, 0)
    expected = np.empty_like(fields), np.empty_like(success)
    _initial_as_documented(*expected, radix, KEY)
    assert np.array_equal(fields, expected[0]) and np.array_equal(success, expected[1])


def _execution_as_documented(alive, walk, survive, detect, credit, loss_key, detect_key):
    """docs/ensemble.md's execution, cell by cell."""
    alive, slots = alive.copy(), detect.shape[1]
    hits = np.zeros((slots, len(alive)), dtype=credit.dtype)
    for c in range(len(alive)):
        j = walk[c]
        alive[c] &= (draw(loss_key, c) >> np.uint64(11)) < survive[j]
        for s in range(slots):
            if alive[c] and (draw(detect_key, c * slots + s) >> np.uint64(11)) < detect[j, s]:
                hits[s, c] = credit[j, s]
    return alive, hits


@pytest.mark.parametrize("tables", ["two-valued", "one-valued slot", "three-valued",
                                    "many walks", "lossy"])
def test_execution_is_the_documented_draws_on_either_path(tables):
    # Two (threshold, set) pairs a slot over at most 64 walks take the masked path (a slot
    # whose walks share one pair its own loop), the rest the look-up path: all are the
    # documented draws.
    rng = np.random.default_rng(11)
    walks = 100 if tables == "many walks" else 28
    values = np.array([3, 2 ** 52, 2 ** 53 - 9, 2 ** 53], dtype=np.uint64)
    pairs = rng.integers(0, 3 if tables == "three-valued" else 2, size=(walks, 3))
    if tables == "one-valued slot":
        pairs[:, 0] = 1
    detect = values[pairs]
    credit = (pairs + np.array([1, 2, 0])).astype(np.uint8)  # slot 2's first set is empty
    survive = np.full(walks, 2 ** 53, dtype=np.uint64)
    if tables == "lossy":
        survive[::3] = 2 ** 52
    M = 5000                                                  # over two blocks of cells
    alive = rng.random(M) < 0.9
    walk = rng.integers(0, walks, size=M).astype(np.int16)
    expected = _execution_as_documented(alive, walk, survive, detect, credit, KEY, ~KEY)
    plan = plan_execution(survive, detect, credit)
    assert plan.two == (tables in ("two-valued", "one-valued slot", "lossy"))
    hits = execute(alive, walk, plan, KEY, ~KEY)
    assert np.array_equal(alive, expected[0]) and np.array_equal(hits, expected[1])


def test_alive_ids_are_the_alive_cells_ascending():
    alive = np.random.default_rng(3).random(200_001) < 0.7
    ids = alive_ids(alive)
    assert ids.dtype == np.int32 and np.array_equal(ids, np.flatnonzero(alive))


def _match_plainly(ids, key, shuffle, bits):
    """The matching as docs/ensemble.md states it, in Python integers."""
    mask = (1 << 64) - 1

    def mixed(z):
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        return z ^ (z >> 31)

    def drawn(k, i):
        return mixed(k ^ (((i + 1) * int(GAMMA)) & mask))

    buckets = [[] for _ in range(1 << bits)]
    for c in ids.tolist():
        buckets[drawn(int(key), c) >> (64 - bits) if bits else 0].append(c)
    order = []
    for b, cells in enumerate(buckets):
        k = drawn(int(shuffle), b)
        for i in range(len(cells) - 1, 0, -1):
            j = int(below(np.uint64(k), i, i + 1))
            cells[i], cells[j] = cells[j], cells[i]
        order += cells
    return order


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.threads)])
@pytest.mark.parametrize("n, bits", [(0, 0), (1, 0), (2, 1), (3, 0), (5000, 2),
                                     (60_001, 5)])
def test_the_matching_is_the_documented_buckets_and_shuffles(n, bits, threads):
    # Every third cell alive, so that a bucket's cells are not a block of ids; the buckets
    # drawn by shares of the cells on several threads, the same order as one at a time.
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"the machine runs at most {numba.config.NUMBA_NUM_THREADS} threads")
    ids = np.arange(0, 3 * n, 3, dtype=np.int32)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        fast = match(ids, KEY, KEY ^ GAMMA, bits)
    finally:
        numba.set_num_threads(before)
    assert fast.tolist() == _match_plainly(ids, KEY, KEY ^ GAMMA, bits)


def _matching_of(order):
    n = len(order)
    return (frozenset(frozenset(order[2 * p:2 * p + 2]) for p in range(n // 2)),
            order[-1] if n % 2 else None)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
@pytest.mark.parametrize("bits", [0, 1, 2])
def test_the_matching_is_exactly_uniform_by_enumeration(n, bits):
    # Given uniform draws, every outcome of the procedure (each cell's bucket, each
    # bucket's Fisher-Yates choices) enumerated with its exact probability: each of the
    # matchings (n - 1)!! for even n, n·(n - 2)!! with the left-out cell for odd, has the
    # same probability.
    from fractions import Fraction
    from itertools import product

    chance: dict = {}
    for buckets in product(range(1 << bits), repeat=n):
        groups = [[c for c in range(n) if buckets[c] == b] for b in range(1 << bits)]
        choices = [list(product(*(range(i + 1) for i in range(len(g) - 1, 0, -1))))
                   for g in groups]
        for picks in product(*choices):
            order = []
            for group, pick in zip(groups, picks):
                cells = list(group)
                for i, j in zip(range(len(cells) - 1, 0, -1), pick):
                    cells[i], cells[j] = cells[j], cells[i]
                order += cells
            weight = Fraction(1, (1 << bits) ** n)
            for g in groups:
                weight /= math.factorial(len(g))
            matching = _matching_of(order)
            chance[matching] = chance.get(matching, 0) + weight
    kinds = n * math.prod(range(n - 2, 0, -2)) if n % 2 else math.prod(range(n - 1, 0, -2))
    assert len(chance) == kinds and set(chance.values()) == {Fraction(1, kinds)}


# (The larger two draw 30 000 matchings one call at a time: the full tier's.)
@pytest.mark.parametrize("n, bits", [(4, 0), pytest.param(5, 1, marks=pytest.mark.slow),
                                     pytest.param(6, 2, marks=pytest.mark.slow)])
def test_the_matching_of_drawn_keys_is_uniform(n, bits):
    # The stream's draws in place of ideal ones: 30 000 round keys, the matchings' counts
    # against uniform, chi-square with 2, 14 or 14 degrees of freedom below 19, 45 or 45
    # (P about 1e-4 each). n = 6 has 15 matchings.
    seen: dict = {}
    for k in range(30_000):
        order = match(np.arange(n, dtype=np.int32), np.uint64(k), np.uint64(k) ^ GAMMA,
                      bits).tolist()
        assert sorted(order) == list(range(n))
        seen[_matching_of(order)] = seen.get(_matching_of(order), 0) + 1
    kinds = 3 if n == 4 else 15
    assert len(seen) == kinds
    expected = 30_000 / kinds
    chi2 = sum((c - expected) ** 2 / expected for c in seen.values())
    assert chi2 < (19 if n == 4 else 45)


def test_meetings_and_random_pairs():
    ids = np.arange(10_000, dtype=np.int32)
    a, b, listen = meetings(ids, 1.0, KEY, KEY)
    assert np.array_equal(a, ids[0::2]) and np.array_equal(b, ids[1::2])
    assert abs(listen.mean() - 0.5) < 4 * math.sqrt(0.25 / len(listen))
    a, b, listen = meetings(ids, 0.25, KEY, KEY ^ np.uint64(1))
    assert abs(len(a) / 5000 - 0.25) < 4 * math.sqrt(0.25 * 0.75 / 5000)
    a, b, listen = random_pairs(ids, 20_000, KEY, KEY ^ np.uint64(1), KEY ^ np.uint64(2))
    assert (a != b).all() and a.min() >= 0 and max(a.max(), b.max()) < len(ids)
