"""cellsynth.sim.engine: the simulation engine (the third layer, above hdl).

The harness (:func:`simulate`) alone draws the randomness of a run; the
backends answer only what the cell's circuit would. Every per-cell backend
implements :class:`CellBackend` in full: :class:`ModelBackend` (the
behavioural model, numpy on field codes), :class:`GateBackend` (the
synthesized netlist, 64 cells a machine word) and :class:`RtlBackend`
(Amaranth's simulator, a few cells). Given a seed they give identical
histories. :func:`simulate_counts` runs the same ensemble in count space for
populations of 10^12 cells, its transition tables enumerated from the gate
netlist. :func:`simulator` gives any of them by name, for text interfaces.

>>> from cellsynth.compiler import compile_maze, load_maze
>>> cm = compile_maze(load_maze("two-path"))
>>> p = Params(cells=200, loops=4)
>>> simulate(cm, p, GateBackend).same(simulate(cm, p, ModelBackend))
True
"""

from ._count import (
                     MAX_COUNT_BITS,
                     MAX_SEQUENTIAL_BATCHES,
                     TransitionTables,
                     communicate_counts,
                     pair_rule,
                     physics_matrix,
                     simulate_counts,
                     transition_tables,
)
from ._errors import ScenarioError
from ._gate import GateBackend, GatePlan, StuckAt, gate_backend
from ._harness import (
    CELLS_PER_THREAD,
    WALKS,
    Walks,
    initial_states,
    pair_levels,
    simulate,
    threads_for,
    threads_to_use,
    walks_for,
)
from ._history import DENSE_BITS, LISTED, MAX_TALLY, History, HistoryBuilder, Tally
from ._lanes import pack, unpack, words_for
from ._model import ModelBackend
from ._params import INIT_SUCCESS, MAX_COUNT, SCHEDULERS, Params, check_targets, resolve_nodes
from ._protocol import BackendFactory, CellBackend
from ._registry import BACKENDS, CAPABILITIES, SIMULATORS, Simulator, simulator
from ._resources import (
    MAX_SECONDS,
    Estimate,
    available_memory,
    check_resources,
    estimate,
    measured_peak,
)
from ._rtl import MAX_RTL_CELLS, RtlBackend, rtl_backend
from ._sampling import NUMPY_LIMIT, hypergeometric, multivariate_hypergeometric
from ._scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict
from ._state import WORD_BITS, StateLayout, States, key_value, state_dtype
from ._vcd import SIGNALS, CellTrace
from ._vectors import cell_test_vectors
from ._walk_paths import PATH_WALKS, WalkPaths, descend, paths_for, walk_paths
from ._walk_tables import MAX_WALK_INDEX, TABLE_POLICIES, WalkTables, tables_for, walk_tables
from ._walker import (
    Execution,
    MazeArrays,
    maze_arrays,
    passes_targets,
    walk_cells,
    walk_edges,
)

__all__ = [
    "ScenarioError",
    # parameters, scenarios, records
    "Params", "SCHEDULERS", "INIT_SUCCESS", "MAX_COUNT", "resolve_nodes", "check_targets",
    "Scenario", "load_scenario", "scenario_from_dict", "bundled_scenarios",
    "History", "HistoryBuilder", "Tally", "MAX_TALLY", "DENSE_BITS", "LISTED",
    # states, walks and walk tables
    "States", "StateLayout", "state_dtype", "WORD_BITS", "key_value",
    "MazeArrays", "maze_arrays", "Execution", "walk_cells", "walk_edges",
    "passes_targets",
    "Walks", "walks_for", "WALKS", "TABLE_POLICIES",
    "WalkTables", "walk_tables", "tables_for", "MAX_WALK_INDEX",
    "WalkPaths", "walk_paths", "paths_for", "descend", "PATH_WALKS",
    # the harness and the backend protocol
    "simulate", "initial_states", "pair_levels", "threads_for", "threads_to_use",
    "CELLS_PER_THREAD", "CellBackend", "BackendFactory",
    # backends
    "ModelBackend", "GateBackend", "GatePlan", "StuckAt", "gate_backend",
    "RtlBackend", "rtl_backend", "MAX_RTL_CELLS", "CellTrace", "SIGNALS",
    "pack", "unpack", "words_for",
    # count space
    "simulate_counts", "transition_tables", "TransitionTables", "pair_rule", "physics_matrix",
    "MAX_COUNT_BITS", "MAX_SEQUENTIAL_BATCHES", "communicate_counts",
    "hypergeometric", "multivariate_hypergeometric", "NUMPY_LIMIT",
    # the testbench's vectors
    "cell_test_vectors",
    # resources
    "Estimate", "estimate", "check_resources", "available_memory", "MAX_SECONDS", "measured_peak",
    # by name
    "BACKENDS", "SIMULATORS", "CAPABILITIES", "Simulator", "simulator",
]
