"""Walks: how cells' ``direction`` outputs become their walks, three ways behind one
protocol (:class:`Walks`): tables for small mazes, paths where the compiler listed every
walk, node by node otherwise; the same facts to the bit."""

from ._choice import auto_walks, check_walks, clear_walk_caches, walks_for
from ._nodes import (
    MazeArrays,
    NodeWalks,
    direction_codes,
    maze_arrays,
    passes_targets,
    walk_cells,
    walk_edges,
    walk_thresholds,
)
from ._paths import PATH_WALKS, PathWalks, WalkPaths, descend, paths_for, walk_paths
from ._protocol import (
    WALKS,
    Conditions,
    Direction,
    Walked,
    WalkFacts,
    Walks,
    prepared,
    thresholds,
)
from ._tables import (
    MAX_WALK_INDEX,
    TABLE_POLICIES,
    TableWalks,
    WalkTables,
    add_codes,
    tables_for,
    walk_tables,
)
from ._transit import (
    TransitPlan,
    longest_loop_steps,
    record_every,
    target_reach,
    transit_plan,
)

__all__ = [
    "Walks", "Walked", "WalkFacts", "Conditions", "Direction", "WALKS", "walks_for",
    "auto_walks", "check_walks", "clear_walk_caches", "thresholds", "prepared",
    "TableWalks", "WalkTables", "walk_tables", "tables_for", "add_codes", "TABLE_POLICIES",
    "MAX_WALK_INDEX",
    "PathWalks", "WalkPaths", "walk_paths", "paths_for", "descend", "PATH_WALKS",
    "NodeWalks", "MazeArrays", "maze_arrays", "walk_cells", "walk_thresholds",
    "direction_codes", "walk_edges", "passes_targets",
    "TransitPlan", "transit_plan", "target_reach", "record_every", "longest_loop_steps",
]
