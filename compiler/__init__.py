"""cellsynth.compiler: mazes in, bit budgets and compiled mazes out (the graph reasoning).

This is the bottom layer: it imports no other part of cellsynth. Load a maze
(:func:`load_maze`), compile it (:func:`compile_maze`) and read its bit budget
(:func:`budget_report`, :func:`budget_json`). The frozen :class:`CompiledMaze`
is what :mod:`cellsynth.hdl` and :mod:`cellsynth.sim` consume. The project's
base error, :class:`CellsynthError`, lives here so that every layer can derive
from it.

>>> from cellsynth.compiler import budget_json, compile_maze, load_maze
>>> cm = compile_maze(load_maze("circulatory"))
>>> cm.B, budget_json(cm)["loops"]
(7, 28)
>>> cm.walk(cm.policy_word((0, 0))).nodes
(2, 3, 10, 11, 12, 13, 14, 15, 1)
"""

import lazy_loader as _lazy

# Each name is imported from its module when first used (the names and their modules
# are in __init__.pyi), so that a command loads only what it runs.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
