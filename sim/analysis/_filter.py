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

Both run at any size. The filter holds particles, not tables: field codes
(M, I), walked node by node past the engine's table bound, and records what a
:class:`~cellsynth.sim.engine.History` records (field shares, the occupied
policy words). The Bayes limit is exact where the policy space can be
enumerated (at most :data:`EXACT_POLICIES` valid policies); beyond it
:func:`bayes_limit` returns a large-particle filter (:data:`APPROXIMATE_PARTICLES`
particles) and says so in :attr:`PolicyTrace.method`: a share's sampling error is
then at most 1/(2√N), about 0.0016.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cellsynth.compiler import DEFAULT_RULE, CompiledMaze
from cellsynth.sim.engine import (
    Params,
    ScenarioError,
    StateLayout,
    States,
    Tally,
    check_resources,
    walks_for,
)
from cellsynth.sim.engine._internal import (
    DENSE_BITS,
    HistoryBuilder,
    WalkTables,
    check_targets,
    initial_states,
    maze_arrays,
    passes_targets,
    tables_for,
)

from ._metrics import target_policies

__all__ = ["PolicyTrace", "particle_filter", "bayes_limit", "EXACT_POLICIES",
           "APPROXIMATE_PARTICLES"]

#: The Bayes limit is computed exactly up to this many valid policies (Π P_i).
EXACT_POLICIES = 1 << 16
#: Particles of the filter that stands in for the Bayes limit beyond that.
APPROXIMATE_PARTICLES = 100_000


@dataclass(frozen=True)
class PolicyTrace:
    """Per loop t (0 = start): the alive fraction, each field's code shares
    ``fields`` (loops + 1, I, 2^max w), the occupied policy words (``policies``, counts
    of particles; empty for the exact limit), the share on target and, where the
    policy word has at most :data:`~cellsynth.sim.engine.DENSE_BITS` bits, the
    ``dense`` distribution over policy words. ``method`` says how it was computed."""

    alive: np.ndarray
    fields: np.ndarray
    policies: tuple[Tally, ...]
    dense: np.ndarray | None
    method: str
    #: Per loop, the share of alive particles whose policy's walk passes a target.
    on_target: np.ndarray

    @property
    def distribution(self) -> np.ndarray:
        """Shares of policy words, shape (loops + 1, 2^policy_bits)."""
        if self.dense is None:
            raise ScenarioError("This trace has no dense policy distribution (the policy "
                                "word is too long); use its field shares")
        return self.dense


def particle_filter(compiled: CompiledMaze, params: Params, *,
                    tables: WalkTables | None = None, walks: str = "auto") -> PolicyTrace:
    """Run the particle filter with ``params.cells`` particles, seeded by ``params.seed``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> trace = particle_filter(compile_maze(load_maze("two-path")), Params(cells=500, loops=8,
    ...                                                                     p_fp=0.2, p_fn=0.2))
    >>> round(float(trace.distribution[-1, 0]), 2)   # the target policy 0 has taken over
    1.0
    """
    check_targets(compiled, params)
    compiled = _filters_cell(compiled)
    how = walks_for(compiled, params.credit, walks, tables)
    # A particle costs as a cell of the general path (its own per-cell rows).
    check_resources(compiled, params, "model", how.slots, "nodes")
    streams = np.random.SeedSequence([params.seed, 6]).spawn(params.loops + 1)
    fields = initial_states(compiled, params, streams[0]).fields
    M, I = params.cells, compiled.I
    alive = np.ones(M, dtype=bool)
    record = HistoryBuilder(compiled)
    none = np.zeros((M, I), dtype=bool)
    record.add(States(fields, none), alive)
    arrays = maze_arrays(compiled)
    on = [_on_target(arrays, fields, alive, params.targets_at(1, compiled.maze.targets))]
    rows = np.arange(M)
    for t in range(1, params.loops + 1):
        rng = np.random.default_rng(streams[t])
        targets = params.targets_at(t, compiled.maze.targets)

        def direction(region: np.ndarray | int) -> np.ndarray:
            return np.where(region > 0, fields[rows, np.maximum(region, 1) - 1], 0)
        walked = how.facts(direction, M, targets, params.p_fp, params.p_fn)
        alive &= rng.random(M) < walked.survive * (1.0 - params.p_lost)
        hits = (rng.random(walked.detect.shape) < walked.detect) & alive[:, None]
        success = none.copy()
        for slot in range(walked.detect.shape[1]):
            success |= walked.credit_mask(slot) & hits[:, slot, None]
        ids = np.flatnonzero(alive)
        before = fields.copy()
        for k in range(I):
            donors = np.flatnonzero(success[:, k])
            if len(donors) == 0 or len(ids) == 0:
                continue
            chosen = donors[rng.integers(0, len(donors), len(ids))]
            fields[ids, k] = before[chosen, k]
        record.add(States(fields, none), alive)
        on.append(_on_target(arrays, fields, alive, targets))
    return _trace(record, params, f"particle filter, {M} particles", np.array(on))


