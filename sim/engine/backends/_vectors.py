"""Test vectors for the cell's testbench, their expected values from the behavioural model.

:func:`cell_test_vectors` draws states and one cycle of inputs — random policy words
(invalid field codes included), success bits, regions 0..I, detect pulses with credit
sets, encounters with random partners and ``listen`` — plus, for every combination of
own success bits, partner success bits (all clear, all set) and ``listen``, an
encounter, so that every case of the rule is met. The expected ``direction`` and next
state are what :class:`~._model.ModelBackend` answers: the policy after the encounter
(on the old success bits) and the success bits after the detect pulse, which the cell
updates on the same edge without interference (docs/cell.md); with the charge, also the
bits the encounter sets (both only set bits, so the next success bits are their union).

A timer cell's states have every programmed field's timer at one level, reached by the
vector's ``ticks`` tick edges after the detect pulse that loads L; its vectors drive
``tick`` (on an edge with no detection and no encounter), and a cell that rerandomizes
gets ``home`` and ``rand_policy``.

A charged cell's state is reached by a programming encounter that charges the fields it
takes: so its states have the success bit of every field whose code is not 0 (the
reset's) set, and the testbench programs it with those bits as the partner's
(:func:`~cellsynth.hdl.cell_testbench`).
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import Vector

from ..state._layout import StateLayout, States, key_value
from ._model import ModelBackend

__all__ = ["cell_test_vectors"]


def cell_test_vectors(compiled: CompiledMaze, count: int = 256,
                      seed: int | np.random.Generator = 0) -> list[Vector]:
    """``count`` random vectors and the rule's corner cases (see the module docstring).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> vectors = cell_test_vectors(compile_maze(load_maze("two-path")), 4)
    >>> len(vectors), vectors[0].rx_valid
    (12, 1)
    """
    rng = np.random.default_rng(seed)
    layout, I, pw = StateLayout(compiled), compiled.I, compiled.policy_bits
    S, F = compiled.success_bits, compiled.success_fields
    corners = [(own, other, listen) for own, other, listen
               in itertools.product((0, (1 << F) - 1), (0, (1 << S) - 1), (0, 1))]
    n = len(corners) + count
    word = _words(rng, n, pw)
    partner = _words(rng, n, pw)
    programmed = np.concatenate([[c[0] for c in corners], _words(rng, count, F)])
    rx_success = np.concatenate([[c[1] for c in corners], _words(rng, count, S)])
    listen = np.concatenate([[c[2] for c in corners], rng.integers(0, 2, count)])
    rx_valid = np.concatenate([np.ones(len(corners), dtype=np.int64),
                               (rng.random(count) < 0.75).astype(np.int64)])
    region = rng.integers(0, I + 1, n)
    detect = rng.integers(0, 2, n)
    credit = _words(rng, n, F)
    if compiled.charge:
        programmed = programmed | _nonzero_fields(compiled, word)
    timed = _Timed.draw(compiled, rng, n, programmed, len(corners))
    # A tick is checked on an edge of its own (no detection, no encounter): where the two
    # meet a timer, the charge decides the count, and the model answers them apart.
    detect, rx_valid = detect * (1 - timed.tick), rx_valid * (1 - timed.tick)
    own, other = _states(layout, word, timed.success), _states(layout, partner, rx_success)
    model = ModelBackend(compiled, 2 * n)
    model.load(States(np.concatenate([own.fields, other.fields]),
                      np.concatenate([own.success, other.success])))
    direction = model.direction(np.concatenate([region, np.zeros(n, dtype=np.int64)]))[:n]
    meet = np.flatnonzero(rx_valid)
    model.encounter(meet, n + meet, listen[meet].astype(bool))
    met = model.read()
    rows = (np.where(detect == 1, credit, 0)[:, None] >> (F - 1 - np.arange(F))) & 1 == 1
    after = _next_states(compiled, layout, own, States(met.fields[:n], met.success[:n]), rows,
                         timed)
    values = _values(layout, after)
    return [Vector(int(word[j]), int(timed.success[j]), int(region[j]), int(detect[j]),
                   int(credit[j]), int(rx_valid[j]), int(partner[j]), int(rx_success[j]),
                   int(listen[j]), int(direction[j]), values[j] >> S,
                   values[j] & ((1 << S) - 1), int(programmed[j]), int(timed.ticks[j]),
                   int(timed.tick[j]), int(timed.home[j]), int(timed.rand[j]))
            for j in range(n)]


class _Timed(NamedTuple):
    """A timer cell's reachable states and a cell's tick, home and rand inputs: every
    programmed field's timer at one level, reached by ``ticks`` ticks after the detect pulse
    that loads L (cells without a timer: the programmed bits themselves, no ticks)."""

    success: np.ndarray
    ticks: np.ndarray
    tick: np.ndarray
    home: np.ndarray
    rand: np.ndarray

    @classmethod
    def draw(cls, compiled: CompiledMaze, rng: np.random.Generator, n: int,
             programmed: np.ndarray, corners: int) -> _Timed:
        zeros = np.zeros(n, dtype=np.int64)
        home = rng.integers(0, 2, n) if compiled.rerandomize else zeros
        rand = _words(rng, n, compiled.policy_bits) if compiled.rerandomize else zeros
        if not compiled.timer:
            return cls(programmed, zeros, zeros, home, rand)
        L, t, F = compiled.timer, compiled.timer_bits, compiled.success_fields
        level = rng.integers(1, L + 1, n)
        level[:corners] = L                            # the corners at the full count
        success = np.zeros(n, dtype=object)
        for c in range(F):                             # field c's timer at its place
            on = (np.asarray(programmed, dtype=object) >> (F - 1 - c)) & 1
            success |= (on * level).astype(object) << ((F - 1 - c) * t)
        success = success if F * t > _CHUNK else success.astype(np.int64)
        return cls(success, L - level, rng.integers(0, 2, n), home, rand)


def _next_states(compiled: CompiledMaze, layout: StateLayout, own: States, met: States,
                 rows: np.ndarray, timed: _Timed) -> States:
    """The states after the edge: the encounter's (on the old success fields), then the
    detect pulse's fields (a detection loads over a charge), a tick's count and home's
    codes, each asked of a model of its own started from the old states."""
    n = len(rows)
    pulse = ModelBackend(compiled, n)
    pulse.load(own)
    pulse.detect(np.arange(n), rows)                          # one credit set a cell
    credited = np.repeat(rows, layout.t, axis=1)
    if compiled.timer:
        success = np.where(credited, pulse.read().success, met.success)
        ticked = ModelBackend(compiled, n)
        ticked.load(own)
        ticked.tick()
        success = np.where(timed.tick[:, None] == 1, ticked.read().success, success)
    else:
        success = pulse.read().success | met.success
    fields = met.fields
    if compiled.rerandomize:
        home = np.flatnonzero(timed.home)
        fresh = ModelBackend(compiled, n)
        fresh.load(own)
        fresh.home(home, _states(layout, timed.rand, np.zeros(n, dtype=np.int64)).fields[home])
        taken = ~layout.successful(own.success)[:, layout.columns] & (timed.home[:, None] == 1)
        fields = np.where(taken, fresh.read().fields, fields)
    return States(fields, success)


def _nonzero_fields(compiled: CompiledMaze, words: np.ndarray) -> np.ndarray:
    """Per policy word, the success fields of its fields whose code is not 0 (as a word, a
    bit a success field)."""
    S, out = compiled.success_fields, np.zeros(len(words), dtype=object)
    for i in compiled.intersections:
        bit = 1 << (S - 1 - compiled.success_columns[i.number - 1])
        out |= np.array([bit if (int(w) >> i.lsb) & ((1 << i.bits) - 1) else 0
                         for w in words], dtype=object)
    return out if S > _CHUNK else out.astype(np.int64)


def _words(rng: np.random.Generator, n: int, bits: int) -> np.ndarray:
    """n uniform words of ``bits`` bits: int64 up to 62 bits, past that Python integers
    (an object array) drawn 62 bits at a time, the lowest first."""
    if bits <= _CHUNK:
        return rng.integers(0, 1 << bits, n, dtype=np.int64) if bits else np.zeros(n, np.int64)
    words = np.zeros(n, dtype=object)
    for low in range(0, bits, _CHUNK):
        words += _words(rng, n, min(_CHUNK, bits - low)).astype(object) << low
    return words


#: Bits an int64 draw holds (of a word past it, a chunk).
_CHUNK = 62


def _states(layout: StateLayout, policy: np.ndarray, success: np.ndarray) -> States:
    """The states of policy words ``policy`` and success bits ``success`` (words)."""
    if layout.B <= 64:
        return layout.from_words((policy.astype(np.uint64) << np.uint64(layout.S))
                                 | success.astype(np.uint64))
    words = [(int(p) << layout.S) | int(s) for p, s in zip(policy, success)]
    bits = np.array([[(w >> (layout.B - 1 - j)) & 1 for j in range(layout.B)] for w in words],
                    dtype=bool).reshape(len(words), layout.B)
    return layout.from_bits(bits)


def _values(layout: StateLayout, states: States) -> list[int]:
    """Every state word as a Python integer (any B)."""
    if layout.B <= 64:
        return [int(w) for w in layout.words(states)]
    return [key_value(key) for key in layout.keys(states)]
