"""A per-cell Python backend: docs/cell.md's rule written out literally, one cell at a time.

It is the yardstick for the vectorized :class:`ModelBackend`: tests require
identical histories from both, and ``benchmarks/simulate_model.py`` measures
the speed-up. Far too slow for real ensembles.
"""

from __future__ import annotations

import numpy as np

from cellsynth.compiler import CompiledMaze

__all__ = ["NaiveBackend"]


class NaiveBackend:
    """Cells as lists of fields and success bits, updated in Python loops."""

    name = "naive"

    def __init__(self, compiled: CompiledMaze, cells: int) -> None:
        self.compiled = compiled
        self.fields = [[0] * compiled.I for _ in range(cells)]
        self.success = [[0] * compiled.I for _ in range(cells)]

    def load(self, states: np.ndarray) -> None:
        cm, I = self.compiled, self.compiled.I
        for c, word in enumerate(states.tolist()):
            self.fields[c] = list(cm.fields(word >> I))
            self.success[c] = [(word >> (I - k)) & 1 for k in range(1, I + 1)]

    def read(self) -> np.ndarray:
        cm, I = self.compiled, self.compiled.I
        words = []
        for fields, success in zip(self.fields, self.success):
            word = cm.policy_word(fields) << I
            for k, bit in enumerate(success, start=1):
                word |= bit << (I - k)
            words.append(word)
        return np.array(words, dtype=np.uint64)

    def directions(self) -> np.ndarray:
        return np.array([[fields[k] for fields in self.fields] for k in range(self.compiled.I)],
                        dtype=np.int64).reshape(self.compiled.I, len(self.fields))

    def detect(self, credits: np.ndarray) -> None:
        I = self.compiled.I
        for slot in credits.tolist():
            for c, mask in enumerate(slot):
                for k in range(1, I + 1):
                    if mask >> (I - k) & 1:
                        self.success[c][k - 1] = 1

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
