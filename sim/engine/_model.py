"""The behavioural ``model`` backend: the cell's rule on its field codes, all cells at once.

It implements :class:`~cellsynth.sim.engine.CellBackend` over all cells at once
(numpy, and no Python loop over cells), holding :class:`~._state.States`: field codes (M, I) and
success bits (M, S). The encounter rule is stated here once for the model, as a
compiled loop over the pairs (numba; several threads, any number giving the same
states): field k is taken from the partner where "partner's bit k set and (own bit k
clear or listening)"; under ``keep`` without "or listening", and under
``authors`` every field reads the one success bit (docs/cell.md).
"""

from __future__ import annotations

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze

from ._jit import jit
from ._state import StateLayout, States, state_dtype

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

    def initialize(self, states: States) -> None:
        self.load(states)

    def load(self, states: States) -> None:
        self.states = self.layout.coerce(states).copy()

    def read(self) -> States:
        return self.states.copy()

    def words(self) -> np.ndarray:
        return self.layout.words(self.states, state_dtype(self.layout.B))

    def decay(self, clear: np.ndarray) -> None:
        self.states.success[...] &= ~np.asarray(clear, dtype=bool)

    def direction(self, region: np.ndarray | int) -> np.ndarray:
        if isinstance(region, (int, np.integer)):     # every cell in one region: a column
            if region == 0 or self.layout.I == 0:
                return np.zeros(len(self.states.fields), dtype=np.int64)
            return self.states.fields[:, int(region) - 1]
        region = np.asarray(region, dtype=np.int64)
        if self.layout.I == 0:
            return np.zeros(len(region), dtype=np.int64)
        codes = self.states.fields[np.arange(len(region)), np.maximum(region, 1) - 1]
        return np.where(region > 0, codes, 0).astype(np.int64)

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        _detect(self.states.success, np.asarray(credit), np.asarray(sets, dtype=np.bool_))

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        _encounter(self.states.fields, self.states.success, self.layout.columns,
                   np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64),
                   np.asarray(listen_a, dtype=np.bool_), self.listen_when_successful)

    def close(self) -> None:
        pass


@jit(parallel=True)
def _encounter(fields, success, columns, a, b, listen, successful_listen):  # pragma: no cover
    """The rule, pair by pair (the pairs of one call share no cell, so they run on several
    threads): field k is taken from the partner whose success bit (column ``columns[k]``)
    is set when one's own is clear or, if ``successful_listen``, when listening."""
    for i in numba.prange(len(a)):
        x, y = a[i], b[i]
        for k in range(fields.shape[1]):
            c = columns[k]
            sx, sy = success[x, c], success[y, c]
            fx, fy = fields[x, k], fields[y, k]
            if successful_listen:
                take_x = sy and (not sx or listen[i])
                take_y = sx and (not sy or not listen[i])
            else:                                  # keep: successful cells never listen
                take_x = sy and not sx
                take_y = sx and not sy
            if take_x:
                fields[x, k] = fy
            if take_y:
                fields[y, k] = fx


@jit(parallel=True)
def _detect(success, credit, sets):  # pragma: no cover
    """Every cell's success bits ORed with its credit set, row ``credit[c]`` of ``sets``."""
    M, S = success.shape
    for c in numba.prange(M):
        row = credit[c]
        for j in range(S):
            success[c, j] |= sets[row, j]
