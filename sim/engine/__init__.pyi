"""The names this package exports and the modules they come from, for type checkers
and for the package's lazy loading (``__init__.py``)."""

from ._caches import clear_caches, kernels_compiled
from ._errors import ClusterError, ScenarioError
from ._execution import Execution
from ._registry import BACKENDS, CAPABILITIES, SIMULATORS, Simulator, simulator
from ._resources import MAX_SECONDS, Estimate, check_resources, check_runs, estimate
from .backends import (
    Activity,
    BackendFactory,
    CellBackend,
    CellTrace,
    GateBackend,
    ModelBackend,
    RtlBackend,
    StuckAt,
    cell_test_vectors,
    gate_backend,
    rtl_backend,
)
from .cluster import check_distributed, simulate_distributed
from .config import (
    AUTHORS_DEFAULTS,
    AUTHORS_PARAMS,
    DWELL,
    INIT_SUCCESS,
    MEET,
    PAIRS,
    PHYSICS,
    SCHEDULERS,
    WALKS,
    Params,
    Scenario,
    bundled_scenarios,
    load_scenario,
    params_for_cell,
    resolve_nodes,
    scenario_from_dict,
)
from .count import simulate_counts
from .harness import simulate
from .state import History, StateLayout, States, Tally, key_value
from .walks import NodeWalks, PathWalks, TableWalks, Walks, walks_for

__all__ = [
    "ScenarioError", "ClusterError",
    # running an ensemble
    "simulate", "simulate_distributed", "check_distributed", "Params", "SCHEDULERS",
    "INIT_SUCCESS", "PHYSICS",
    "AUTHORS_PARAMS", "AUTHORS_DEFAULTS", "params_for_cell", "DWELL", "MEET", "PAIRS",
    "Execution", "History", "Tally",
    "key_value",
    "Scenario", "load_scenario", "scenario_from_dict", "bundled_scenarios", "resolve_nodes",
    "Estimate", "estimate", "check_resources", "check_runs", "MAX_SECONDS",
    # states and the backend protocol
    "States", "StateLayout", "CellBackend", "BackendFactory",
    "ModelBackend", "GateBackend", "StuckAt", "gate_backend", "Activity", "RtlBackend",
    "rtl_backend",
    "CellTrace", "cell_test_vectors",
    # walks
    "Walks", "TableWalks", "PathWalks", "NodeWalks", "walks_for", "WALKS",
    # count space, and every simulator by name
    "simulate_counts", "simulator", "Simulator", "SIMULATORS", "BACKENDS", "CAPABILITIES",
    # caches
    "clear_caches", "kernels_compiled",
]
