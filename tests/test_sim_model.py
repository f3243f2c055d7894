"""The behavioural model's statement of the encounter rule, against an independent truth table.

The table is docs/cell.md's sentence applied literally, field by field, to state words split by
hand (policy in the high bits, success bits below, intersection 1 most significant); it
shares no code with :class:`~cellsynth.sim.StateLayout` or the model.
"""

import itertools

import numba
import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import ModelBackend, StateLayout


def rule(cm, own: int, other: int, listen: bool) -> int:
    """docs/cell.md, literally: for every k, take the partner's field k when its success bit k is
    set and (own bit k is clear or listening); success bits never change."""
    I = cm.I
    policy, success = own >> I, own & ((1 << I) - 1)
    other_policy, other_success = other >> I, other & ((1 << I) - 1)
    for inter in cm.intersections:
        bit = 1 << (I - inter.number)
        mask = ((1 << inter.bits) - 1) << inter.lsb
        if other_success & bit and (not success & bit or listen):
            policy = (policy & ~mask) | (other_policy & mask)
    return (policy << I) | success


@pytest.mark.parametrize("maze", ["two-path", "four-path", "circulatory"])
def test_encounter_on_every_pair_of_states(maze):
    cm = compile_maze(load_maze(maze))
    S = 1 << cm.B
    pairs = list(itertools.product(range(S), range(S), (False, True)))
    own = np.array([p[0] for p in pairs], dtype=np.uint64)
    other = np.array([p[1] for p in pairs], dtype=np.uint64)
    listen = np.array([p[2] for p in pairs])
    n = len(pairs)
    layout = StateLayout(cm)
    model = ModelBackend(cm, 2 * n)
    model.load(layout.from_words(np.concatenate([own, other])))
    model.encounter(np.arange(n), np.arange(n, 2 * n), listen)
    after = layout.words(model.read()).astype(int)
    want_a = [rule(cm, a, b, hear) for a, b, hear in pairs]
    want_b = [rule(cm, b, a, not hear) for a, b, hear in pairs]
    assert after[:n].tolist() == want_a and after[n:].tolist() == want_b


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.threads)])
def test_encounter_in_a_large_shuffled_ensemble(threads):
    # Every pair of states eight times over, the cells in random order: an ensemble whose
    # states pass a megabyte, so the encounter prefetches its cells' lines some pairs
    # ahead, on one thread or split across two.
    cm = compile_maze(load_maze("circulatory"))
    S, copies = 1 << cm.B, 8
    own, other, hear = (np.tile(np.array(c), copies) for c in zip(
        *itertools.product(range(S), range(S), (False, True))))
    n = len(own)
    cells = np.random.default_rng(5).permutation(2 * n)
    words = np.empty(2 * n, dtype=np.uint64)
    words[cells[:n]], words[cells[n:]] = own, other
    layout = StateLayout(cm)
    model = ModelBackend(cm, 2 * n)
    model.load(layout.from_words(words))
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        model.encounter(cells[:n], cells[n:], hear)
    finally:
        numba.set_num_threads(before)
    after = layout.words(model.read()).astype(int)
    table = {(a, b, h): rule(cm, a, b, h) for a in range(S) for b in range(S) for h in (0, 1)}
    assert all(after[c] == table[a, b, h] for c, a, b, h in zip(cells[:n], own, other, hear))
    assert all(after[c] == table[b, a, 1 - h] for c, a, b, h in zip(cells[n:], own, other, hear))


def test_rule_table_is_the_papers_on_one_field():
    # The table itself, checked by hand on two-path (state = policy bit, success bit):
    # a successful partner tells an unsuccessful cell; of two successful ones the listener
    # takes the partner's field; an unsuccessful partner says nothing.
    cm = compile_maze(load_maze("two-path"))
    assert rule(cm, 0b00, 0b11, False) == 0b10
    assert rule(cm, 0b01, 0b11, False) == 0b01
    assert rule(cm, 0b01, 0b11, True) == 0b11
    assert rule(cm, 0b00, 0b10, True) == 0b00


@pytest.mark.parametrize("maze", ["four-path", "circulatory"])
def test_detect_sets_the_credited_success_bits(maze):
    # docs/cell.md: each slot's pulse sets the success bits of its credit mask, nothing else.
    cm = compile_maze(load_maze(maze))
    S, masks = 1 << cm.B, 1 << cm.I
    states = np.repeat(np.arange(S, dtype=np.uint64), masks)
    credit = np.tile(np.arange(masks, dtype=np.int64), S)
    layout = StateLayout(cm)
    model = ModelBackend(cm, len(states))
    model.load(layout.from_words(states))
    sets = (np.arange(masks)[:, None] >> (cm.I - 1 - np.arange(cm.I))) & 1 == 1
    model.detect(credit, sets)                                  # set m is the mask m
    model.detect(np.zeros_like(credit), sets)                   # a second, empty slot
    after = layout.words(model.read()).astype(int).tolist()
    assert after == [int(s) | int(c) for s, c in zip(states, credit)]


@pytest.mark.parametrize("clear", ["every", "some", "none", "per cell"])
def test_decay_clears_the_success_bits_it_is_given(clear):
    # One row for every cell (all of it set: a fill; none: nothing) or a row a cell, over
    # more cells than one block.
    cm = compile_maze(load_maze("circulatory"))
    rng = np.random.default_rng(3)
    model, layout = ModelBackend(cm, 40_000), StateLayout(cm)
    model.load(layout.from_words(rng.integers(0, 1 << cm.B, 40_000).astype(np.uint64)))
    before = model.read().success
    rows = {"every": np.ones((1, 2), bool), "some": np.array([[False, True]]),
            "none": np.zeros((1, 2), bool), "per cell": rng.random((40_000, 2)) < 0.3}[clear]
    model.decay(rows)
    assert np.array_equal(model.read().success, before & ~rows)
