"""What the layers above the engine (analysis, the command line, the bench) need of it and
users do not: the engine's own parts, named once here so that no caller reaches into a
private module."""

from ._jit import jit
from ._resources import available_memory, measured_peak
from .backends import MAX_RTL_CELLS, SIGNALS
from .backends.gate import WORD_OPS, GatePlan, evaluate
from .config import MAX_COUNT, check_targets
from .count import (
    MAX_COUNT_BITS,
    MAX_SEQUENTIAL_BATCHES,
    NUMPY_LIMIT,
    TransitionTables,
    communicate_counts,
    hypergeometric,
    multivariate_hypergeometric,
    pair_rule,
    physics_matrix,
    sequential_counts,
    transition_tables,
)
from .draws import pair_levels
from .harness import initial_states
from .state import (
    DENSE_BITS,
    LISTED,
    MAX_TALLY,
    WORD_BITS,
    HistoryBuilder,
    pack,
    state_dtype,
    unpack,
    words_for,
)
from .walks import (
    MAX_WALK_INDEX,
    TABLE_POLICIES,
    MazeArrays,
    WalkFacts,
    WalkTables,
    longest_loop_steps,
    maze_arrays,
    passes_targets,
    record_every,
    tables_for,
    walk_cells,
    walk_edges,
    walk_tables,
)

__all__ = [
    "jit", "MAX_RTL_CELLS", "SIGNALS", "GatePlan", "WORD_OPS", "evaluate",
    "MAX_COUNT", "available_memory", "check_targets", "measured_peak",
    "MAX_COUNT_BITS", "MAX_SEQUENTIAL_BATCHES", "NUMPY_LIMIT", "TransitionTables",
    "communicate_counts", "sequential_counts", "hypergeometric", "multivariate_hypergeometric",
    "pair_rule",
    "physics_matrix", "transition_tables", "pair_levels", "initial_states",
    "DENSE_BITS", "LISTED", "MAX_TALLY", "WORD_BITS", "HistoryBuilder", "pack",
    "state_dtype", "unpack", "words_for",
    "MAX_WALK_INDEX", "TABLE_POLICIES", "MazeArrays", "WalkFacts", "WalkTables",
    "maze_arrays", "longest_loop_steps", "passes_targets", "record_every", "tables_for",
    "walk_cells", "walk_edges", "walk_tables",
]
