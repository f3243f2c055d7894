"""cellsynth.sim: ensembles of synthetic cells, and the references they are checked against.

:func:`simulate` runs the shared harness (all randomness drawn there) over a
cell backend: :class:`ModelBackend` is the fast behavioural model.
:func:`particle_filter` and :func:`bayes_limit` are SPEC §6's references.

>>> from cellsynth.compiler import compile_maze, load_maze
>>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=200, loops=3))
>>> int(h.alive[-1] + h.lost[-1])
200
"""

from ._backend import CellBackend, ModelBackend, StateLayout
from ._backends import BACKEND_NAMES, BACKENDS, backend_named, run_named
from ._count import simulate_counts, transition_tables
from ._filter import PolicyTrace, bayes_limit, particle_filter
from ._metrics import (convergence_loop, mean_ci, median_range, on_target, target_policies,
                       tv_distance)
from ._report import simulate_report
from ._harness import BackendFactory, initial_states, simulate
from ._history import History
from ._params import INIT_SUCCESS, SCHEDULERS, Params
from ._scenario import Scenario, load_scenario, scenario_from_dict
from ._tables import WalkTables, walk_tables

__all__ = [
    "simulate", "Params", "History", "SCHEDULERS", "INIT_SUCCESS",
    "CellBackend", "BackendFactory", "ModelBackend", "StateLayout", "initial_states",
    "Scenario", "load_scenario", "scenario_from_dict",
    "WalkTables", "walk_tables", "BACKENDS", "BACKEND_NAMES", "backend_named", "run_named",
    "simulate_counts", "transition_tables",
    "particle_filter", "bayes_limit", "PolicyTrace",
    "tv_distance", "target_policies", "on_target", "convergence_loop", "mean_ci", "median_range",
    "simulate_report",
]
