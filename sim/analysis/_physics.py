"""``cellsynth physics``: what moving a step at a time, and meeting in vessels, does to the
ensemble (docs/transit.md; docs/studies.md, "Physics").

On circulatory, the bundled vascular tree and two of the paper's authors' networks, each
physics of :data:`VARIANTS` runs ``seeds`` ensembles beside the particle filter
(:func:`~._compare.compare`, one value: ρ = 1 under the loop model, p_meet = 1 under
transit, a transit ensemble read at mean loops). Per maze and physics: the loop at which
the mean share of alive cells on the target's route first reaches
:data:`CONVERGED` (the filter's beside it), the share at the last loop, and the two-sample
verdicts on means and spreads against the filter. The paper's claim, "the ensemble
behaves like the filter", is a claim about the loop model; the rows under transit say
how far it carries.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import (
    AUTHORS_CELL,
    SCHEMA_VERSION,
    CompiledMaze,
    NodeId,
    authors_network,
    check_format,
    compile_maze,
    format_table,
    load_maze,
)
from cellsynth.sim.engine import (
    AUTHORS_DEFAULTS,
    AUTHORS_PARAMS,
    MAX_SECONDS,
    Params,
    ScenarioError,
    estimate,
)

from ._compare import at_loops, axis_of, compare
from ._figures import loop_ticks, save_figure, subplots
from ._routes import hardest_target

__all__ = ["PhysicsRow", "PHYSICS_MAZES", "VARIANTS", "CONVERGED", "physics_study",
           "physics_report", "plot_physics"]

#: The share on the target's route a run counts as converged at.
CONVERGED = 0.9


def _authors(n: int, seed: int) -> tuple[CompiledMaze, NodeId]:
    cm = compile_maze(authors_network(n, seed))
    return cm, hardest_target(cm)


#: The study's mazes: a name, how to build the compiled maze and its target.
PHYSICS_MAZES: dict[str, Callable[[], tuple[CompiledMaze, NodeId]]] = {
    "circulatory": lambda: (compile_maze(load_maze("circulatory")), 13),
    "vascular": lambda: (compile_maze(load_maze("vascular")), "C2101"),
    "authors n10 #2": lambda: _authors(10, 2),
    "authors n12 #4": lambda: _authors(12, 4),
}

#: The physics compared: their parameters over the study's, and the cell's options
#: (:func:`~cellsynth.compiler.compile_maze`'s). The last two rows are the authors'
#: dynamics in full (``--authors``: their cell, their transit), with the paper's sensing
#: and with theirs (no false detections).
_AUTHORS = {**AUTHORS_DEFAULTS, **AUTHORS_PARAMS}
VARIANTS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "loop (the paper)": ({}, {}),
    "transit, meeting at start": ({"physics": "transit", "meet": "start"}, {}),
    "transit, meeting everywhere": ({"physics": "transit"}, {}),
    "the authors' dynamics, the paper's sensing": (
        {**_AUTHORS, "p_fp": 0.1, "p_fn": 0.1}, AUTHORS_CELL),
    "the authors' dynamics (--authors)": (_AUTHORS, AUTHORS_CELL),
}


@dataclass(frozen=True)
class PhysicsRow:
    """One maze under one physics."""

    maze: str
    target: str
    physics: str
    converged: int | None          # first loop the mean on-route share reaches CONVERGED
    filter_converged: int | None
    last: float                    # mean on-route share at the last loop
    filter_last: float
    means: str                     # the two-sample verdicts against the filter
    spreads: str


def _first(shares: np.ndarray) -> int | None:
    reached = np.flatnonzero(shares >= CONVERGED)
    return int(reached[0]) if len(reached) else None


def _check_time(built: dict[str, tuple[CompiledMaze, NodeId]], base: Params,
                seeds: int) -> None:
    """Refuse, before any run, a study whose runs (an ensemble and two filters a seed, each
    maze and physics) would take past :data:`~cellsynth.sim.engine.MAX_SECONDS`."""
    seconds = 0.0
    for cm, target in built.values():
        for change, _ in VARIANTS.values():
            run = at_loops(cm, base.with_(**change, schedule=((1, (target,)),)))
            seconds += 3 * seeds * estimate(cm, run, "model",
                                            cm.detection_slots(run.credit)).seconds
    if seconds > MAX_SECONDS:
        raise ScenarioError(f"The physics study would take about {seconds / 3600:.0f} hours "
                            f"({seeds} seeds); the limit is {MAX_SECONDS / 3600:.0f}. Use "
                            f"fewer --seeds, cells or loops")


def physics_study(seeds: int = 5, params: Params | None = None,
                  mazes: tuple[str, ...] = tuple(PHYSICS_MAZES),
                  progress: Callable[[int], None] | None = None
                  ) -> tuple[list[PhysicsRow], dict[str, dict[str, Any]]]:
    """Run the study; returns the rows and, per maze, the mean on-route share per loop
    under each physics and the filter's, for the figure."""
    base = params or Params(cells=1000, loops=20)
    built = {name: PHYSICS_MAZES[name]() for name in mazes}
    _check_time(built, base, seeds)
    rows: list[PhysicsRow] = []
    curves: dict[str, dict[str, Any]] = {}
    for done, (name, (cm, target)) in enumerate(built.items(), start=1):
        curves[name] = {}
        for physics, (change, cell) in VARIANTS.items():
            run = base.with_(**change, schedule=((1, (target,)),))
            value = getattr(run, axis_of(run))
            c = compare(cm.with_cell(cell), run, "model", [value], seeds)
            ours, theirs = c.on_route[value].mean(axis=0), c.on_route[None].mean(axis=0)
            test = None if c.tests is None else c.tests[value]
            rows.append(PhysicsRow(name, str(target), physics, _first(ours), _first(theirs),
                                   float(ours[-1]), float(theirs[-1]),
                                   "–" if test is None else test.verdict("means"),
                                   "–" if test is None else test.verdict("spreads")))
            curves[name][physics] = ours
            # The filter depends on the sensing only: one curve for each sensing studied.
            same = (run.p_fp, run.p_fn) == (base.p_fp, base.p_fn)
            curves[name]["particle filter" + ("" if same else f", p_fp {run.p_fp:g}, p_fn "
                                              f"{run.p_fn:g}")] = theirs
        if progress is not None:
            progress(done)
    return rows, curves


