"""The one protocol every per-cell backend implements in full.

A backend holds the states of M cells (:class:`~cellsynth.sim.engine.States`: per cell its I
field codes and I success bits, docs/mazes.md) and evaluates the cell's logic
on all of them at once. It draws no randomness: the harness
(:func:`~cellsynth.sim.engine.simulate`) decides every physical event and asks
the backend only what the cell's circuit would answer. The protocol is the
cell's ports, vectorized:

``initialize(states)``
    bring every cell to its initial state the way hardware can (docs/cell.md,
    "Initialization"): the gate and rtl backends reset the cell, program its
    policy word by one encounter with a partner claiming success on every
    field (``listen`` = 1) and set its success bits by one ``detect`` pulse,
    three clock edges through the cell's own ports; the model writes them;
``load(states)`` / ``read()``
    write or read the B flip-flops of every cell (physics: bit flips);
``words()``
    every cell's state word, what the record counts: an unsigned integer array of shape
    (M,) in the narrowest type that holds B bits, or past 64 bits the words as bit planes,
    (B, ⌈M/64⌉) uint64, row j bit j of every cell's word (lanes, 64 cells a word,
    :mod:`~cellsynth.sim.engine.state._lanes`); the caller reads it before the next call
    (a backend may reuse the array);
``decay(clear)``
    clear the success fields set in ``clear``, (M, F) bool, or (1, F) for every cell
    alike (physics, written into the flip-flops; no clock edge; F success fields, a bit
    each or a timer's t bits, :class:`~cellsynth.sim.engine.StateLayout`);
``direction(region)``
    the combinational ``direction`` output of every cell with its ``region``
    input driven to ``region[cell]`` (an int: every cell alike), integers of shape (M,)
    (no clock edge);
``detect(credit, sets)``
    one clock edge on which every cell whose credit set, row ``credit[cell]`` of
    ``sets`` ((M,) integers into a (K, F) bool table laid out as the success fields; the
    harness's row 0 is the empty set), is not empty sees ``detect`` = 1 and ``credit`` =
    that row, and every other cell ``detect`` = 0 (a table, as a maze has few credit
    sets: a byte a cell, whatever S is);
``encounter(a, b, listen_a)``
    one clock edge on which cells ``a[i]`` and ``b[i]`` (all distinct) meet,
    ``a[i]`` with ``listen`` = ``listen_a[i]`` and ``b[i]`` with the opposite;
``tick()``
    one clock edge on which every cell sees ``tick`` = 1 (a cell with a timer counts its
    success timers down; for a cell without, no edge);
``home(cells, codes)``
    one clock edge on which the cells ``cells`` ((n,) ids) see ``home`` = 1 and ``rand_policy``
    = the field codes ``codes[i]`` ((n, I)), every other cell ``home`` = 0 (a cell that
    rerandomizes takes them where unsuccessful; for a cell that does not, no edge);
``close()``
    the run is over (flush waveforms).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from ..state._layout import States

__all__ = ["CellBackend", "BackendFactory"]


class CellBackend(Protocol):
    """What the harness needs of a backend (see the module docstring)."""

    name: str

    def initialize(self, states: States) -> None: ...

    def load(self, states: States) -> None: ...

    def read(self) -> States: ...

    def words(self) -> np.ndarray: ...

    def decay(self, clear: np.ndarray) -> None: ...

    def direction(self, region: np.ndarray | int) -> np.ndarray: ...

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None: ...

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None: ...

    def tick(self) -> None: ...

    def home(self, cells: np.ndarray, codes: np.ndarray) -> None: ...

    def close(self) -> None: ...


#: Builds a backend for M cells of a compiled maze, called as ``factory(compiled, cells,
#: execution=execution)`` with the run's :class:`~cellsynth.sim.engine.Execution` (a
#: backend class is one).
BackendFactory = Callable[..., CellBackend]
