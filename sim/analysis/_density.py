"""Where the cells walk: edge usage, density plots and their animation over loops.

- :func:`edge_usage`: cells whose walk takes each edge (u, v), from a loop's tally of
  policy words (every occupied word walked once, node by node, so any maze size);
- :func:`plot_density`: the maze at chosen loops, each edge's width and colour by
  the cells walking it, a colour bar in cells, targets as stars, node labels where
  they fit, and for large vascular trees the layered layout of
  :func:`~cellsynth.compiler.maze_layout` (heart on the left, veins mirrored);
- :func:`animate_density`: the same drawing for every loop as an animation, a GIF
  through Pillow (matplotlib's own dependency) or an MP4 where ffmpeg is present,
  as the paper's supplementary video shows.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import animation, colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize

from cellsynth.compiler import CompiledMaze, NodeId, maze_layout
from cellsynth.sim.engine import History, ScenarioError, StateLayout, Tally
from cellsynth.sim.engine._internal import maze_arrays, walk_edges

from ._figures import save_figure, subplots

__all__ = ["edge_usage", "plot_density", "animate_density", "can_write_mp4", "LABELLED_NODES",
           "ANIMATIONS"]

#: Node labels are drawn for mazes of at most this many nodes.
LABELLED_NODES = 60
#: Animation formats by file suffix.
ANIMATIONS = (".gif", ".mp4")


def can_write_mp4() -> bool:
    """Whether matplotlib finds ffmpeg, which MP4 animations need."""
    return bool(animation.writers.is_available("ffmpeg"))


def edge_usage(compiled: CompiledMaze, policies: Tally) -> dict[tuple[NodeId, NodeId], float]:
    """Cells whose walk takes each edge (u, v), from a tally of policy words.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, simulate
    >>> cm = compile_maze(load_maze("two-path"))
    >>> h = simulate(cm, Params(cells=10, loops=1))
    >>> sum(edge_usage(cm, h.policies[0]).values()) == 2 * 10   # two edges a walk
    True
    """
    arrays = maze_arrays(compiled)
    codes = StateLayout(compiled).policy_fields(policies.keys)
    N = len(arrays.nodes)
    flow = np.zeros(N * N)
    for rows, u, v in walk_edges(arrays, codes):
        flow += np.bincount(u * N + v, weights=policies.counts[rows], minlength=N * N)
    nodes = arrays.nodes
    return {(nodes[e // N], nodes[e % N]): float(flow[e]) for e in np.flatnonzero(flow)}


def _draw(ax, cm: CompiledMaze, pos: dict, usage: dict, peak: float, targets, title: str):
    cmap = colormaps["viridis"]
    small = len(cm.maze.nodes) <= LABELLED_NODES
    segments, shares = [], []
    for u, succ in zip(cm.maze.nodes, cm.maze.branches):
        for v in dict.fromkeys(succ):
            segments.append((pos[u], pos[v]))
            shares.append(usage.get((u, v), 0.0) / peak)
    shares_a = np.array(shares)
    if small:          # arrows read at this size; a large tree needs plain segments
        for ((x0, y0), (x1, y1)), share in zip(segments, shares):
            ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                        arrowprops=dict(arrowstyle="-|>", lw=0.5 + 6 * share,
                                        color=cmap(share), alpha=0.35 + 0.65 * share,
                                        connectionstyle="arc3,rad=0.15"))
    else:
        ax.add_collection(LineCollection([_arc(a, b, pos) for a, b in segments],
                                         colors=cmap(shares_a), linewidths=0.3 + 4 * shares_a,
                                         alpha=0.9))
    xs, ys = zip(*pos.values())
    ax.scatter(xs, ys, s=12 if small else 0.5, color="black", alpha=1.0 if small else 0.4,
               zorder=3)
    if small:
        for node, (x, y) in pos.items():
            ax.annotate(str(node), (x, y), xytext=(3, 3), textcoords="offset points",
                        fontsize=6, color="dimgrey")
    for node in targets:
        ax.scatter(*pos[node], marker="*", s=220 if small else 90, color="gold",
                   edgecolor="black", zorder=4)
    ax.set_title(title)
    ax.set_axis_off()
    ax.autoscale_view()


def _arc(a: tuple[float, float], b: tuple[float, float], pos: dict) -> np.ndarray:
    """An edge as a polyline: straight forward, and a return edge (right to left, veins back
    to the heart) as an arc under the drawing, so that it does not hide the arteries."""
    x0, x1 = a[0], b[0]
    if x1 >= x0:
        return np.array([a, b])
    low = min(y for _, y in pos.values())
    bottom = low - 0.06 * (max(y for _, y in pos.values()) - low) - 0.5
    # A quadratic Bézier curve reaches halfway to its control point.
    control = np.array([(x0 + x1) / 2, 2 * bottom - (a[1] + b[1]) / 2])
    t = np.linspace(0.0, 1.0, 24)[:, None]
    return (1 - t) ** 2 * np.array(a) + 2 * t * (1 - t) * control + t ** 2 * np.array(b)


def _usages(history: History, loops: Sequence[int]) -> list[dict]:
    for t in loops:
        if not 0 <= t < len(history.alive):
            raise ScenarioError(f"Loop {t!r} is not in the run (0..{history.loops})")
        if not history.policies[t].exact:
            raise ScenarioError(f"Loop {t} kept only the most common policy words; the "
                                f"density needs them all (run fewer cells)")
    return [edge_usage(history.compiled, history.policies[t]) for t in loops]


def plot_density(history: History, loops: Sequence[int], path: Path,
                 targets: Sequence | None = None) -> Path:
    """The maze at each of ``loops``: edge width and colour by the cells walking it."""
    cm = history.compiled
    pos = maze_layout(cm.maze)
    usages = _usages(history, loops)
    peak = max((max(u.values(), default=0.0) for u in usages), default=0.0) or 1.0
    wide = len(cm.maze.nodes) > LABELLED_NODES
    fig, axes = subplots(1, len(loops), figsize=((6.0 if wide else 3.2) * len(loops) + 1,
                                                 5.0 if wide else 3.4), squeeze=False)
    for ax, t, usage in zip(axes[0], loops, usages):
        here = history.params.targets_at(max(t, 1), cm.maze.targets) if targets is None \
            else targets
        _draw(ax, cm, pos, usage, peak, here, f"loop {t}: {int(history.alive[t])} cells")
    mappable = ScalarMappable(Normalize(0, peak), colormaps["viridis"])
    fig.colorbar(mappable, ax=list(axes[0]), label="cells walking the edge", shrink=0.8)
    fig.suptitle(f"{cm.maze.name}: where the cells walk")
    return save_figure(fig, path)


def animate_density(history: History, path: Path, *, fps: int = 3) -> Path:
    """Every loop's density as one animation (``.gif`` through Pillow, ``.mp4`` through
    ffmpeg where it is installed)."""
    path = Path(path)
    if path.suffix not in ANIMATIONS:
        raise ScenarioError(f"An animation is written as {' or '.join(ANIMATIONS)}, not "
                            f"{path.name!r}")
    if path.suffix == ".mp4" and not can_write_mp4():
        raise ScenarioError("Writing MP4 needs ffmpeg, which is not installed; write a .gif")
    cm = history.compiled
    pos = maze_layout(cm.maze)
    loops = list(range(len(history.alive)))
    usages = _usages(history, loops)
    peak = max((max(u.values(), default=0.0) for u in usages), default=0.0) or 1.0
    wide = len(cm.maze.nodes) > LABELLED_NODES
    fig, ax = subplots(figsize=(8.0, 5.5) if wide else (5.0, 4.0))
    fig.colorbar(ScalarMappable(Normalize(0, peak), colormaps["viridis"]), ax=ax,
                 label="cells walking the edge", shrink=0.8)

    def frame(t: int):
        ax.clear()
        here = history.params.targets_at(max(t, 1), cm.maze.targets)
        _draw(ax, cm, pos, usages[t], peak, here,
              f"{cm.maze.name}, loop {t}: {int(history.alive[t])} cells")
        return []
    movie = animation.FuncAnimation(fig, frame, frames=loops, blit=False)
    writer = (animation.PillowWriter(fps=fps) if path.suffix == ".gif"
              else animation.FFMpegWriter(fps=fps))
    path.parent.mkdir(parents=True, exist_ok=True)
    movie.save(str(path), writer=writer, dpi=80)
    return path
