"""The paper's figures, drawn with matplotlib's object API (no pyplot, no display needed).

- :func:`plot_state_counts`: cells per state word over loops (Fig. 2bit, top),
  from the history's tallies, so at any B;
- :func:`plot_rho_comparison`: policy shares over loops for several ρ beside the
  particle filter and the Bayes limit (Fig. diff_rho); where the policy word is
  too long for dense shares, the share of cells on a target route instead;
- the density plots and their animation are in :mod:`._density`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from cellsynth.compiler import CompiledMaze
from cellsynth.sim.engine import History
from cellsynth.sim.engine._internal import TABLE_POLICIES

from ._filter import PolicyTrace
from ._metrics import on_target_share, target_policies

__all__ = ["plot_state_counts", "plot_rho_comparison", "subplots", "save_figure", "loop_ticks"]


def subplots(*grid: int, figsize: tuple[float, float], **kwargs: Any) -> tuple[Figure, Any]:
    """A new figure and its axes, without pyplot: no global figure state, and the user's
    matplotlib backend is left as it is (saving needs none)."""
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(*grid, **kwargs)


def loop_ticks(ax: Any) -> None:
    """Whole loops on an axis's x ticks: a loop 2.5 does not exist."""
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_state_counts(history: History, path: Path, *, min_share: float = 0.02,
                      most: int = 10) -> Path:
    """Cells per state word over loops: the ``most`` states with the highest peak that reach
    ``min_share`` of the cells; the others are pooled. A label shows the policy bits, a
    bar, then the success bits; a state whose policy's walk passes a target of the last
    loop is starred and drawn thick (where the maze's walks are tabulated)."""
    series: dict[bytes, np.ndarray] = {}
    loops = np.arange(len(history.alive))
    for t, tally in enumerate(history.states):
        for key, n in zip(map(bytes, tally.keys), tally.counts.tolist()):
            series.setdefault(key, np.zeros(len(loops), dtype=np.int64))[t] = n
    keys = list(series)
    peak = np.array([series[k].max() for k in keys])
    shown = [keys[j] for j in np.argsort(-peak, kind="stable")[:most]
             if peak[j] >= min_share * history.params.cells]
    fig, ax = subplots(figsize=(8, 4))
    compiled = history.compiled
    bits, policy_bits = compiled.B, compiled.policy_bits
    on = _on_target_policies(history)
    for key in shown:
        word = format(int.from_bytes(key, "big"), f"0{bits}b")
        policy, success = word[:policy_bits], word[policy_bits:]
        label = (f"{policy}|{success}" if bits <= 24 else
                 f"{policy[:8]}…|{success[-6:]}")
        target = on is not None and bool(on[int(policy, 2)])
        ax.plot(loops, series[key], marker=".", linewidth=2.5 if target else 1.2,
                label=f"{label} ★" if target else label)
    rest = history.alive - sum((series[k] for k in shown), np.zeros(len(loops), np.int64))
    if rest.any():
        ax.plot(loops, rest, color="grey", linestyle=":", label="other states")
    if history.lost.any():
        ax.plot(loops, history.lost, color="black", linestyle="--", label="lost")
    ax.set_xlabel("loop")
    loop_ticks(ax)
    ax.set_ylabel("cells")
    ax.set_title(f"{compiled.maze.name}: cells per state (policy bits | success bits"
                 f"{'; ★ passes a target' if on is not None else ''})")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return save_figure(fig, path)


def _on_target_policies(history: History) -> np.ndarray | None:
    """Per policy word, whether its walk passes a target of the last loop; None where the
    policies are too many to tabulate."""
    compiled, params = history.compiled, history.params
    if compiled.counts.total_policies > TABLE_POLICIES:
        return None
    return target_policies(compiled, params.targets_at(params.loops, compiled.maze.targets))


def plot_rho_comparison(compiled: CompiledMaze, ensembles: Mapping[float, History],
                        pf: PolicyTrace, bayes: PolicyTrace, path: Path,
                        symbol: str = "ρ") -> Path:
    """One panel per ρ (or another value, named ``symbol``), then the particle filter:
    share of each policy over loops (the share on a target route where the policy word is
    too long for dense shares)."""
    if bayes.dense is None or not all(h.dense for h in ensembles.values()):
        return _plot_on_target(compiled, ensembles, pf, bayes, path, symbol)
    panels = [(f"{symbol} = {rho:g}", h.policy_distribution()) for rho, h in ensembles.items()]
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
        loop_ticks(ax)
    np.atleast_1d(axes)[0].set_ylabel("share of alive cells (dotted: Bayes limit)")
    np.atleast_1d(axes)[-1].legend(fontsize="small", title="policy", loc="upper left",
                                   bbox_to_anchor=(1.0, 1.0))
    return save_figure(fig, path)


def _plot_on_target(compiled: CompiledMaze, ensembles: Mapping[float, History],
                    pf: PolicyTrace, bayes: PolicyTrace, path: Path, symbol: str) -> Path:
    fig, ax = subplots(figsize=(7, 4))
    for rho, h in ensembles.items():
        ax.plot(np.arange(len(h.alive)), on_target_share(h), marker=".",
                label=f"ensemble, {symbol} = {rho:g}")
    for trace, name, style in ((pf, "particle filter", "--"), (bayes, "Bayes limit", ":")):
        ax.plot(np.arange(len(trace.on_target)), trace.on_target, color="black",
                linestyle=style, label=name)
    ax.set_xlabel("loop")
    loop_ticks(ax)
    ax.set_ylabel("share of alive cells on a target route")
    ax.set_ylim(0, 1.02)
    ax.set_title(f"{compiled.maze.name}: {compiled.policy_bits}-bit policies, shares on target")
    ax.legend(fontsize="small", loc="lower right")
    return save_figure(fig, path)


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (its folder created), with no software stamp, so that the
    same figure gives the same file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    return path
