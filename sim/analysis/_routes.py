"""``cellsynth routes``: do ensembles learn routes several decisions deep? (docs/mazes.md, Credit)

For vascular trees (a target in one capillary bed, ``depth`` decisions from the
heart) and random networks shaped like the paper's authors' (links forward and
back to start, the target the node fewest policies pass), every credit rule
runs ``seeds`` ensembles of the behavioural model and its exact Bayes limit.
Per maze and rule: the share of alive cells on the target's route at the last
loop (median and range over seeds), the share of seeds at or above 95 %, the
Bayes limit's share, and the share a uniform policy would have (chance).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import (
    CREDIT_RULES,
    SCHEMA_VERSION,
    CompiledMaze,
    NodeId,
    check_format,
    compile_maze,
    format_table,
    random_network,
    vascular_tree,
)
from cellsynth.sim.engine import Params, ScenarioError, check_runs, simulate

from ._figures import loop_ticks, save_figure, subplots
from ._filter import bayes_limit
from ._metrics import median_range, target_policies

__all__ = ["RouteRow", "ROUTE_MAZES", "route_study", "routes_report", "plot_routes",
           "hardest_target", "chance"]


@dataclass(frozen=True)
class RouteRow:
    """One maze under one credit rule."""

    maze: str
    target: str
    decisions: int
    credit: str
    share: tuple[float, float, float]     # median, min, max on route at the last loop
    converged: float                      # share of seeds with >= 95 % on route
    bayes: float
    chance: float


def _valid(compiled: CompiledMaze) -> np.ndarray:
    """Mask over policy words: every field names a branch (code below P_i)."""
    words = np.arange(1 << compiled.policy_bits)
    ok = np.ones(len(words), dtype=bool)
    for i in compiled.intersections:
        ok &= ((words >> i.lsb) & ((1 << i.bits) - 1)) < i.P
    return ok


def chance(compiled: CompiledMaze, target: NodeId) -> float:
    """The share of valid policies whose walk passes ``target``: where a uniformly random
    ensemble starts.

    >>> from cellsynth.compiler import compile_maze, vascular_tree
    >>> chance(compile_maze(vascular_tree(2, 3)), "C12")
    0.1111111111111111
    """
    valid = _valid(compiled)
    return float(target_policies(compiled, [target])[valid].mean())


def hardest_target(compiled: CompiledMaze) -> NodeId:
    """The node (not start) that the fewest valid policies pass, ties by node order."""
    shares = {n: chance(compiled, n) for n in compiled.maze.nodes if n != compiled.maze.start}
    found = [(s, i, n) for i, (n, s) in enumerate(shares.items()) if s > 0]
    if not found:
        raise ScenarioError(f"Maze {compiled.maze.name!r} has no node past an intersection: "
                            f"nothing a cell could learn to reach")
    return min(found)[2]


def _network(seed: int) -> tuple[CompiledMaze, NodeId]:
    cm = compile_maze(random_network(10, 2, seed=seed))
    return cm, hardest_target(cm)


#: The study's mazes: a name, how to build the compiled maze, its target.
ROUTE_MAZES: dict[str, Callable[[], tuple[CompiledMaze, NodeId]]] = {
    "vascular 2 levels (3-way)": lambda: (compile_maze(vascular_tree(2, 3)), "C12"),
    "vascular 3 levels (binary)": lambda: (compile_maze(vascular_tree(3)), "C010"),
    "vascular 3 levels (2, 3, 2)": lambda: (compile_maze(vascular_tree(3, (2, 3, 2))), "C121"),
    **{f"network n10-s2 #{s}": functools.partial(_network, s)
       for s in range(3)},
}


def _decisions(compiled: CompiledMaze, target: NodeId) -> int:
    """Decisions on the shortest route through the target (the fewest a cell must get right)."""
    walks = [w for w in compiled.loops if target in w.nodes]
    return min(len(w.choices) for w in walks)


def route_study(seeds: int = 10, params: Params | None = None,
                progress: Callable[[int], None] | None = None
                ) -> tuple[list[RouteRow], dict[str, dict[str, Any]]]:
    """Run the study; returns the rows and, per maze, the mean on-route share per loop
    under each rule (ensemble and Bayes limit) for the figure."""
    base = params or Params(cells=1000, loops=30)
    rows: list[RouteRow] = []
    curves: dict[str, dict[str, Any]] = {}
    for done, (name, build) in enumerate(ROUTE_MAZES.items(), start=1):
        cm, target = build()
        check_runs(cm, base, "model", seeds * len(CREDIT_RULES) * len(ROUTE_MAZES),
                   "The route study", "--seeds")
        mask = target_policies(cm, [target])
        curves[name] = {}
        for credit in CREDIT_RULES:
            run = base.with_(credit=credit, schedule=((1, (target,)),))
            shares = np.array([_on_route(simulate(cm, run.with_(seed=base.seed + s))
                                         .policy_distribution(), mask) for s in range(seeds)])
            limit = _on_route(bayes_limit(cm, run).distribution, mask)
            rows.append(RouteRow(name, str(target), _decisions(cm, target), credit,
                                 median_range(shares[:, -1].tolist()),
                                 float((shares[:, -1] >= 0.95).mean()), float(limit[-1]),
                                 chance(cm, target)))
            curves[name][credit] = {"ensemble": shares.mean(axis=0), "bayes": limit}
        if progress is not None:
            progress(done)
    return rows, curves


def _on_route(distribution: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return distribution[..., mask].sum(axis=-1)


def routes_report(rows: list[RouteRow], seeds: int, format: str = "text") -> str:
    """The study's table (``routes.md`` is its Markdown form), or JSON."""
    if check_format(format) == "json":
        return json.dumps({"schema_version": SCHEMA_VERSION, "seeds": seeds,
                           "rows": [asdict(r) for r in rows]}, indent=2)
    md = format == "markdown"
    table = format_table(
        ("maze", "target", "decisions", "credit", "on route at the end, median (range)",
         "seeds >= 95 %", "Bayes limit", "chance"),
        [(r.maze, r.target, str(r.decisions), r.credit,
          f"{r.share[0]:.3f} ({r.share[1]:.3f}–{r.share[2]:.3f})", f"{r.converged:.0%}",
          f"{r.bayes:.3f}", f"{r.chance:.3f}") for r in rows], md, "llrlrrrr")
    head = (f"Routes learned under each credit rule ({seeds} seeds, share of alive cells on "
            f"the target's route)")
    return f"{'# ' * md}{head}\n\n{table}\n"


def plot_routes(curves: dict[str, dict[str, Any]], path: Path) -> Path:
    """One panel per maze: the on-route share over loops under each rule (solid: ensemble
    mean over seeds, dotted: Bayes limit)."""
    n = len(curves)
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False,
                         sharey=True)
    for ax, (name, rules) in zip(axes.ravel(), curves.items()):
        for credit, colour in zip(rules, ("tab:blue", "tab:orange")):
            loops = np.arange(len(rules[credit]["ensemble"]))
            ax.plot(loops, rules[credit]["ensemble"], color=colour, label=credit)
            ax.plot(loops, rules[credit]["bayes"], color=colour, linestyle=":", linewidth=1)
        ax.set_title(name, fontsize="medium")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("loop")
        loop_ticks(ax)
    for ax in axes.ravel()[n:]:
        ax.set_axis_off()
    axes[0, 0].set_ylabel("share on the target's route")
    axes[0, 0].legend(title="credit", fontsize="small")
    return save_figure(fig, path)
