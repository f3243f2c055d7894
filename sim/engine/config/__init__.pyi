"""The names this package exports and the modules they come from, for type checkers
and for the package's lazy loading (``__init__.py``)."""

from ._params import (
    AUTHORS_DEFAULTS,
    AUTHORS_PARAMS,
    DWELL,
    INIT_SUCCESS,
    MAX_COUNT,
    MEET,
    PAIRS,
    PHYSICS,
    SCHEDULERS,
    WALKS,
    Params,
    check_targets,
    params_for_cell,
    resolve_nodes,
)
from ._scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict

__all__ = ["Params", "WALKS", "SCHEDULERS", "INIT_SUCCESS", "PHYSICS",
           "AUTHORS_PARAMS", "AUTHORS_DEFAULTS", "params_for_cell", "DWELL", "MEET", "PAIRS",
           "MAX_COUNT", "check_targets", "resolve_nodes", "Scenario", "load_scenario",
           "scenario_from_dict", "bundled_scenarios"]
