"""``cellsynth compare``: an ensemble backend against the particle filter and the Bayes limit.

For each ρ and seed the ensemble runs with M cells; an M-particle filter runs
with an independent seed; the Bayes limit is exact. Three figures per ρ, each
the total-variation distance averaged over loops 1..T and then over seeds:

- ``to_filter``: ensemble against the filter, the paper's claim;
- ``to_bayes``: ensemble against the limit;
- the ``floor``: two independent filters against each other, the pure
  sampling error at this M, which is what "nearly identical" is judged by.

The same distances are given per field (its marginal distribution): where a
field carries no information (the circulatory maze's node 2 with the target
in the leg) its value drifts at random in every finite ensemble, and that
neutral drift dominates the distance between whole policy words. Where the
policy word is too long for a dense distribution (more than
:data:`~cellsynth.sim.engine.DENSE_BITS` bits) only the per-field distances
exist and the whole-word ones are reported as absent; the Bayes limit is then
the approximation :func:`~._filter.bayes_limit` states.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from cellsynth.compiler import SCHEMA_VERSION, CompiledMaze, format_table
from cellsynth.sim.engine import (
    BackendFactory,
    History,
    Params,
    ScenarioError,
    check_runs,
    simulate,
    simulator,
)
from cellsynth.sim.engine._internal import DENSE_BITS, longest_loop_steps, record_every

from ._figures import loop_ticks, plot_rho_comparison, save_figure, subplots
from ._filter import PolicyTrace, bayes_limit, particle_filter
from ._metrics import homozygosity, mean_ci, neutral_fields, on_target_share, tv_distance
from ._twosample import (
    COMBINED_FALSE_ALARM,
    LEVEL,
    PERMUTATIONS,
    TwoSample,
    runs_needed,
    smallest_p,
    two_sample,
)

__all__ = ["Comparison", "compare", "comparison_report", "save_comparison_plot",
           "plot_field_comparison", "MAX_FIELD_COLUMNS"]

#: Past this many intersections the report summarizes the per-field distances.
MAX_FIELD_COLUMNS = 8


@dataclass(frozen=True)
class Comparison:
    """Per ρ: mean TV distances per seed; plus the floor and the filter's own error."""

    compiled: CompiledMaze
    params: Params
    backend: str
    to_filter: dict[float, list[float]]
    to_bayes: dict[float, list[float]]
    floor: list[float]
    filter_to_bayes: list[float]
    field_to_filter: dict[float, list[list[float]]]
    field_floor: list[list[float]]
    first: dict[float, History] = field(repr=False)
    filter: PolicyTrace = field(repr=False)
    bayes: PolicyTrace = field(repr=False)
    #: The two-sample test per ρ (ensemble runs against filter runs), and the calibration:
    #: filter runs against independent filter runs (None with fewer than 3 seeds).
    tests: dict[float, TwoSample] | None = None
    calibration: TwoSample | None = None
    #: Fields (0-based) carrying no information for the targets, and per ρ (and for the
    #: filter, key None) the mean homozygosity of each at the last loop: their drift.
    neutral: tuple[int, ...] = ()
    drift: dict[float | None, list[float]] = field(default_factory=dict)
    #: Per ρ (and for the filter, key None) every seed's field shares, stacked:
    #: (seeds, loops + 1, I, V); the per-field figure draws their means and spreads.
    runs: dict[float | None, np.ndarray] = field(default_factory=dict, repr=False)
    #: Per ρ (and for the filter, key None) every seed's share of alive cells on a target's
    #: route, (seeds, loops + 1).
    on_route: dict[float | None, np.ndarray] = field(default_factory=dict, repr=False)

    def as_json(self) -> dict[str, Any]:
        whole = not self.neutral       # a neutral field's drift would dominate whole words
        axis = axis_of(self.params)    # the key of each value's entries: rho, or p_meet

        def words(values: list[float]) -> dict[str, Any] | None:
            return summary(values) if whole else None

        def summary(values: list[float]) -> dict[str, Any] | None:
            if any(np.isnan(values)):
                return None            # no whole-word distance: the word is too long
            mean, low, high = mean_ci(values)
            return {"mean": mean, "ci95": [low, high], "per_seed": values}
        return {"schema_version": SCHEMA_VERSION, "maze": self.compiled.maze.name,
                "backend": self.backend,
                "params": self.params.as_dict(), "seeds": len(self.floor),
                "bayes_method": self.bayes.method,
                "neutral_fields": [str(self.compiled.intersections[k].node)
                                   for k in self.neutral],
                "drift": {"filter": self.drift.get(None, []),
                          axis: [{axis: rho, "homozygosity": self.drift.get(rho, [])}
                                 for rho in self.to_filter]},
                "floor": words(self.floor), "filter_to_bayes": words(self.filter_to_bayes),
                "field_floor": [summary(list(v)) for v in zip(*self.field_floor)],
                "two_sample": None if self.calibration is None or self.tests is None else {
                    "calibration": self.calibration.as_json(),
                    axis: [{axis: rho, **t.as_json()} for rho, t in self.tests.items()]},
                axis: [{axis: rho, "to_filter": words(self.to_filter[rho]),
                         "to_bayes": words(self.to_bayes[rho]),
                         "fields_to_filter": [summary(list(v))
                                              for v in zip(*self.field_to_filter[rho])]}
                        for rho in self.to_filter]}


