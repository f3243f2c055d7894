"""Configuration of runs: parameters and scenario files."""

from ._params import (
    DWELL,
    INIT_SUCCESS,
    MAX_COUNT,
    MEET,
    PAIRS,
    PHYSICS,
    SCHEDULERS,
    Params,
    check_targets,
    resolve_nodes,
)
from ._scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict

__all__ = ["Params", "SCHEDULERS", "INIT_SUCCESS", "PHYSICS", "DWELL", "MEET", "PAIRS",
           "MAX_COUNT", "check_targets", "resolve_nodes", "Scenario", "load_scenario",
           "scenario_from_dict", "bundled_scenarios"]
