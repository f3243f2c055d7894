"""docs/ensemble.md's references: the particle filter and its M → ∞ limit.

Notation (the paper's Algorithm Comparison): a particle is a policy word p
with fields f_k(p). Each loop every alive particle executes exactly as a cell
does in docs/ensemble.md (walk, loss, one detection draw per credited segment,
each setting the success bits of its credit set, under the run's ``credit``
rule) with fresh success bits s_k; then, for every field k independently, every alive particle
draws f_k from an alive particle chosen uniformly among those with s_k = 1
(none: f_k unchanged). For one intersection this is the bootstrap filter with
0/1 weights.

The Bayes limit is the same map on distributions. With a(p) the distribution
of alive particles after execution, S(p) the survival of p's walk and d_k(p)
the probability that it sets s_k (1 − Π (1 − P(detect)) over its segments
crediting k),

    a(p) ∝ π(p) S(p),    q_k(v) ∝ Σ_{p : f_k(p) = v} a(p) d_k(p),
    π'(p') = Σ_p a(p) Π_{k drawn} q_k(f_k(p')) Π_{k kept} [f_k(p) = f_k(p')],

where field k is kept only when no particle can succeed there (Σ a d_k = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.sim.engine import (
    Params,
    StateLayout,
    WalkTables,
    check_resources,
    check_targets,
    initial_states,
    tables_for,
)

__all__ = ["PolicyTrace", "particle_filter", "bayes_limit"]


@dataclass(frozen=True)
class PolicyTrace:
    """Per loop t (0 = start): the distribution of alive particles over policy words,
    shape (loops + 1, 2^policy_bits), and the alive fraction."""

    distribution: np.ndarray
    alive: np.ndarray


def _tables_for(compiled: CompiledMaze, params: Params, tables: WalkTables | None):
    check_targets(compiled, params)
    tables = tables_for(compiled, params.credit, tables)
    layout = StateLayout(compiled)
    return tables, layout, tables.raw_index(layout)


def particle_filter(compiled: CompiledMaze, params: Params, *,
                    tables: WalkTables | None = None) -> PolicyTrace:
    """Run the particle filter with ``params.cells`` particles, seeded by ``params.seed``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> trace = particle_filter(compile_maze(load_maze("two-path")), Params(cells=500, loops=8,
    ...                                                                     p_fp=0.2, p_fn=0.2))
    >>> round(float(trace.distribution[-1, 0]), 2)   # the target policy 0 has taken over
    1.0
    """
    tables, layout, walk_of = _tables_for(compiled, params, tables)
    check_resources(compiled, params, "model", tables.slots)   # a particle costs as a cell
    streams = np.random.SeedSequence([params.seed, 6]).spawn(params.loops + 1)
    policy = (initial_states(compiled, params, np.random.default_rng(streams[0]))
              >> layout.I).astype(np.int64)
    alive = np.ones(params.cells, dtype=bool)
    size = 1 << compiled.policy_bits
    counts = np.zeros((params.loops + 1, size))
    counts[0] = np.bincount(policy, minlength=size)
    survive = tables.survive * (1.0 - params.p_lost)
    masks = [((1 << w) - 1) << (s - layout.I) for s, w in zip(layout.shifts, layout.widths)]
    for t in range(1, params.loops + 1):
        rng = np.random.default_rng(streams[t])
        targets = params.targets_at(t, compiled.maze.targets)
        detect = tables.detect_probability(targets, params.p_fp, params.p_fn)
        walk = walk_of[policy]
        alive &= rng.random(len(walk)) < survive[walk]
        hits = (rng.random((len(walk), tables.slots)) < detect[walk]) & alive[:, None]
        credited = np.bitwise_or.reduce(np.where(hits, tables.slot_credit[walk], 0), axis=1)
        success = (credited[:, None] >> (compiled.I - 1 - np.arange(compiled.I))) & 1 == 1
        ids = np.flatnonzero(alive)
        before = policy.copy()
        for k, mask in enumerate(masks):
            donors = np.flatnonzero(success[:, k])
            if len(donors) == 0 or len(ids) == 0:
                continue
            chosen = donors[rng.integers(0, len(donors), len(ids))]
            policy[ids] = (policy[ids] & ~mask) | (before[chosen] & mask)
        counts[t] = np.bincount(policy[alive], minlength=size)
    return _trace(counts, params.cells)


def _trace(counts: np.ndarray, total: float) -> PolicyTrace:
    alive = counts.sum(axis=1)
    dist = np.divide(counts, alive[:, None], out=np.zeros_like(counts), where=alive[:, None] > 0)
    return PolicyTrace(dist, alive / total)


def bayes_limit(compiled: CompiledMaze, params: Params, *,
                tables: WalkTables | None = None) -> PolicyTrace:
    """The particle filter's M → ∞ limit, computed exactly (no randomness).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> trace = bayes_limit(compile_maze(load_maze("two-path")), Params(loops=2, p_fp=0.2,
    ...                                                                 p_fn=0.2))
    >>> trace.distribution.round(3).tolist()
    [[0.5, 0.5], [0.8, 0.2], [0.941, 0.059]]
    """
    tables, layout, walk_of = _tables_for(compiled, params, tables)
    shape = tuple(1 << w for w in layout.widths)
    pi = np.zeros(shape)
    pi[tuple(slice(0, i.P) for i in compiled.intersections)] = 1.0
    pi /= pi.sum()
    survive = (tables.survive * (1.0 - params.p_lost))[walk_of].reshape(shape)
    rows, alive = [pi.ravel().copy()], [1.0]
    for t in range(1, params.loops + 1):
        targets = params.targets_at(t, compiled.maze.targets)
        detect = tables.success_probability(targets, params.p_fp, params.p_fn)[walk_of]
        a = pi * survive
        total = a.sum()
        alive.append(alive[-1] * total)
        if total == 0.0:
            pi = np.zeros(shape)
            rows.append(pi.ravel().copy())
            continue
        a /= total
        pi = _resample(a, detect, shape)
        rows.append(pi.ravel().copy())
    return PolicyTrace(np.array(rows), np.array(alive))


def _resample(a: np.ndarray, detect: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """One resampling step of the Bayes limit on the field tensor (see module docstring)."""
    drawn = []
    for k in range(len(shape)):
        weight = a * detect[:, k].reshape(shape)
        other = tuple(j for j in range(len(shape)) if j != k)
        q = weight.sum(axis=other)
        if q.sum() > 0:
            drawn.append((k, q / q.sum()))
    axes = tuple(k for k, _ in drawn)
    result = a.sum(axis=axes, keepdims=True) if axes else a.copy()
    for k, q in drawn:
        view = [1] * len(shape)
        view[k] = shape[k]
        result = result * q.reshape(view)
    return result