def _mean_tv(a: np.ndarray | None, b: np.ndarray | None) -> float:
    """Mean TV over loops 1..T; NaN where a dense distribution is absent."""
    if a is None or b is None:
        return float("nan")
    return round(float(tv_distance(a, b)[1:].mean()), 6)


def _field_tv(a: np.ndarray, b: np.ndarray) -> list[float]:
    """Per field, the mean TV of its code shares (arrays (loops + 1, I, V))."""
    return [_mean_tv(a[:, k], b[:, k]) for k in range(a.shape[1])]


def _dense(history: History) -> np.ndarray | None:
    return history.policy_distribution() if history.dense else None


def axis_of(params: Params) -> str:
    """What a comparison's values are: ρ under the loop model, p_meet under transit."""
    return "p_meet" if params.transit else "rho"


def at_loops(compiled: CompiledMaze, params: Params) -> Params:
    """The run that reads a transit ensemble at mean loops 0..T (``params.loops``): a record
    every step, for T + 1 times the expected steps of the maze's slowest loop (so that the
    alive cells complete T loops on average), the target schedule's loops turned into
    the same steps as ``params`` gives them. A loop run is its own reading."""
    if not params.transit:
        return params
    longest = longest_loop_steps(compiled, params)
    if longest is None:
        raise ScenarioError(f"Maze {compiled.maze.name!r} has a cycle that avoids start: a "
                            f"trapped cell never completes a loop, so a transit ensemble "
                            f"has no mean loop to compare at")
    every = record_every(compiled, params)
    steps = (params.loops + 1) * max(1, math.ceil(longest))
    schedule = tuple(((t - 1) * every + 1, targets) for t, targets in params.schedule)
    return params.with_(record_every=1, loops=steps, schedule=schedule)


def _ensemble(compiled: CompiledMaze, params: Params, backend: BackendFactory | str) -> History:
    """An ensemble's history at loops 0..T (a transit run read at mean loops, its records
    then loop t's under ``params``, as the filter's are)."""
    run = at_loops(compiled, params)
    history = (simulator(backend)(compiled, run) if isinstance(backend, str)
               else simulate(compiled, run, backend))
    return replace(history.at_loops(params.loops), params=params) if params.transit else history


