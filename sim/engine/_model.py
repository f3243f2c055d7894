"""The behavioural ``model`` backend: the cell's rule as numpy operations on state words.

It implements :class:`~cellsynth.sim.engine.CellBackend` with integer
operations over all cells at once (no Python loop over cells). The encounter
rule is stated here once for the model, as a table over success-bit
patterns: "partner's bit k set and (own bit k clear or listening)" expands
into the mask of the fields to take (:attr:`StateLayout.expand`).
"""

from __future__ import annotations

import numpy as np

from cellsynth.compiler import CompiledMaze

from ._state import StateLayout

__all__ = ["ModelBackend"]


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

    def detect(self, credits: np.ndarray) -> None:
        # The credit masks are laid out as the success bits, the low I bits of the word.
        for mask in credits:
            self.states |= mask.astype(self.layout.dtype)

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
