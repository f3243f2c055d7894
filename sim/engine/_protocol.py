"""The one protocol every per-cell backend implements in full.

A backend holds the state words of M cells (docs/mazes.md: policy word, then the I
success bits) and evaluates the cell's logic on all of them at once. It draws
no randomness: the harness (:func:`~cellsynth.sim.engine.simulate`) decides
every physical event and asks the backend only what the cell's circuit would
answer. The protocol is the cell's ports, vectorized:

``load(states)`` / ``read()``
    write or read the B flip-flops of every cell (physics: initial states,
    decay, flips);
``directions()``
    the ``direction`` output in each region k = 1..I, shape (I, M);
``detect(credits)``
    for each detection slot s in order, one clock edge on which every cell with
    ``credits[s, cell]`` ≠ 0 sees ``detect`` = 1 and ``credit`` = that mask
    (laid out as the success bits), and every other cell ``detect`` = 0;
``encounter(a, b, listen_a)``
    one clock edge on which cells ``a[i]`` and ``b[i]`` (all distinct) meet,
    ``a[i]`` with ``listen`` = ``listen_a[i]`` and ``b[i]`` with the opposite;
``close()``
    the run is over (flush waveforms).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from cellsynth.compiler import CompiledMaze

__all__ = ["CellBackend", "BackendFactory"]


class CellBackend(Protocol):
    """What the harness needs of a backend (see the module docstring)."""

    name: str

    def load(self, states: np.ndarray) -> None: ...

    def read(self) -> np.ndarray: ...

    def directions(self) -> np.ndarray: ...

    def detect(self, credits: np.ndarray) -> None: ...

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None: ...

    def close(self) -> None: ...


#: Builds a backend for M cells of a compiled maze (a backend class is one).
BackendFactory = Callable[[CompiledMaze, int], CellBackend]
