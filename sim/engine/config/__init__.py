"""Configuration of runs: parameters and scenario files."""

from ._params import INIT_SUCCESS, MAX_COUNT, SCHEDULERS, Params, check_targets, resolve_nodes
from ._scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict

__all__ = ["Params", "SCHEDULERS", "INIT_SUCCESS", "MAX_COUNT", "check_targets",
           "resolve_nodes", "Scenario", "load_scenario", "scenario_from_dict",
           "bundled_scenarios"]