def compare(compiled: CompiledMaze, params: Params, backend: BackendFactory | str,
            rhos: Sequence[float], seeds: int,
            progress: Callable[[int, int], None] | None = None) -> Comparison:
    """Run the comparison (see the module docstring); seeds are params.seed + 0..seeds−1.

    ``rhos`` are ρ values, or under transit physics p_meet values (:func:`axis_of`); a
    transit ensemble is read at mean loops 1..T against the loop-indexed filter
    (:func:`at_loops`). ``backend`` is a backend factory or a name (``count`` included);
    ``progress`` is called with (runs done, runs in all) as the filters and ensembles
    finish."""
    name = backend if isinstance(backend, str) else getattr(backend, "name", "model")
    axis = axis_of(params)
    top = params.with_(**{axis: max(rhos, default=getattr(params, axis))})
    check_runs(compiled, at_loops(compiled, top), name, seeds * (len(rhos) + 2),
               "This comparison", f"--seeds or {axis} values")
    total, done = seeds * (len(rhos) + 2), 0

    def ran() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    def filtered(offset: int, s: int) -> PolicyTrace:
        trace = particle_filter(compiled, params.with_(seed=params.seed + offset + s))
        ran()
        return trace

    bayes = bayes_limit(compiled, params)
    filters = [filtered(1000, s) for s in range(seeds)]
    others = [filtered(2000, s) for s in range(seeds)]
    floor = [_mean_tv(f.dense, g.dense) for f, g in zip(filters, others)]
    field_floor = [_field_tv(f.fields, g.fields) for f, g in zip(filters, others)]
    field_to_filter: dict[float, list[list[float]]] = {}
    to_filter: dict[float, list[float]] = {}
    to_bayes: dict[float, list[float]] = {}
    first: dict[float, History] = {}
    fields: dict[float, list[np.ndarray]] = {}
    routes: dict[float | None, list[np.ndarray]] = {None: [f.on_target for f in filters]}
    for rho in rhos:
        to_filter[rho], to_bayes[rho], field_to_filter[rho], fields[rho] = [], [], [], []
        for s in range(seeds):
            history = _ensemble(compiled, params.with_(**{axis: rho, "seed": params.seed + s}),
                                backend)
            ran()
            dist = _dense(history)
            to_filter[rho].append(_mean_tv(dist, filters[s].dense))
            to_bayes[rho].append(_mean_tv(dist, bayes.dense))
            fields[rho].append(history.field_distribution())
            routes.setdefault(rho, []).append(on_target_share(history))
            field_to_filter[rho].append(_field_tv(fields[rho][-1], filters[s].fields))
            first.setdefault(rho, history)
    neutral = neutral_fields(compiled, params)
    # Every run's field shares, (seeds, loops + 1, I, V), per rho and for the filter (None).
    runs: dict[float | None, np.ndarray] = {None: np.stack([f.fields for f in filters])}
    runs.update({rho: np.stack(fields[rho]) for rho in rhos})
    drift = {key: _drift(value[:, -1], neutral) for key, value in runs.items()}
    tests, calibration = None, None
    informative = [k for k in range(compiled.I) if k not in neutral]
    if seeds >= 3 and informative:
        # Neutral fields drift in every finite ensemble: they are reported by their drift,
        # and the test looks at the fields that carry information.
        def pick(stacked: np.ndarray) -> np.ndarray:
            return stacked[:, 1:, informative]     # loops 1..T (shares_of), stacked runs
        reference = pick(runs[None])
        calibration = two_sample(pick(np.stack([g.fields for g in others])), reference,
                                 params.seed)
        tests = {rho: two_sample(pick(runs[rho]), reference, params.seed) for rho in rhos}
    name = backend if isinstance(backend, str) else getattr(backend, "name", str(backend))
    return Comparison(compiled, params, name, to_filter,
                      to_bayes, floor, [_mean_tv(f.dense, bayes.dense)
                                        for f in filters], field_to_filter, field_floor,
                      first, filters[0], bayes, tests, calibration, neutral, drift, runs,
                      {key: np.array(value) for key, value in routes.items()})


