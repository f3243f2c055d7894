"""The names this package exports and the modules they come from, for type checkers
and for the package's lazy loading (``__init__.py``)."""

from ._chain import chain_report, run_chain
from ._compare import (
    MAX_FIELD_COLUMNS,
    Comparison,
    at_loops,
    axis_of,
    compare,
    comparison_report,
    save_comparison_plot,
)
from ._density import (
    ANIMATIONS,
    LABELLED_NODES,
    animate_density,
    can_write_mp4,
    edge_usage,
    plot_density,
)
from ._faults import DefectRow, defect_report, defect_sweep, random_defects
from ._figures import plot_rho_comparison, plot_state_counts, save_figure, subplots
from ._filter import (
    APPROXIMATE_PARTICLES,
    EXACT_POLICIES,
    PolicyTrace,
    bayes_limit,
    particle_filter,
)
from ._metrics import (
    convergence_loop,
    convergence_of,
    field_marginals,
    homozygosity,
    mean_ci,
    median_range,
    neutral_fields,
    on_target,
    on_target_share,
    on_target_tallies,
    target_policies,
    tv_distance,
)
from ._paper import EXPERIMENTS, Claim, claims_report, run_paper
from ._physics import (
    CONVERGED,
    PHYSICS_MAZES,
    VARIANTS,
    PhysicsRow,
    physics_report,
    physics_study,
    plot_physics,
)
from ._power import (
    ENERGY_RUN,
    activity_json,
    activity_report,
    energy_figures,
    library_power,
    library_wires,
    mapped_energy,
    saif,
)
from ._routes import (
    ROUTE_MAZES,
    RouteRow,
    chance,
    hardest_target,
    plot_routes,
    route_study,
    routes_report,
)
from ._rules import (
    LOCK_SHARE,
    RULE_MAZES,
    AxisPoint,
    RuleStudy,
    plot_rho_axis,
    rho_axis,
    rule_hardware,
    rules_report,
)
from ._simulate_report import simulate_report
from ._sweep import MAX_RUNS, Sweep, load_sweep, run_one, run_sweep, sweep_report
from ._sweep_store import DB_SCHEMA, SCHEMA

__all__ = [
    # references
    "particle_filter", "bayes_limit", "PolicyTrace", "EXACT_POLICIES", "APPROXIMATE_PARTICLES",
    # metrics
    "tv_distance", "field_marginals", "target_policies", "on_target", "on_target_share",
    "on_target_tallies",
    "convergence_loop", "convergence_of", "neutral_fields", "homozygosity",
    "mean_ci", "median_range",
    # comparisons, faults, reports
    "compare", "Comparison", "at_loops", "axis_of", "comparison_report", "save_comparison_plot",
    "MAX_FIELD_COLUMNS",
    "physics_study", "physics_report", "plot_physics", "PhysicsRow", "PHYSICS_MAZES",
    "VARIANTS", "CONVERGED",
    "defect_sweep", "random_defects", "DefectRow", "defect_report", "simulate_report",
    # activity, power and energy
    "saif", "library_wires", "library_power", "energy_figures", "activity_report",
    "activity_json", "mapped_energy", "ENERGY_RUN",
    # studies
    "run_paper", "Claim", "claims_report", "EXPERIMENTS",
    "Sweep", "load_sweep", "run_sweep", "run_one", "sweep_report", "SCHEMA", "DB_SCHEMA",
    "MAX_RUNS",
    "run_chain", "chain_report",
    "route_study", "routes_report", "plot_routes", "RouteRow", "ROUTE_MAZES", "chance",
    "hardest_target",
    "rho_axis", "rule_hardware", "rules_report", "plot_rho_axis", "AxisPoint", "RuleStudy",
    "RULE_MAZES", "LOCK_SHARE",
    # figures
    "plot_state_counts", "plot_density", "plot_rho_comparison", "edge_usage", "subplots",
    "save_figure", "animate_density", "can_write_mp4", "ANIMATIONS", "LABELLED_NODES",
]
