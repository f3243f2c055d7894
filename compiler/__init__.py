"""cellsynth.compiler: mazes in, bit budgets and compiled mazes out.

Load a maze (:func:`load_maze`), compile it (:func:`compile_maze`) and read its
bit budget (:func:`budget_report`). The :class:`CompiledMaze` is what the
:mod:`cellsynth.hdl` and :mod:`cellsynth.sim` packages consume.

>>> from cellsynth.compiler import compile_maze, load_maze
>>> compile_maze(load_maze("four-path")).B
3
"""

from ._compile import (CompiledMaze, Intersection, LoopCounts, Walk, compile_maze,
                       field_bits)
from ._encodings import Encoding, compare_encodings
from ._errors import (CellsynthError, EquivalenceError, MazeError, ScenarioError,
                      SynthesisError)
from ._load import bundled_mazes, dump_maze_json, load_maze, parse_maze_json
from ._generate import random_maze
from ._layout import maze_layout
from ._maze import Maze, NodeId, RawEdge, RawNode, build_maze
from ._report import budget_report, budget_json

__all__ = [
    # errors
    "CellsynthError", "MazeError", "ScenarioError", "SynthesisError", "EquivalenceError",
    # mazes
    "Maze", "NodeId", "RawNode", "RawEdge", "build_maze",
    "load_maze", "parse_maze_json", "dump_maze_json", "bundled_mazes", "random_maze",
    # compilation
    "CompiledMaze", "Intersection", "Walk", "LoopCounts", "compile_maze", "field_bits",
    # reports
    "Encoding", "compare_encodings", "budget_report", "budget_json", "maze_layout",
]