def comparison_report(c: Comparison, format: str = "text") -> str:
    """A table of the distances, with 95 % intervals over seeds."""
    if format == "json":
        return json.dumps(c.as_json(), indent=2)
    many = c.compiled.I > MAX_FIELD_COLUMNS
    fields = (["fields to filter (mean)", "worst field"] if many else
              [f"field {k + 1} to filter" for k in range(c.compiled.I)])

    def per_field(runs: list[list[float]]) -> list[str]:
        means = [float(np.mean(v)) for v in zip(*runs)]
        if not many:
            return [f"{m:.4f}" for m in means]
        worst = int(np.argmax(means))
        node = c.compiled.intersections[worst].node
        return [f"{np.mean(means):.4f}", f"{means[worst]:.4f} (node {node})"]

    if not many:
        fields = [f"{name} (neutral)" if k in c.neutral else name
                  for k, name in enumerate(fields)]
    whole = not c.neutral           # a neutral field's drift would dominate whole words
    axis = axis_of(c.params)
    rows = [(axis, "TV to filter", "95% CI", "TV to Bayes", "95% CI", *fields)]
    for rho in c.to_filter:
        f, b = ((_ci(c.to_filter[rho]), _ci(c.to_bayes[rho])) if whole else
                (("–", ""), ("–", "")))
        rows.append((f"{rho:g}", f[0], f[1], b[0], b[1], *per_field(c.field_to_filter[rho])))
    rows.append(("floor", _ci(c.floor)[0] if whole else "–", "", "", "",
                 *per_field(c.field_floor)))
    p = c.params
    head = (f"{c.backend} ensemble of {p.cells} cells on maze {c.compiled.maze.name!r} against "
            f"the particle filter ({p.cells} particles) and the Bayes limit; {len(c.floor)} "
            f"seed{'s' * (len(c.floor) != 1)}, {p.loops} loops, p_fp {p.p_fp}, p_fn {p.p_fn}")
    floor, pf = _ci(c.floor), _ci(c.filter_to_bayes)
    interval = f"; 95% CI {floor[1]}" if floor[1] and whole else ""
    if p.transit:
        head += (f"; transit physics (meet {p.meet}, pairs {p.pairs}), read at mean loops "
                 f"1..{p.loops}")
    tail = (f"Mean TV distance over loops 1..{p.loops}. The floor row is two independent "
            f"filters against each other (sampling error{interval}); "
            f"filter to Bayes: {pf[0]}. Bayes limit: {c.bayes.method}.")
    if c.compiled.policy_bits > DENSE_BITS:
        tail += (f" The policy word has {c.compiled.policy_bits} bits, too many for whole-word "
                 f"distances (–); the fields are compared one by one.")
    if c.neutral:
        nodes = ", ".join(str(c.compiled.intersections[k].node) for k in c.neutral)
        drifts = "; ".join(
            f"{'filter' if rho is None else f'{axis} {rho:g}'} "
            f"{', '.join(f'{h:.3f}' for h in values)}" for rho, values in c.drift.items())
        tail += (f" The field of node {nodes} carries no information for these targets (every "
                 f"code is as good), so its codes drift at random in every finite ensemble and "
                 f"whole-word distances are not shown (–); its drift is measured by "
                 f"homozygosity (the chance two cells share a code; 1/P while uniform) at "
                 f"loop {p.loops}: {drifts}.")
    table = format_table(rows[0], rows[1:], format == "markdown")
    table += _two_sample_section(c, format == "markdown")
    if format == "markdown":
        return f"# {head}\n\n{table}\n\n{tail}"
    return f"{head}\n\n{table}\n\n{tail}"


def _drift(last: np.ndarray, neutral: tuple[int, ...]) -> list[float]:
    """Mean homozygosity at the last loop of each neutral field over the runs (last:
    (runs, I, V) shares)."""
    return [round(float(homozygosity(last)[:, k].mean()), 4) for k in neutral]


