"""The names this package exports and the modules they come from, for type checkers
and for the package's lazy loading (``__init__.py``)."""

from ._authors import MAX_AUTHORS_NODES, authors_network, population
from ._budget import budget_json, budget_report
from ._bundled import bundled_mazes
from ._cache import cache_dir
from ._compile import CompiledMaze, Intersection, LoopCounts, Walk, compile_maze, field_bits
from ._credit import CreditMap, Segment, check_credit
from ._encoding_bits import ENCODING_NAMES, Encoding, compare_encodings, encoding_of, packing_note
from ._errors import CellsynthError, MazeError
from ._files import MAX_INPUT_BYTES, InputFileError, check_input, read_input
from ._layout import maze_layout
from ._load import dump_maze_json, load_maze, parse_maze_json
from ._maze import Maze, NodeId, RawEdge, RawNode, build_maze
from ._random import random_maze, random_network
from ._rules import (
    AUTHORS_CELL,
    CREDIT_RULES,
    DEFAULT_RULE,
    RENAMED,
    RESETS,
    RULES,
    STUDIED_RULES,
    WHOLE_RULES,
    Spell,
    cell_with_authors,
    check_rule,
)
from ._text import FORMATS, SCHEMA_VERSION, check_format, did_you_mean, format_table, si
from ._vascular import vascular_tree

__all__ = [
    # errors, and the one reader of users' files
    "CellsynthError", "MazeError", "InputFileError", "read_input", "check_input",
    "MAX_INPUT_BYTES",
    # mazes
    "Maze", "NodeId", "RawNode", "RawEdge", "build_maze",
    "load_maze", "parse_maze_json", "dump_maze_json", "bundled_mazes", "random_maze",
    "random_network", "vascular_tree", "authors_network", "MAX_AUTHORS_NODES", "population",
    "maze_layout",
    # compilation
    "CompiledMaze", "Intersection", "Walk", "LoopCounts", "compile_maze", "field_bits",
    # credit and encounter rules
    "CREDIT_RULES", "Segment", "CreditMap", "check_credit", "RULES", "DEFAULT_RULE",
    "WHOLE_RULES", "RENAMED", "STUDIED_RULES", "AUTHORS_CELL",
    "cell_with_authors", "Spell", "RESETS",
    "check_rule",
    # encodings and reports
    "Encoding", "ENCODING_NAMES", "compare_encodings", "encoding_of", "packing_note",
    "budget_report", "budget_json", "FORMATS", "SCHEMA_VERSION", "check_format", "format_table",
    "si", "did_you_mean",
    # the cache
    "cache_dir",
]
