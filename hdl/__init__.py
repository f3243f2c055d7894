"""cellsynth.hdl: the synthetic cell as Amaranth logic.

:class:`Cell` is the paper's cell (one binary field per intersection);
:class:`PackedCell` and :class:`OneHotCell` store the same policy in the
packed mixed-radix and one-hot encodings, for comparing hardware cost.
:func:`generate_rtlil` and :func:`generate_verilog` turn a cell into text.

>>> from cellsynth.compiler import compile_maze, load_maze
>>> Cell(compile_maze(load_maze("two-path"))).policy.shape().width
1
"""

from ._cell import Cell, cell_signature, policy_layout
from ._encodings import ENCODINGS, OneHotCell, PackedCell, make_cell
from ._generate import generate_rtlil

__all__ = ["Cell", "PackedCell", "OneHotCell", "ENCODINGS", "make_cell", "cell_signature",
           "policy_layout", "generate_rtlil"]