def _two_sample_section(c: Comparison, md: bool) -> str:
    if c.tests is None or c.calibration is None:
        return ("\n\nTwo-sample test: needs at least 3 seeds (runs per side) and a field that "
                "carries information.")
    nodes = [str(i.node) for k, i in enumerate(c.compiled.intersections)
             if k not in c.neutral]          # the fields the test looked at

    def row(name: str, t: TwoSample) -> tuple[str, ...]:
        loop, k, v = t.mean_where
        means = f"{t.verdict('means').replace('differ', 'DIFFER')} (p {t.mean_p:.3f})"
        spreads = f"{t.verdict('spreads').replace('differ', 'DIFFER')} (p {t.spread_p:.3f})"
        return (name, means, f"{t.mean_z:.1f} at loop {loop}, node {nodes[k]}, code {v}",
                spreads, _sd_ratio(t.spread_ratio), f"{t.energy:.4f} (p {t.energy_p:.3f})",
                f"{t.detectable:.4f}")
    rows = [row("filter vs filter", c.calibration)]
    rows += [row(f"{axis_of(c.params)} {rho:g}", t) for rho, t in c.tests.items()]
    table = format_table(("runs", "means", "largest z", "spreads", "SD ratio",
                          "trajectories (energy)", "detectable"), rows, md)
    R = c.calibration.runs
    caveat = ("" if c.calibration.conclusive else
              f" With {R} runs a side the test's exact p is never below "
              f"{smallest_p(R):.2f} (the p shown is its estimate from random "
              f"permutations), so it cannot reject at {LEVEL}: every verdict is "
              f"inconclusive; give --seeds {runs_needed()} or more.")
    return (f"\n\nTwo-sample test, {R} runs a side, every (loop, field, "
            f"code) share; max-statistic permutation nulls ({PERMUTATIONS} permutations, "
            f"family-wise level {LEVEL}); spreads by Brown–Forsythe; trajectories: the "
            f"energy distance between the runs' whole trajectories, with its permutation p; "
            f"detectable: the smallest mean share difference the test finds at this R and "
            f"M. The filter-vs-filter row is the calibration and should agree; where two "
            f"ensembles are the same process, 'agree' on both means and spreads fails by "
            f"chance in at most {COMBINED_FALSE_ALARM:.0%} of comparisons (two tests at "
            f"level {LEVEL}).{caveat}\n\n{table}")


def _sd_ratio(ratio: float) -> str:
    """The SD ratio as text, or why it has no value (the filter's runs do not vary)."""
    if math.isfinite(ratio):
        return f"{ratio:.2f}"
    return "undefined (filter's runs do not vary there)"


def _ci(values: list[float]) -> tuple[str, str]:
    """(mean, "low..high") as text, dashes where the distance does not exist."""
    if any(np.isnan(values)):
        return "–", ""
    mean, low, high = mean_ci(values)
    return f"{mean:.4f}", f"{low:.4f}..{high:.4f}"


def save_comparison_plot(c: Comparison, path: Path) -> Path:
    """The per-field view (:func:`plot_field_comparison`); without the seeds' shares, the
    ρ panels beside the filter (Fig. diff_rho) for the first seed."""
    if not c.runs:
        return plot_rho_comparison(c.compiled, c.first, c.filter, c.bayes, path, _symbol(c))
    return plot_field_comparison(c, path)


def _symbol(c: Comparison) -> str:
    """The comparison's values as a figure names them: ρ, or p_meet under transit."""
    return "p_meet" if c.params.transit else "ρ"


#: The per-field figure shows at most this many informative fields, and codes per field.
SHOWN_FIELDS, SHOWN_CODES = 4, 6


