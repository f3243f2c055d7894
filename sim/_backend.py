"""The cell-backend protocol and the behavioural ``model`` backend.

A backend holds the state words of M cells (SPEC §2: policy word, then the I
success bits) and evaluates the cell's logic on all of them at once. It draws
no randomness: the harness (:mod:`._harness`) decides every physical event and
asks the backend only what the cell's circuit would answer. The protocol is
the cell's ports, vectorized:

``load(states)`` / ``read()``
    write or read the B flip-flops of every cell (physics: initial states,
    decay, flips);
``directions()``
    the ``direction`` output in each region k = 1..I, shape (I, M);
``detect(hits)``
    one ``detect`` pulse in region k for each cell with ``hits[cell, k−1]``;
``encounter(a, b, listen_a)``
    one clock edge on which cells ``a[i]`` and ``b[i]`` (all distinct) meet,
    ``a[i]`` with ``listen`` = ``listen_a[i]`` and ``b[i]`` with the opposite;
``close()``
    the run is over (flush waveforms).

:class:`ModelBackend` implements it with numpy integer operations on the
state words (no Python loop over cells): the encounter rule is a table over
success-bit patterns that expands "partner's bit k set and (own bit k clear
or listening)" into the mask of the fields to take.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cellsynth.compiler import CompiledMaze, ScenarioError

__all__ = ["CellBackend", "ModelBackend", "StateLayout", "state_dtype", "MAX_STATE_BITS"]

#: Histories count every state word densely, so B is bounded.
MAX_STATE_BITS = 24


def state_dtype(bits: int) -> np.dtype:
    """The narrowest unsigned integer type holding ``bits`` bits."""
    for dtype in (np.uint8, np.uint16, np.uint32, np.uint64):
        if bits <= np.iinfo(dtype).bits:
            return np.dtype(dtype)
    raise ScenarioError(f"A state of {bits} bits does not fit a 64-bit word")


class StateLayout:
    """Where each field and success bit sits in a state word of ``compiled``."""

    def __init__(self, compiled: CompiledMaze) -> None:
        if compiled.B > MAX_STATE_BITS:
            raise ScenarioError(f"Maze {compiled.maze.name!r} has B = {compiled.B}; "
                                f"simulation supports B <= {MAX_STATE_BITS}")
        self.I, self.B = compiled.I, compiled.B
        self.dtype = state_dtype(compiled.B)
        self.shifts = [self.I + i.lsb for i in compiled.intersections]
        self.widths = [i.bits for i in compiled.intersections]
        self.success_mask = (1 << self.I) - 1
        # expand[s]: mask of the state-word field bits of every intersection whose bit is set in s.
        expand = np.zeros(1 << self.I, dtype=self.dtype)
        for s in range(1 << self.I):
            mask = 0
            for k in range(1, self.I + 1):
                if s >> (self.I - k) & 1:
                    mask |= ((1 << self.widths[k - 1]) - 1) << self.shifts[k - 1]
            expand[s] = mask
        self.expand = expand

    def success_weights(self) -> np.ndarray:
        """Value of success bit k (column k−1) in the state word."""
        return np.array([1 << (self.I - k) for k in range(1, self.I + 1)], dtype=self.dtype)


class CellBackend(Protocol):
    """What the harness needs of a backend (see the module docstring)."""

    def load(self, states: np.ndarray) -> None: ...

    def read(self) -> np.ndarray: ...

    def directions(self) -> np.ndarray: ...

    def detect(self, hits: np.ndarray) -> None: ...

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None: ...

    def close(self) -> None: ...


class ModelBackend:
    """The behavioural model: the cell's rule as numpy operations on state words.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> model = ModelBackend(cm, 2)
    >>> model.load(np.array([0b01, 0b10], dtype=np.uint8))   # (policy 0, success) and (1, none)
    >>> model.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> model.read().tolist()                                 # cell 1 took cell 0's policy
    [1, 0]
    """

    name = "model"

    def __init__(self, compiled: CompiledMaze, cells: int) -> None:
        self.layout = StateLayout(compiled)
        self.states = np.zeros(cells, dtype=self.layout.dtype)

    def load(self, states: np.ndarray) -> None:
        self.states = np.asarray(states, dtype=self.layout.dtype).copy()

    def read(self) -> np.ndarray:
        return self.states.copy()

    def directions(self) -> np.ndarray:
        lay = self.layout
        out = np.empty((lay.I, len(self.states)), dtype=self.layout.dtype)
        for k, (shift, width) in enumerate(zip(lay.shifts, lay.widths)):
            np.bitwise_and(self.states >> shift, (1 << width) - 1, out=out[k])
        return out

    def detect(self, hits: np.ndarray) -> None:
        for k, weight in enumerate(self.layout.success_weights()):
            self.states |= hits[:, k].astype(self.layout.dtype) * weight

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        sa, sb = self.states[a], self.states[b]
        self.states[a] = self._adopt(sa, sb, listen_a)
        self.states[b] = self._adopt(sb, sa, ~listen_a)

    def _adopt(self, own: np.ndarray, other: np.ndarray, listen: np.ndarray) -> np.ndarray:
        smask = self.layout.dtype.type(self.layout.success_mask)
        listening = np.where(listen, smask, self.layout.dtype.type(0))
        take = (other & smask) & (~own | listening) & smask
        fields = self.layout.expand[take]
        return (own & ~fields) | (other & fields)

    def close(self) -> None:
        pass