def physics_report(rows: list[PhysicsRow], seeds: int, params: Params,
                   format: str = "text") -> str:
    """The study's table (``physics.md`` is its Markdown form), or JSON."""
    if check_format(format) == "json":
        return json.dumps({"schema_version": SCHEMA_VERSION, "seeds": seeds,
                           "params": params.as_dict(), "converged_at": CONVERGED,
                           "rows": [asdict(r) for r in rows]}, indent=2)
    md = format == "markdown"

    def loop(t: int | None) -> str:
        return "never" if t is None else str(t)

    table = format_table(
        ("maze", "target", "physics", f"loop to {CONVERGED:.0%} on route", "filter's",
         "on route at the end", "filter's", "means", "spreads"),
        [(r.maze, r.target, r.physics, loop(r.converged), loop(r.filter_converged),
          f"{r.last:.3f}", f"{r.filter_last:.3f}", r.means, r.spreads) for r in rows],
        md, "lllrrrrll")
    head = (f"The ensemble under each physics against the particle filter ({seeds} seeds, "
            f"{params.cells} cells, {params.loops} loops; transit read at mean loops)")
    note = ("Means and spreads: the two-sample test of the ensemble's runs against the "
            "filter's (compare's), on every loop's field shares. 'never': not within the "
            "loops run. The authors' dynamics: their cell and transit (--authors), with "
            "their perfect sensing and with the paper's p_fp = p_fn = 0.1.")
    return f"{'# ' * md}{head}\n\n{table}\n\n{note}\n"


def plot_physics(curves: dict[str, dict[str, Any]], path: Path) -> Path:
    """One panel per maze: the mean on-route share over loops under each physics (solid)
    and the particle filter's (black: dashed at the study's sensing, dotted at another)."""
    n = len(curves)
    cols = min(2, n)
    rows = (n + cols - 1) // cols
    fig, axes = subplots(rows, cols, figsize=(5.2 * cols, 3.4 * rows), squeeze=False,
                         sharey=True)
    for ax, (name, series) in zip(axes.ravel(), curves.items()):
        for label, shares in series.items():
            style = ({"color": "black", "linestyle": "--" if label == "particle filter"
                      else ":"} if label.startswith("particle filter") else {})
            ax.plot(np.arange(len(shares)), shares, label=label, **style)
        ax.set_title(name, fontsize="medium")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("loop (transit: mean loops completed)")
        loop_ticks(ax)
    for ax in axes.ravel()[n:]:
        ax.set_axis_off()
    axes[0, 0].set_ylabel("share on the target's route")
    axes[0, 0].legend(fontsize="x-small")
    return save_figure(fig, path)
