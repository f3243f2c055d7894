"""A per-cell Python backend: docs/cell.md's rule written out literally, one cell at a time.

It is the yardstick for the vectorized :class:`ModelBackend`: tests require
identical histories from both, and ``benchmarks/simulate_model.py`` measures
the speed-up. Far too slow for real ensembles.
"""

from __future__ import annotations

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.sim import StateLayout, States

__all__ = ["NaiveBackend"]


class NaiveBackend:
    """Cells as lists of fields and success bits, updated in Python loops."""

    name = "naive"

    def __init__(self, compiled: CompiledMaze, cells: int, *, execution=None) -> None:
        self.compiled = compiled
        self.fields = [[0] * compiled.I for _ in range(cells)]
        self.success = [[0] * compiled.I for _ in range(cells)]

    def initialize(self, states: States) -> None:
        self.load(states)

    def load(self, states: States) -> None:
        self.fields = [[int(c) for c in row] for row in states.fields.tolist()]
        self.success = [[int(b) for b in row] for row in states.success.tolist()]

    def read(self) -> States:
        I, M = self.compiled.I, len(self.fields)
        return States(np.array(self.fields, dtype=np.int64).reshape(M, I),
                      np.array(self.success, dtype=bool).reshape(M, I))

    def decay(self, clear: np.ndarray) -> None:
        rows = np.broadcast_to(np.asarray(clear, dtype=bool), (len(self.fields),
                                                               self.compiled.I)).tolist()
        for c, row in enumerate(rows):
            for k, bit in enumerate(row):
                if bit:
                    self.success[c][k] = 0

    def words(self) -> np.ndarray:
        layout = StateLayout(self.compiled)
        return layout.words(self.read()) if layout.B <= 64 else layout.planes(self.read())

    def direction(self, region) -> np.ndarray:
        regions = np.broadcast_to(region, len(self.fields)).tolist()
        return np.array([fields[r - 1] if r else 0
                         for fields, r in zip(self.fields, regions)], dtype=np.int64)

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        for c, row in enumerate(np.asarray(sets)[credit].tolist()):
            for k, bit in enumerate(row):
                if bit:
                    self.success[c][k] = 1

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        for x, y, listen in zip(a.tolist(), b.tolist(), listen_a.tolist()):
            fx, fy = list(self.fields[x]), list(self.fields[y])
            sx, sy = self.success[x], self.success[y]
            for k in range(self.compiled.I):
                # A successful cell tells an unsuccessful one; of two successful ones,
                # the listener takes the other's field.
                if sy[k] and (not sx[k] or listen):
                    self.fields[x][k] = fy[k]
                if sx[k] and (not sy[k] or not listen):
                    self.fields[y][k] = fx[k]

    def close(self) -> None:
        pass
