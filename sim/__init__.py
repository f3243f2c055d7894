"""cellsynth.sim: ensembles of synthetic cells, and the references they are checked against.

The public API of the simulation job, from two layers: the engine
(:mod:`cellsynth.sim.engine`: parameters, the harness that alone draws the
randomness, every backend, count space) and the analysis above it
(:mod:`cellsynth.sim.analysis`: the particle filter and the Bayes limit,
metrics, compare, faults, the paper's experiments, sweeps, the bench,
figures). Everything either exports is here too.

>>> from cellsynth.compiler import compile_maze, load_maze
>>> cm = compile_maze(load_maze("four-path"))
>>> p = Params(cells=1000, loops=12)
>>> h = simulate(cm, p, GateBackend)              # the gate-level ensemble
>>> h.same(simulate(cm, p, ModelBackend))         # bit-exact with the behavioural model
True
>>> pf = particle_filter(cm, p)                   # SPEC §6's reference
>>> float(tv_distance(h.policy_distribution()[-1], pf.distribution[-1])) < 0.1
True
"""

from .analysis import (
    particle_filter, bayes_limit, PolicyTrace, tv_distance, field_marginals, target_policies,
    on_target, convergence_loop, mean_ci, median_range, compare, Comparison,
    comparison_report, save_comparison_plot, defect_sweep, random_defects, DefectRow,
    defect_report, simulate_report, run_paper, Claim, claims_report, EXPERIMENTS, Sweep,
    load_sweep, run_sweep, run_one, sweep_report, SCHEMA, run_bench, bench_report, stimulus,
    stimulus_ports, count_against_ppsim, cache_dir, run_chain, chain_report,
    plot_state_counts, plot_density, plot_rho_comparison, edge_usage, subplots, save_figure)
from .engine import (
    ScenarioError, Params, SCHEDULERS, INIT_SUCCESS, resolve_nodes, Scenario, load_scenario,
    scenario_from_dict, bundled_scenarios, History, StateLayout, state_dtype, MAX_STATE_BITS,
    WalkTables, walk_tables, MAX_WALK_INDEX, simulate, initial_states, pair_levels,
    CellBackend, BackendFactory, ModelBackend, GateBackend, GatePlan, StuckAt, gate_backend,
    RtlBackend, rtl_backend, MAX_RTL_CELLS, CellTrace, SIGNALS, pack, unpack, words_for,
    simulate_counts, transition_tables, TransitionTables, pair_rule, physics_matrix,
    MAX_COUNT_BITS, MAX_SEQUENTIAL_BATCHES, communicate_counts, hypergeometric,
    multivariate_hypergeometric, NUMPY_LIMIT, BACKENDS, SIMULATORS, CAPABILITIES, Simulator,
    simulator)

__all__ = [
    # engine
    "ScenarioError", "Params", "SCHEDULERS", "INIT_SUCCESS", "resolve_nodes", "Scenario",
    "load_scenario", "scenario_from_dict", "bundled_scenarios", "History", "StateLayout",
    "state_dtype", "MAX_STATE_BITS", "WalkTables", "walk_tables", "MAX_WALK_INDEX",
    "simulate", "initial_states", "pair_levels", "CellBackend", "BackendFactory",
    "ModelBackend", "GateBackend", "GatePlan", "StuckAt", "gate_backend", "RtlBackend",
    "rtl_backend", "MAX_RTL_CELLS", "CellTrace", "SIGNALS", "pack", "unpack", "words_for",
    "simulate_counts", "transition_tables", "TransitionTables", "pair_rule", "physics_matrix",
    "MAX_COUNT_BITS", "MAX_SEQUENTIAL_BATCHES", "communicate_counts", "hypergeometric",
    "multivariate_hypergeometric", "NUMPY_LIMIT", "BACKENDS", "SIMULATORS", "CAPABILITIES",
    "Simulator", "simulator",
    # analysis
    "particle_filter", "bayes_limit", "PolicyTrace", "tv_distance", "field_marginals",
    "target_policies", "on_target", "convergence_loop", "mean_ci", "median_range", "compare",
    "Comparison", "comparison_report", "save_comparison_plot", "defect_sweep",
    "random_defects", "DefectRow", "defect_report", "simulate_report", "run_paper", "Claim",
    "claims_report", "EXPERIMENTS", "Sweep", "load_sweep", "run_sweep", "run_one",
    "sweep_report", "SCHEMA", "run_bench", "bench_report", "stimulus", "stimulus_ports",
    "count_against_ppsim", "cache_dir", "run_chain", "chain_report", "plot_state_counts",
    "plot_density", "plot_rho_comparison", "edge_usage", "subplots", "save_figure",
]
