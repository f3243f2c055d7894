"""cellsynth.sim.engine: the simulation engine (the third layer, above hdl).

The harness (:func:`simulate`) alone draws the randomness of a run, as a loop of named
stages; the backends answer only what the cell's circuit would. Every per-cell backend
implements :class:`CellBackend` in full: :class:`ModelBackend` (the behavioural model,
numpy on field codes), :class:`GateBackend` (the synthesized netlist, 64 cells a machine
word) and :class:`RtlBackend` (Amaranth's simulator, a few cells). Given a seed they give
identical histories, whatever the way of walking (:class:`Walks`) and the threads
(:class:`Execution`). :func:`simulate_counts` runs the same ensemble in count space for
populations of 10^12 cells. :func:`simulator` gives any of them by name, for text
interfaces.

The subpackages hold the parts: ``config`` (parameters, scenarios, resources), ``draws``
(the random stream and every draw made of it), ``state`` (states, the record),
``walks``, ``backends`` (``backends.gate`` the gate backend's plans and kernels),
``count``, ``harness`` (the loop's stages).

>>> from cellsynth.compiler import compile_maze, load_maze
>>> cm = compile_maze(load_maze("two-path"))
>>> p = Params(cells=200, loops=4)
>>> simulate(cm, p, GateBackend).same(simulate(cm, p, ModelBackend))
True
"""

from cellsynth.hdl import clear_caches as _clear_hdl_caches

from ._errors import ScenarioError
from ._execution import Execution
from ._registry import BACKENDS, CAPABILITIES, SIMULATORS, Simulator, simulator
from ._resources import MAX_SECONDS, Estimate, check_resources, check_runs, estimate
from .backends import (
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
from .backends.gate import clear_wiring_cache
from .config import (
    DWELL,
    INIT_SUCCESS,
    MEET,
    PAIRS,
    PHYSICS,
    SCHEDULERS,
    Params,
    Scenario,
    bundled_scenarios,
    load_scenario,
    resolve_nodes,
    scenario_from_dict,
)
from .count import simulate_counts
from .harness import simulate
from .state import History, StateLayout, States, Tally, key_value
from .walks import WALKS, NodeWalks, PathWalks, TableWalks, Walks, clear_walk_caches, walks_for

__all__ = [
    "ScenarioError",
    # running an ensemble
    "simulate", "Params", "SCHEDULERS", "INIT_SUCCESS", "PHYSICS", "DWELL", "MEET", "PAIRS",
    "Execution", "History", "Tally",
    "key_value",
    "Scenario", "load_scenario", "scenario_from_dict", "bundled_scenarios", "resolve_nodes",
    "Estimate", "estimate", "check_resources", "check_runs", "MAX_SECONDS",
    # states and the backend protocol
    "States", "StateLayout", "CellBackend", "BackendFactory",
    "ModelBackend", "GateBackend", "StuckAt", "gate_backend", "RtlBackend", "rtl_backend",
    "CellTrace", "cell_test_vectors",
    # walks
    "Walks", "TableWalks", "PathWalks", "NodeWalks", "walks_for", "WALKS",
    # count space, and every simulator by name
    "simulate_counts", "simulator", "Simulator", "SIMULATORS", "BACKENDS", "CAPABILITIES",
    # caches
    "clear_caches",
]


def clear_caches() -> None:
    """Forget what runs keep per compiled maze and process (walk tables and trees, the
    gate backend's wirings, the synthesized netlists): each is rebuilt when next needed,
    the same."""
    clear_walk_caches()
    clear_wiring_cache()
    _clear_hdl_caches()
