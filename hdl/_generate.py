"""Text forms of a cell: RTLIL for Yosys (and for the gate-level flow)."""

from __future__ import annotations

from amaranth.back import rtlil

from ._cell import Cell

__all__ = ["generate_rtlil", "TOP"]

#: Name of the top module in every generated file (``cell`` itself is a Verilog keyword).
TOP = "cellsynth_cell"


def generate_rtlil(cell: Cell) -> str:
    """The cell as RTLIL text, top module :data:`TOP`, without source locations (so that
    the text depends only on the maze, not on where cellsynth is installed).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> text = generate_rtlil(Cell(compile_maze(load_maze("two-path"))))
    >>> "module \\\\cellsynth_cell" in text and "wire width 1 output" in text
    True
    """
    return rtlil.convert(cell, name=TOP, emit_src=False)