def _on_target(arrays, fields: np.ndarray, alive: np.ndarray, targets) -> float:
    ids = np.flatnonzero(alive)
    return float(passes_targets(arrays, fields[ids], targets).mean()) if len(ids) else 0.0


def _trace(record: HistoryBuilder, params: Params, method: str,
           on: np.ndarray) -> PolicyTrace:
    """The filter's record read through the views a History has."""
    run = record.build(params, "particle filter")
    return PolicyTrace(run.alive / params.cells, run.field_distribution(), run.policies,
                       run.policy_distribution() if run.dense else None, method, on)


def bayes_limit(compiled: CompiledMaze, params: Params, *,
                tables: WalkTables | None = None) -> PolicyTrace:
    """The particle filter's M → ∞ limit: exact (no randomness) up to
    :data:`EXACT_POLICIES` policies, else a filter of :data:`APPROXIMATE_PARTICLES`
    particles (see the module docstring).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> trace = bayes_limit(compile_maze(load_maze("two-path")), Params(loops=2, p_fp=0.2,
    ...                                                                 p_fn=0.2))
    >>> trace.distribution.round(3).tolist(), trace.method
    ([[0.5, 0.5], [0.8, 0.2], [0.941, 0.059]], 'exact')
    """
    check_targets(compiled, params)
    compiled = _filters_cell(compiled)
    if compiled.counts.total_policies > EXACT_POLICIES or compiled.policy_bits > DENSE_BITS:
        # (The filter's particles meet no one: a transit run's "every pair" is not theirs,
        # and would be refused at this many cells.)
        run = params.with_(cells=APPROXIMATE_PARTICLES, seed=params.seed + 7919,
                           **({"pairs": "matching"} if params.pairs == "all" else {}))
        trace = particle_filter(compiled, run)
        error = 0.5 / math.sqrt(APPROXIMATE_PARTICLES)
        return PolicyTrace(trace.alive, trace.fields, trace.policies, trace.dense,
                           f"approximated by a particle filter of {APPROXIMATE_PARTICLES} "
                           f"particles (a share's sampling error at most {error:.4f}), "
                           f"{compiled.counts.total_policies} policies being too many to "
                           f"enumerate", trace.on_target)
    tables = tables_for(compiled, params.credit, tables)
    layout = StateLayout(compiled)
    walk_of = tables.raw_index(layout)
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
    dense = np.array(rows)
    on = [float(dense[t][target_policies(compiled, params.targets_at(max(t, 1),
                                                                     compiled.maze.targets),
                                         tables)].sum()) for t in range(len(dense))]
    return PolicyTrace(np.array(alive), _field_shares(compiled, dense), (), dense, "exact",
                       np.array(on))


def _field_shares(compiled: CompiledMaze, dense: np.ndarray) -> np.ndarray:
    """(loops + 1, I, 2^max w) field shares of dense policy distributions."""
    widths = [i.bits for i in compiled.intersections]
    V = 1 << max(widths, default=0)
    out = np.zeros((len(dense), len(widths), V))
    tensor = dense.reshape((len(dense),) + tuple(1 << w for w in widths))
    for k, w in enumerate(widths):
        other = tuple(1 + j for j in range(len(widths)) if j != k)
        out[:, k, :1 << w] = tensor.sum(axis=other)
    return out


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


def _filters_cell(compiled: CompiledMaze) -> CompiledMaze:
    """The maze as the filter reads it: the paper's rule, one success bit a field, none of
    the cell's options (the filter's own rule, not the cell's)."""
    return (compiled.with_rule(DEFAULT_RULE).with_charge(False).with_timer(0)
            .with_rerandomize(False))
