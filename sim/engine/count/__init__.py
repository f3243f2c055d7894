"""Count space: the same ensemble as counts of occupied states, for populations of up to
10^12 cells, its transition tables enumerated from the gate netlist."""

from ._dense import (
    MAX_COUNT_BITS,
    MAX_SEQUENTIAL_BATCHES,
    TransitionTables,
    communicate_counts,
    pair_rule,
    physics_matrix,
    sequential_counts,
    simulate_counts,
    transition_tables,
)
from ._sampling import NUMPY_LIMIT, hypergeometric, multivariate_hypergeometric
from ._sparse import MAX_OCCUPIED

__all__ = ["simulate_counts", "transition_tables", "TransitionTables", "pair_rule",
           "physics_matrix", "communicate_counts", "sequential_counts", "MAX_COUNT_BITS",
           "MAX_SEQUENTIAL_BATCHES",
           "MAX_OCCUPIED", "hypergeometric", "multivariate_hypergeometric", "NUMPY_LIMIT"]
