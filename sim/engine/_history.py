"""The record of an ensemble run: counts of every state word among alive cells, per loop."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cellsynth.compiler import SCHEMA_VERSION, CompiledMaze

from ._params import Params

__all__ = ["History"]


@dataclass(frozen=True)
class History:
    """``counts[t, s]``: alive cells in state word s after loop t (t = 0 is the start).

    ``alive[t]`` is their total; ``lost[t] = cells − alive[t]`` counts every
    cell lost up to loop t.
    """

    compiled: CompiledMaze
    params: Params
    backend: str
    counts: np.ndarray

    @property
    def alive(self) -> np.ndarray:
        return self.counts.sum(axis=1)

    @property
    def lost(self) -> np.ndarray:
        return self.params.cells - self.alive

    def policy_counts(self) -> np.ndarray:
        """Alive cells per policy word, shape (loops + 1, 2^policy_bits)."""
        loops = self.counts.shape[0]
        return self.counts.reshape(loops, -1, 1 << self.compiled.I).sum(axis=2)

    def policy_distribution(self) -> np.ndarray:
        """Policy words' shares among the alive cells (rows of zeros when none is alive)."""
        counts = self.policy_counts().astype(float)
        total = counts.sum(axis=1, keepdims=True)
        return np.divide(counts, total, out=np.zeros_like(counts), where=total > 0)

    def same(self, other: History) -> bool:
        """Identical counts in every loop (what bit-exact backends must give)."""
        return self.counts.shape == other.counts.shape and bool((self.counts == other.counts).all())

    def as_json(self) -> dict[str, Any]:
        """docs/formats.md's ``simulate`` JSON."""
        cm = self.compiled
        history = []
        for t, (row, policies) in enumerate(zip(self.counts, self.policy_counts())):
            states = {cm.format_state(int(s)): int(row[s]) for s in np.flatnonzero(row)}
            pols = {cm.format_policy(int(p)): int(policies[p]) for p in np.flatnonzero(policies)}
            alive = int(row.sum())
            history.append({"loop": t, "alive": alive, "lost": self.params.cells - alive,
                            "states": states, "policies": pols})
        return {"schema_version": SCHEMA_VERSION, "maze": cm.maze.name, "backend": self.backend,
                "params": self.params.as_dict(), "history": history}
