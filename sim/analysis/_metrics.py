"""Comparing ensembles: total-variation distance, convergence loops, confidence intervals.

- tv(P, Q) = ½ Σ_p |P(p) − Q(p)|, row by row (one row per loop);
- the convergence loop of a run is the first loop after which every alive
  cell holds a target policy (one whose walk passes a target);
- mean_ci gives the mean over seeds with a Student-t confidence interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId
from cellsynth.sim.engine import History, Params, ScenarioError, StateLayout, Tally
from cellsynth.sim.engine._internal import (
    MAX_TALLY,
    TABLE_POLICIES,
    WalkTables,
    maze_arrays,
    passes_targets,
    walk_tables,
)

__all__ = ["tv_distance", "field_marginals", "target_policies", "on_target",
           "on_target_share", "on_target_tallies", "convergence_loop", "convergence_of",
           "mean_ci", "median_range", "neutral_fields", "homozygosity"]

# Two-sided 95 % Student-t quantiles by degrees of freedom (1..30); 1.96 beyond.
_T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def tv_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Total-variation distance between distributions, along the last axis.

    >>> tv_distance(np.array([0.5, 0.5]), np.array([1.0, 0.0])).item()
    0.5
    """
    return 0.5 * np.abs(np.asarray(p) - np.asarray(q)).sum(axis=-1)


def field_marginals(compiled: CompiledMaze, distribution: np.ndarray) -> list[np.ndarray]:
    """Per field k, the distribution of its value: rows of shape (…, 2^w_k).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("circulatory"))
    >>> [m.shape for m in field_marginals(cm, np.full(32, 1 / 32))]
    [(8,), (4,)]
    """
    widths = [1 << i.bits for i in compiled.intersections]
    tensor = np.asarray(distribution).reshape(np.shape(distribution)[:-1] + tuple(widths))
    lead = tensor.ndim - len(widths)
    return [tensor.sum(axis=tuple(lead + j for j in range(len(widths)) if j != k))
            for k in range(len(widths))]


def target_policies(compiled: CompiledMaze, targets: Sequence[NodeId],
                    tables: WalkTables | None = None) -> np.ndarray:
    """Boolean mask over policy words: does the word's walk pass a target?

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> target_policies(compile_maze(load_maze("four-path")), ["T"]).tolist()
    [False, True, False, False]
    """
    tables = walk_tables(compiled) if tables is None else tables
    wanted = frozenset(targets)
    passes = np.array([any(nodes & wanted for nodes in walk) for walk in tables.region_nodes])
    return passes[tables.raw_index(StateLayout(compiled))]


def on_target(history: History, tables: WalkTables | None = None) -> np.ndarray:
    """Alive cells per loop whose policy's walk passes a target of that loop.

    Small mazes use the walk tables (built once, each target set's mask once,
    however many loops share it; loop 0 uses loop 1's targets); larger ones walk
    every occupied policy word node by node, which needs every loop's tally exact.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, simulate
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=12,
    ...                                                         p_fp=0.2, p_fn=0.2))
    >>> int(on_target(h)[-1])
    100
    """
    cm, p = history.compiled, history.params
    if not history.dense or cm.counts.total_policies > TABLE_POLICIES:
        return on_target_tallies(cm, p, history.policies)
    tables = walk_tables(cm) if tables is None else tables
    policies = history.policy_counts()
    masks: dict[tuple, np.ndarray] = {}
    counts = np.zeros(len(policies), dtype=np.int64)
    for t, row in enumerate(policies):
        targets = p.targets_at(max(t, 1), cm.maze.targets)
        if targets not in masks:
            masks[targets] = target_policies(cm, targets, tables)
        counts[t] = row[masks[targets]].sum()
    return counts


def on_target_share(history: History) -> np.ndarray:
    """:func:`on_target` as a share of the alive cells, per loop (0 where none is alive).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, simulate
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=12,
    ...                                                         p_fp=0.2, p_fn=0.2))
    >>> float(on_target_share(h)[-1])
    1.0
    """
    alive = np.asarray(history.alive)
    return np.divide(on_target(history), alive, out=np.zeros(len(alive)), where=alive > 0)


