"""The ``cellsynth simulate`` report: a per-loop table for people, JSON for machines
(``docs/formats.md``)."""

from __future__ import annotations

import json

from cellsynth.compiler import format_table
from cellsynth.sim.engine import History

from ._metrics import on_target

__all__ = ["simulate_report"]


def simulate_report(history: History, format: str = "text") -> str:
    """Per loop: alive, lost, the most common policy and the share on target policies.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, simulate
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=2))
    >>> print(simulate_report(h).splitlines()[0])  # doctest: +NORMALIZE_WHITESPACE
    Maze 'two-path', backend model: 100 cells, 2 loops, seed 0, rho 1.0, scheduler matching,
    credit scope
    """
    if format == "json":
        return json.dumps(history.as_json(), indent=2)
    cm, p = history.compiled, history.params
    policies = history.policy_counts()
    on_targets = on_target(history)
    rows = [("loop", "alive", "lost", "top policy", "share", "on target")]
    for t in range(len(policies)):
        alive = int(policies[t].sum())
        top = int(policies[t].argmax())
        share = policies[t][top] / alive if alive else 0.0
        on = on_targets[t] / alive if alive else 0.0
        rows.append((str(t), str(alive), str(p.cells - alive), cm.format_policy(top),
                     f"{share:.3f}", f"{on:.3f}"))
    head = (f"Maze {cm.maze.name!r}, backend {history.backend}: {p.cells} cells, {p.loops} "
            f"loops, seed {p.seed}, rho {p.rho}, scheduler {p.scheduler}, credit {p.credit}")
    table = format_table(rows[0], rows[1:], format == "markdown")
    return f"# {head}\n\n{table}" if format == "markdown" else f"{head}\n\n{table}"
