"""Waveforms of chosen cells as VCD files (readable in GTKWave), shared by the gate and
rtl backends so that their traces can be compared line by line.

Every clock edge of the cell is one sample 10 ns apart: the inputs driven on
that edge, the outputs seen before it, and the registers after it. The file's
hierarchy is the design's: a top scope ``ensemble`` with the shared ``clk``
(rising on every edge, falling 5 ns later) and ``rst``, and under it one scope per
traced cell (``ensemble.cell17``), an instance of ``cellsynth_cell`` holding its
ports and its two registers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from vcd import VCDWriter

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import PORTS, cell_ports, port_widths

__all__ = ["CellTrace", "SIGNALS"]


#: The signals a cell may have traced, in file order: the ports, then its registers (a
#: trace holds those of its cell, :attr:`CellTrace.signals`).
SIGNALS = (*PORTS, "policy", "success")


class CellTrace:
    """A VCD file with one scope per traced cell (``cell17`` and so on)."""

    def __init__(self, path: str | Path, compiled: CompiledMaze, cells: Sequence[int]) -> None:
        self.cells = list(cells)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.file = open(path, "w")
        # No date: the same run writes the same file.
        self.writer = VCDWriter(self.file, timescale="1 ns", date="", version="cellsynth")
        widths = port_widths(compiled)
        #: The signals traced per cell: the ports this cell has, then its registers.
        self.signals = (*cell_ports(compiled), "policy", "success")
        self.clock = self.writer.register_var("ensemble", "clk", "wire", size=1, init=0)
        self.reset = self.writer.register_var("ensemble", "rst", "wire", size=1, init=0)
        self.vars = {(c, name): self.writer.register_var(
            f"ensemble.cell{c}", name, "reg" if name in ("policy", "success") else "wire",
            size=widths[name], init=0) for c in self.cells for name in self.signals}
        self.time = 0

    def sample(self, values: Mapping[str, np.ndarray]) -> None:
        """Record one clock edge; ``values[name][i]`` belongs to traced cell ``cells[i]``."""
        self.time += 10
        self.writer.change(self.clock, self.time, 1)
        rst = values.get("rst")
        self.writer.change(self.reset, self.time, int(np.asarray(rst).any()) if rst is not None
                           else 0)
        for name in self.signals:
            row = values.get(name)
            if row is None:
                continue
            for c, value in zip(self.cells, np.asarray(row).tolist()):
                self.writer.change(self.vars[(c, name)], self.time, int(value))
        self.writer.change(self.clock, self.time + 5, 0)

    def close(self) -> None:
        self.writer.close(self.time + 10)
        self.file.close()
