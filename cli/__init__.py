"""cellsynth: a hardware-design toolchain for synthetic cells that learn a cyclic maze.

The package root holds only the version and the command line (``cellsynth``,
or ``python -m cellsynth``); the work is done by three packages, each a layer
over the one before it:

- :mod:`cellsynth.compiler`: mazes, their checks and bit budgets (graph reasoning);
- :mod:`cellsynth.hdl`: the cell in Amaranth, Yosys synthesis, the netlist, the proof;
- :mod:`cellsynth.sim`: the simulation engine and the analysis built on it.

>>> import cellsynth
>>> isinstance(cellsynth.__version__, str)
True
"""

__version__ = "0.2.0"

__all__ = ["__version__"]
