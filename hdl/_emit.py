"""Text forms of a cell: RTLIL for Yosys (the gate-level flow's input) and Verilog.

Both name the top module :data:`TOP` and the ports as docs/cell.md spells them
(``rx_policy``, not Amaranth's default ``rx__policy``), and carry no source
locations, so the text depends only on the maze and the tool versions.
"""

from __future__ import annotations

from amaranth.back import rtlil, verilog

from ._cell import Cell

__all__ = ["generate_rtlil", "generate_verilog", "TOP"]

#: Name of the top module in every generated file (``cell`` itself is a Verilog keyword).
TOP = "cellsynth_cell"


def _ports(cell: Cell) -> dict[str, tuple[object, None]]:
    # Directions left to Amaranth (None): a port the cell drives is an output, any other
    # an input, which is exactly the signature's flow. A clock domain of the cell's own
    # (--reset async) brings its clk and rst, where Amaranth adds its default domain's.
    ports = {name: (value, None) for name, (value, _) in cell.ports().items()}
    if cell.domain is not None:
        ports = {"clk": (cell.domain.clk, None), "rst": (cell.domain.rst, None), **ports}
    return ports


def generate_rtlil(cell: Cell) -> str:
    """The cell as RTLIL text.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> text = generate_rtlil(Cell(compile_maze(load_maze("two-path"))))
    >>> "module \\\\cellsynth_cell" in text
    True
    >>> sorted(line.split()[-1] for line in text.splitlines() if " output " in line)
    ['\\\\direction', '\\\\tx_policy', '\\\\tx_success']
    """
    return rtlil.convert(cell, name=TOP, ports=_ports(cell), emit_src=False)


def generate_verilog(cell: Cell) -> str:
    """The cell as Verilog text, through Amaranth's own converter (its built-in Yosys).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> text = generate_verilog(Cell(compile_maze(load_maze("two-path"))))
    >>> "module cellsynth_cell(" in text and "  input rx_policy;" in text
    True
    """
    return verilog.convert(cell, name=TOP, ports=_ports(cell), emit_src=False)