def plot_field_comparison(c: Comparison, path: Path) -> Path:
    """One row per informative field (at most :data:`SHOWN_FIELDS`), one column per ρ: each
    code's share over loops, the ensemble's mean over seeds (solid) with ± one run-to-run SD
    (band), the filter's mean (dashed) with its ± SD (thin dotted), and the two-sample
    verdict of that ρ in the title. A maze with neutral fields gets a last row: their
    homozygosity over loops, the ensemble's beside the filter's (the drift)."""
    informative = [k for k in range(c.compiled.I) if k not in c.neutral][:SHOWN_FIELDS]
    rhos = [r for r in c.runs if r is not None]
    rows = len(informative) + bool(c.neutral)
    fig, axes = subplots(max(rows, 1), len(rhos), figsize=(3.6 * len(rhos), 2.7 * max(rows, 1)),
                         squeeze=False, sharex=True)
    pf = c.runs[None]
    for row, k in zip(axes, informative):
        peak = pf[:, :, k].mean(axis=0).max(axis=0)
        codes = [v for v in np.argsort(-peak, kind="stable")[:SHOWN_CODES] if peak[v] > 0.02]
        node = c.compiled.intersections[k].node
        for ax, rho in zip(row, rhos):
            _field_panel(ax, c.runs[rho][:, :, k], pf[:, :, k], codes)
            ax.set_title(f"{_symbol(c)} = {rho:g}, node {node}: {_verdict(c, rho)}",
                         fontsize="small")
        row[0].set_ylabel(f"share, field {k + 1} (node {node})")
        row[-1].legend(fontsize="x-small", title="code", loc="upper left",
                       bbox_to_anchor=(1.0, 1.0))
    if c.neutral:
        for ax, rho in zip(axes[-1], rhos):
            loops = np.arange(pf.shape[1])
            for k in c.neutral:
                node = c.compiled.intersections[k].node
                line, = ax.plot(loops, homozygosity(c.runs[rho][:, :, k]).mean(axis=0),
                                label=f"node {node}")
                ax.plot(loops, homozygosity(pf[:, :, k]).mean(axis=0), linestyle="--",
                        color=line.get_color())
            ax.set_title(f"ρ = {rho:g}: neutral fields' drift", fontsize="small")
            ax.set_ylim(0, 1.02)
        axes[-1][0].set_ylabel("homozygosity (dashed: filter)")
        axes[-1][-1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    for ax in axes[-1]:
        ax.set_xlabel("loop")
        loop_ticks(ax)
    # What the line styles are, once for the figure (each row's legend names the codes).
    fig.legend(handles=[Line2D([], [], color="black", label="ensemble: mean over seeds, "
                               "band ± one run-to-run SD"),
                        Line2D([], [], color="black", linestyle="--",
                               label="particle filter: mean"),
                        Line2D([], [], color="black", linestyle=":", linewidth=0.6,
                               label="particle filter: ± one SD")],
               loc="outside lower center", ncols=3, fontsize="small")
    return save_figure(fig, path)


def _field_panel(ax: Any, ens: np.ndarray, pf: np.ndarray, codes: list[int]) -> None:
    """One field's code shares: ``ens`` and ``pf`` are (seeds, loops + 1, V)."""
    loops = np.arange(ens.shape[1])
    for v in codes:
        mean, sd = ens[:, :, v].mean(axis=0), ens[:, :, v].std(axis=0)
        line, = ax.plot(loops, mean, label=str(v))
        ax.fill_between(loops, mean - sd, mean + sd, color=line.get_color(), alpha=0.2,
                        linewidth=0)
        f_mean, f_sd = pf[:, :, v].mean(axis=0), pf[:, :, v].std(axis=0)
        ax.plot(loops, f_mean, linestyle="--", color=line.get_color(), linewidth=1)
        for edge in (f_mean - f_sd, f_mean + f_sd):
            ax.plot(loops, edge, linestyle=":", color=line.get_color(), linewidth=0.6)
    ax.set_ylim(-0.02, 1.02)


def _verdict(c: Comparison, rho: float) -> str:
    if c.tests is None:
        return "too few seeds to test"
    t = c.tests[rho]
    if not t.conclusive:
        return f"inconclusive at {t.runs} runs a side"
    return f"means {t.verdict('means')}, spreads {t.verdict('spreads')}"
