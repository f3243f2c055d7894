"""The behavioural ``model`` backend: the cell's rule as numpy operations on its fields.

It implements :class:`~cellsynth.sim.engine.CellBackend` over all cells at once
(no Python loop over cells), holding :class:`~._state.States`: field codes (M, I) and
success bits (M, S). The encounter rule is stated here once for the model:
field k is taken from the partner where "partner's bit k set and (own bit k
clear or listening)"; under ``keep`` without "or listening", and under
``authors`` every field reads the one success bit (docs/cell.md).
"""

from __future__ import annotations

import numpy as np

from cellsynth.compiler import CompiledMaze

from ._state import StateLayout, States

__all__ = ["ModelBackend"]


class ModelBackend:
    """The behavioural model: the cell's rule as numpy operations on field codes.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> model = ModelBackend(cm, 2)
    >>> model.load(StateLayout(cm).from_words(np.array([0b01, 0b10])))  # (0, success), (1, none)
    >>> model.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> StateLayout(cm).words(model.read()).tolist()                  # cell 1 took cell 0's
    [1, 0]
    """

    name = "model"

    def __init__(self, compiled: CompiledMaze, cells: int) -> None:
        self.layout = StateLayout(compiled)
        self.listen_when_successful = compiled.successful_listen
        self.states = self.layout.empty(cells)
        self._cells = np.arange(cells)

    def initialize(self, states: States) -> None:
        self.load(states)

    def load(self, states: States) -> None:
        self.states = self.layout.coerce(states).copy()

    def read(self) -> States:
        return self.states.copy()

    def decay(self, clear: np.ndarray) -> None:
        self.states.success[...] &= ~np.asarray(clear, dtype=bool)

    def direction(self, region: np.ndarray) -> np.ndarray:
        region = np.asarray(region, dtype=np.int64)
        if self.layout.I == 0:
            return np.zeros(len(region), dtype=np.int64)
        codes = self.states.fields[self._cells, np.maximum(region, 1) - 1]
        return np.where(region > 0, codes, 0).astype(np.int64)

    def detect(self, credit: np.ndarray) -> None:
        self.states.success[...] |= credit

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        fields, success = self.states
        # np.take gathers rows several times faster than fancy indexing does.
        fa, fb = np.take(fields, a, axis=0), np.take(fields, b, axis=0)
        sa = self.layout.field_success(np.take(success, a, axis=0))
        sb = self.layout.field_success(np.take(success, b, axis=0))
        if self.listen_when_successful:
            listen = np.asarray(listen_a, dtype=bool)[:, None]
            fields[a] = np.where(sb & (~sa | listen), fb, fa)
            fields[b] = np.where(sa & (~sb | ~listen), fa, fb)
        else:                                  # keep: successful cells never listen
            fields[a] = np.where(sb & ~sa, fb, fa)
            fields[b] = np.where(sa & ~sb, fa, fb)

    def close(self) -> None:
        pass
