"""Where each field and success bit sits in a state word (docs/mazes.md), as integers.

A state word is the policy word followed by the I success bits. Every
simulator reads and writes cells' states as such words; :class:`StateLayout`
holds the shifts and masks, computed once per maze, and the ``expand`` table
that turns a pattern of success bits into the mask of the fields they cover.
"""

from __future__ import annotations

import numpy as np

from cellsynth.compiler import CompiledMaze

from ._errors import ScenarioError

__all__ = ["StateLayout", "state_dtype", "MAX_STATE_BITS"]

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