def on_target_tallies(compiled: CompiledMaze, params: Params, tallies: Sequence[Tally],
                      targets: Sequence[NodeId] | None = None) -> np.ndarray:
    """:func:`on_target` from policy tallies (each occupied word walked once per target
    set; ``targets`` fixes one set for every loop); refused when a tally is not exact."""
    if not all(t.exact for t in tallies):
        raise ScenarioError(f"The run kept only the {MAX_TALLY} most common policy words of "
                            f"some loop, so the share on target is unknown; run fewer cells")
    arrays = maze_arrays(compiled)
    layout = StateLayout(compiled)
    counts = np.zeros(len(tallies), dtype=np.int64)
    for t, tally in enumerate(tallies):
        if len(tally.counts):
            here = params.targets_at(max(t, 1), compiled.maze.targets) if targets is None \
                else targets
            passes = passes_targets(arrays, layout.policy_fields(tally.keys), here)
            counts[t] = tally.counts[passes].sum()
    return counts


def convergence_loop(policy_counts: np.ndarray, targets: np.ndarray) -> int | None:
    """First loop t ≥ 1 from which on every alive cell holds a target policy (None: never)."""
    off = policy_counts[:, ~targets].sum(axis=1)
    alive = policy_counts.sum(axis=1)
    good = (off == 0) & (alive > 0)
    for t in range(1, len(good)):
        if good[t:].all():
            return t
    return None


def neutral_fields(compiled: CompiledMaze, params: Params) -> tuple[int, ...]:
    """Fields (0-based) that carry no information for the run's targets: for every value of
    the other fields, each valid code of the field gives the same survival and the same
    chance of setting every success bit, in every loop's target set. Checked on the walk
    tables, so only where the maze has at most TABLE_POLICIES policies (else none).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> neutral_fields(compile_maze(load_maze("circulatory")), Params())   # node 2's fan
    (0,)
    """
    if compiled.counts.total_policies > TABLE_POLICIES:
        return ()
    tables = walk_tables(compiled, params.credit)
    shape = tuple(int(r) for r in tables.radix)
    survive = tables.survive.reshape(shape + (1,))
    success = np.concatenate(
        [tables.success_probability(t, params.p_fp, params.p_fn).reshape(shape + (-1,))
         for t in sorted({params.targets_at(t, compiled.maze.targets)
                          for t in range(1, params.loops + 1)})], axis=-1)
    # Only the success bits of fields that matter count: a field that merely decides
    # which neutral fields' bits can be set (a vascular tree's branch away from the target)
    # is neutral too. Dropping bits only adds neutral fields, so iterate to the fixed point.
    I, neutral = len(shape), None
    while True:
        kept = [j for j in range(I) if neutral is None or j not in neutral]
        bits = np.concatenate([success[..., [j + I * r for r in range(success.shape[-1] // I)
                                              for j in kept]], survive], axis=-1)
        found = tuple(k for k in range(I) if np.ptp(bits, axis=k).max(initial=0) == 0)
        if found == neutral:
            return found
        neutral = found


def homozygosity(shares: np.ndarray) -> np.ndarray:
    """Per loop and field, Σ_v share², the chance two cells hold the same code: 1/P while a
    neutral field is uniform, drifting to 1 as chance fixes one code (shares (…, I, V))."""
    return (np.asarray(shares) ** 2).sum(axis=-1)


def convergence_of(history: History, targets: Sequence[NodeId]) -> int | None:
    """:func:`convergence_loop` of a history against fixed ``targets``, at any size."""
    cm = history.compiled
    if history.dense and cm.counts.total_policies <= TABLE_POLICIES:
        return convergence_loop(history.policy_counts(), target_policies(cm, targets))
    on = on_target_tallies(cm, history.params, history.policies, targets)
    good = (on == history.alive) & (history.alive > 0)
    return next((t for t in range(1, len(good)) if good[t:].all()), None)


def mean_ci(values: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): a Student-t interval for the mean (95 % only).

    >>> mean_ci([1.0, 2.0, 3.0])
    (2.0, -0.484338, 4.484338)
    """
    if level != 0.95:
        raise ValueError("only 95 % intervals are tabulated")
    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, mean, mean
    t = _T95[len(x) - 2] if len(x) - 1 <= len(_T95) else 1.96
    half = t * float(x.std(ddof=1)) / math.sqrt(len(x))
    return round(mean, 6), round(mean - half, 6), round(mean + half, 6)


def median_range(values: Sequence[float]) -> tuple[float, float, float]:
    """(median, min, max)."""
    x = np.asarray(values, dtype=float)
    return float(np.median(x)), float(x.min()), float(x.max())
