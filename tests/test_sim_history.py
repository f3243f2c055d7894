"""The record: tallies of the most common words chosen without a sort, and records of any
width equal to the record by every cell's key."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cellsynth.sim import StateLayout, States
from cellsynth.sim.engine.state import _history, _record
from cellsynth.sim.engine.state._history import Tally, most_common


def _tally_by_sort(keys: np.ndarray) -> Tally:
    # The definition the record must meet: every cell's key (n, bytes) sorted and counted
    # (np.unique over a void view of the rows), then the most common MAX_TALLY by a
    # stable sort of the counts.
    flat = np.ascontiguousarray(keys).view(np.dtype((np.void, keys.shape[1]))).ravel()
    unique, counts = np.unique(flat, return_counts=True)
    rows = unique.view(np.uint8).reshape(-1, keys.shape[1])
    keep = _by_sort(counts, _history.MAX_TALLY)
    return Tally(rows[keep], counts[keep].astype(np.int64), int(counts.sum() - counts[keep].sum()),
                 len(rows))


def _by_sort(counts: np.ndarray, n: int) -> np.ndarray:
    # The definition: a stable sort by count, descending (ties: the smaller index).
    return np.sort(np.argsort(-counts, kind="stable")[:n])


@settings(deadline=None)
@given(st.lists(st.integers(0, 6), min_size=0, max_size=200), st.integers(0, 220))
def test_the_most_common_are_a_stable_sorts_first(counts, n):
    counts = np.array(counts, dtype=np.int64)
    keep = most_common(counts, n)
    if len(counts) <= n:
        assert keep is None
    else:
        assert np.array_equal(keep, _by_sort(counts, n))


def test_the_most_common_of_many_words_with_a_long_tail():
    # A loop of a large maze: most words once, a few held by many cells.
    rng = np.random.default_rng(3)
    counts = np.ones(300_000, dtype=np.int64)
    counts[rng.integers(0, len(counts), 2000)] += rng.integers(1, 5000, 2000)
    assert np.array_equal(most_common(counts, 1 << 16), _by_sort(counts, 1 << 16))


def test_a_tally_cut_to_its_most_common_words_keeps_the_rest_as_other():
    tally = Tally(np.arange(5, dtype=np.uint8).reshape(-1, 1), np.array([1, 3, 1, 2, 1]),
                  other=4, distinct=9)
    top = tally.top(2)
    assert top.keys.ravel().tolist() == [1, 3] and top.counts.tolist() == [3, 2]
    assert (top.other, top.distinct) == (4 + 3, 9) and tally.top(5) is tally
    assert tally.top(0).counts.tolist() == [] and tally.top(0).other == 4 + 8


def _maze(name):
    from cellsynth.compiler import compile_maze, load_maze, vascular_tree

    trees = {"tree-93": (4, (3, 3, 3, 2), "C1201"), "tree-21": (3, (3, 2, 2), "C000")}
    if name in trees:
        depth, branching, target = trees[name]
        return compile_maze(vascular_tree(depth, branching, targets=(target,)))
    return compile_maze(load_maze(name))


@pytest.mark.parametrize("bound, block", [(1 << 16, 1 << 12), (50, 7), (300, 1 << 12)])
@pytest.mark.parametrize("maze, B", [("vascular", 59), ("tree-93", 93), ("tree-21", 21)])
def test_a_record_of_any_width_equals_the_record_by_keys(monkeypatch, bound, block, maze, B):
    # The same tallies (the most common words, ties to the smaller) and field counts as
    # every cell's key sorted and counted give, cut to a bound or not, the fields counted
    # in one block of words or in many: 20 < B <= 64 by one sort of the state words and
    # a split of the distinct ones, past 64 bits by the states' limbs counted through a
    # hash table (only the words kept sorted).
    monkeypatch.setattr(_history, "MAX_TALLY", bound)
    monkeypatch.setattr(_record, "_WORDS", block)
    cm = _maze(maze)
    assert cm.B == B
    layout = StateLayout(cm)
    rng = np.random.default_rng(bound)
    # Few distinct policies, so that some words are held by many cells and counts tie.
    pool = np.stack([rng.integers(0, 2, 400) * rng.integers(0, 1 << i.bits, 400)
                     for i in cm.intersections], axis=1)
    states = States(pool[rng.integers(0, 400, 6000)].astype(layout.field_dtype),
                    rng.random((6000, layout.S)) < 0.05)
    alive = rng.random(6000) < 0.9
    record = _record.HistoryBuilder(cm)
    record.add(states, alive)
    chosen = States(states.fields[alive], states.success[alive])
    assert record.states[0].same(_tally_by_sort(layout.keys(chosen)))
    assert record.policies[0].same(_tally_by_sort(layout.policy_keys(chosen)))
    assert record.states[0].exact == (bound > 6000)
    for k, column in enumerate(layout.columns.tolist()):
        code = 2 * chosen.fields[:, k].astype(np.int64) + chosen.success[:, column]
        assert np.array_equal(record.fields[0][k].ravel(),
                              np.bincount(code, minlength=2 * record.values))
    assert record.alive == [int(alive.sum())]


def test_limbs_spell_the_keys_of_any_width():
    from cellsynth.compiler import compile_maze, vascular_tree

    cm = compile_maze(vascular_tree(5, (3, 4, 4, 5, 2), targets=("C21341",)))
    layout = StateLayout(cm)
    rng = np.random.default_rng(2)
    states = States(np.stack([rng.integers(0, 1 << i.bits, 200) for i in cm.intersections],
                             axis=1).astype(layout.field_dtype), rng.random((200, layout.S)) < 0.5)
    for limbs, keys in ((layout.limbs(states), layout.keys(states)),
                        (layout.policy_limbs(layout.limbs(states)), layout.policy_keys(states))):
        raw = limbs.astype(">u8").view(np.uint8).reshape(len(limbs), -1)
        assert np.array_equal(raw[:, raw.shape[1] - keys.shape[1]:], keys)
    assert layout.limbs(states).shape == (200, -(-cm.B // 64))
