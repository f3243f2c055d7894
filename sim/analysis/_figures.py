"""The paper's figures, drawn with matplotlib's object API (no pyplot, no display needed).

- :func:`plot_state_counts`: cells per state word over loops (Fig. 2bit, top);
- :func:`plot_density`: the maze with each edge's width and colour set by the
  number of cells whose walk uses it, targets as stars, at chosen loops
  (Fig. 2bit bottom, Figs. 7bit, multiple, moving);
- :func:`plot_rho_comparison`: policy shares over loops for several ρ beside the
  particle filter and the Bayes limit (Fig. diff_rho).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from cellsynth.compiler import CompiledMaze, maze_layout
from cellsynth.sim.engine import History, StateLayout, WalkTables, walk_tables

from ._filter import PolicyTrace

__all__ = ["plot_state_counts", "plot_density", "plot_rho_comparison", "edge_usage",
           "subplots", "save_figure"]


def subplots(*grid: int, figsize: tuple[float, float], **kwargs: Any) -> tuple[Figure, Any]:
    """A new figure and its axes, without pyplot: no global figure state, and the user's
    matplotlib backend is left as it is (saving needs none)."""
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(*grid, **kwargs)


def plot_state_counts(history: History, path: Path, *, min_share: float = 0.02,
                      most: int = 10) -> Path:
    """Cells per state word over loops: the ``most`` states with the highest peak that reach
    ``min_share`` of the cells; the others are pooled."""
    counts = history.counts
    peak = counts.max(axis=0)
    shown = [s for s in np.argsort(-peak, kind="stable")[:most]
             if peak[s] >= min_share * history.params.cells]
    fig, ax = subplots(figsize=(8, 4))
    loops = np.arange(len(counts))
    for s in shown:
        ax.plot(loops, counts[:, s], marker=".", label=history.compiled.format_state(int(s)))
    rest = counts.sum(axis=1) - counts[:, shown].sum(axis=1)
    if rest.any():
        ax.plot(loops, rest, color="grey", linestyle=":", label="other states")
    if history.lost.any():
        ax.plot(loops, history.lost, color="black", linestyle="--", label="lost")
    ax.set_xlabel("loop")
    ax.set_ylabel("cells")
    ax.set_title(f"{history.compiled.maze.name}: cells per state (policy, success bits)")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return save_figure(fig, path)


def edge_usage(compiled: CompiledMaze, policy_counts: np.ndarray,
               tables: WalkTables | None = None) -> dict[tuple, float]:
    """Cells whose walk takes each edge (u, v), from counts per policy word."""
    tables = walk_tables(compiled) if tables is None else tables
    walk_of = tables.raw_index(StateLayout(compiled))
    per_walk = np.bincount(walk_of, weights=policy_counts, minlength=tables.walks)
    usage: dict[tuple, float] = {}
    for j in np.flatnonzero(per_walk):
        for u, v, _ in tables.edges[j]:
            usage[(u, v)] = usage.get((u, v), 0.0) + per_walk[j]
    return usage


def plot_density(history: History, loops: Sequence[int], path: Path,
                 targets: Sequence | None = None) -> Path:
    """The maze at each of ``loops``: edge width and colour by the cells walking it."""
    cm = history.compiled
    pos = maze_layout(cm.maze)
    tables = walk_tables(cm)
    policies = history.policy_counts()
    fig, axes = subplots(1, len(loops), figsize=(3.2 * len(loops), 3.4), squeeze=False)
    cmap = colormaps["viridis"]
    for ax, t in zip(axes[0], loops):
        usage = edge_usage(cm, policies[t], tables)
        peak = max(usage.values(), default=1.0) or 1.0
        for u, succ in zip(cm.maze.nodes, cm.maze.branches):
            for v in set(succ):
                share = usage.get((u, v), 0.0) / peak
                (x0, y0), (x1, y1) = pos[u], pos[v]
                ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                            arrowprops=dict(arrowstyle="-|>", lw=0.5 + 6 * share,
                                            color=cmap(share), alpha=0.35 + 0.65 * share,
                                            connectionstyle="arc3,rad=0.15"))
        xs, ys = zip(*pos.values())
        ax.scatter(xs, ys, s=12, color="black", zorder=3)
        here = history.params.targets_at(max(t, 1), cm.maze.targets) if targets is None else targets
        for node in here:
            ax.scatter(*pos[node], marker="*", s=220, color="gold", edgecolor="black", zorder=4)
        ax.set_title(f"loop {t}: {int(policies[t].sum())} cells")
        ax.set_axis_off()
    fig.suptitle(f"{cm.maze.name}: where the cells walk")
    return save_figure(fig, path)


def plot_rho_comparison(compiled: CompiledMaze, ensembles: Mapping[float, History],
                        pf: PolicyTrace, bayes: PolicyTrace, path: Path) -> Path:
    """One panel per ρ, then the particle filter: share of each policy over loops."""
    panels = [(f"ρ = {rho:g}", h.policy_distribution()) for rho, h in ensembles.items()]
    panels.append(("particle filter", pf.distribution))
    fig, axes = subplots(1, len(panels), figsize=(3.4 * len(panels), 3.2), sharey=True)
    # The policies that matter in the limit (at most eight, so that the legend stays legible).
    peak = bayes.distribution.max(axis=0)
    words = [w for w in np.argsort(-peak, kind="stable")[:8] if peak[w] > 0.02]
    for ax, (title, dist) in zip(np.atleast_1d(axes), panels):
        loops = np.arange(len(dist))
        for p in words:
            line, = ax.plot(loops, dist[:, p], label=compiled.format_policy(int(p)))
            ax.plot(loops, bayes.distribution[:, p], color=line.get_color(), linestyle=":",
                    linewidth=1)
        ax.set_title(title)
        ax.set_xlabel("loop")
    np.atleast_1d(axes)[0].set_ylabel("share of alive cells (dotted: Bayes limit)")
    np.atleast_1d(axes)[-1].legend(fontsize="small", title="policy", loc="upper left",
                                   bbox_to_anchor=(1.0, 1.0))
    return save_figure(fig, path)


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (its folder created), with no software stamp, so that the
    same figure gives the same file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    return path
