"""The ``count`` backend: the ensemble as counts of the 2^B states, for any M up to 10^12+.

The cell's behaviour is not re-implemented here. :func:`transition_tables`
evaluates the gate netlist exhaustively (with the gate backend, one lane per
combination): ``direction`` in every region, the state after a ``detect``
pulse with every ``credit`` mask, and the state after an encounter for every (own
state, partner state, listen). A loop then runs in distribution:

1. physics: per state, a multinomial over the states reachable by decay and
   flips (a Kronecker product of per-bit 2×2 matrices);
2. execution: per state, its walk from its ``direction`` codes; survivors
   Binomial(n_s, S); the survivors' detection patterns (one bit per detection
   slot of the walk) multinomial; each pattern moves them through the detect
   table, slot by slot with the slot's credit mask;
3. communication, ``matching``: per round, the left-out cell of an odd
   population is drawn first; the first members of the pairs are a
   multivariate hypergeometric draw of half the cells, and their partners,
   type by type, multivariate hypergeometric draws from the rest, so the
   pair-type counts come from a uniformly random matching in O(K²) draws for
   K occupied states, independent of M. Each pair type's meetings are
   Binomial(n_ij, ρ/R) and the pairs where the first member listens
   Binomial(·, ½). Large populations use :mod:`._sampling`.

``sequential`` runs ⌊ρn/2 + 0.5⌋ random ordered pairs in collision-free
batches (Berenbrink et al.'s batching, as ppsim does): the number L of
interactions before one first meets an agent already used in the batch is
drawn from P(L ≥ l) = Π_{i<l} (n−2i)(n−2i−1)/(n(n−1)); the 2L agents of those
interactions are a multivariate hypergeometric draw, split into initiators
and responders and paired like a matching round; the colliding interaction
then draws its agents from the used and unused pools with their exact
weights. A batch costs O(K) vectorized draws and there are about
0.8·ρ·√n batches per loop, so the sequential scheduler is refused past
:data:`MAX_SEQUENTIAL_BATCHES` expected batches (about 6·10^8 cells at ρ = 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import synthesized_netlist

from .._errors import ScenarioError
from .._resources import check_resources, count_refuses
from ..backends.gate._backend import GateBackend
from ..config._params import Params, check_targets
from ..state._history import History
from ..state._layout import StateLayout
from ..state._record import HistoryBuilder
from ..walks._tables import WalkTables, tables_for
from ._sampling import multivariate_hypergeometric, pair_counts
from ._sparse import simulate_occupied

__all__ = ["TransitionTables", "transition_tables", "simulate_counts", "sequential_counts",
           "MAX_COUNT_BITS",
           "physics_matrix", "pair_rule", "MAX_SEQUENTIAL_BATCHES", "communicate_counts"]

#: The encounter table has 2^(2B+1) entries.
MAX_COUNT_BITS = 10
#: Expected collision-free batches per loop past which ``sequential`` is refused.
MAX_SEQUENTIAL_BATCHES = 20_000


@dataclass(frozen=True)
class TransitionTables:
    """The cell as tables over state words, enumerated from the gate netlist."""

    direction: np.ndarray   # (S, I): direction output in region k
    detect: np.ndarray      # (S, 2^SB): state after a detect pulse with that credit mask
    encounter: np.ndarray   # (S, S, 2): own state after meeting a partner, by listen


def transition_tables(compiled: CompiledMaze, netlist=None) -> TransitionTables:
    """Evaluate the gate netlist on every (state, input) combination."""
    if compiled.B > MAX_COUNT_BITS:
        raise ScenarioError(f"The count backend tabulates states of at most {MAX_COUNT_BITS} "
                            f"bits; maze {compiled.maze.name!r} has B = {compiled.B}")
    netlist = synthesized_netlist(compiled) if netlist is None else netlist
    S, I, SB = 1 << compiled.B, compiled.I, compiled.success_bits
    states = np.arange(S, dtype=np.uint64)
    layout = StateLayout(compiled)
    gate = GateBackend(compiled, S, netlist=netlist)
    gate.load(layout.from_words(states))
    direction = np.stack([gate.direction(np.full(S, k)) for k in range(1, I + 1)], axis=1)
    # Every state with every credit mask, one detect pulse each (one mask a slot).
    masks = np.tile(np.arange(1 << SB, dtype=np.int64), S)
    pulses = GateBackend(compiled, len(masks), netlist=netlist)
    pulses.load(layout.from_words(np.repeat(states, 1 << SB)))
    sets = (np.arange(1 << SB)[:, None] >> (SB - 1 - np.arange(SB))) & 1 == 1
    pulses.detect(masks, sets)        # credit set m is the mask m
    detect = layout.words(pulses.read()).astype(np.int64).reshape(S, 1 << SB)
    own, partner, listen = (grid.ravel() for grid in np.meshgrid(np.arange(S), np.arange(S),
                                                                 [0, 1], indexing="ij"))
    pairs = GateBackend(compiled, len(own), netlist=netlist)
    pairs.load(layout.from_words(own.astype(np.uint64)))
    pairs.meet(layout.from_words(partner.astype(np.uint64)), listen.astype(bool))
    encounter = layout.words(pairs.read()).astype(np.int64).reshape(S, S, 2)
    return TransitionTables(direction.astype(np.int64), detect, encounter)


def pair_rule(tables: TransitionTables) -> dict:
    """The encounter as a population-protocol rule for ordered pairs (initiator, responder):
    the fair listen coin becomes two outcomes of probability ½ (ppsim's format)."""
    S = tables.encounter.shape[0]
    rule = {}
    for a in range(S):
        for b in range(S):
            hear = (int(tables.encounter[a, b, 1]), int(tables.encounter[b, a, 0]))
            tell = (int(tables.encounter[a, b, 0]), int(tables.encounter[b, a, 1]))
            rule[(a, b)] = hear if hear == tell else {hear: 0.5, tell: 0.5}
    return rule


def physics_matrix(compiled: CompiledMaze, p_decay: float, p_flip: float) -> np.ndarray:
    """P[s, s']: the chance that decay then flips take state s to s' (rows sum to 1)."""
    B, I = compiled.B, compiled.success_bits
    flip = np.array([[1 - p_flip, p_flip], [p_flip, 1 - p_flip]])
    decay = np.array([[1.0, 0.0], [p_decay, 1 - p_decay]])
    matrix = np.ones((1, 1))
    for bit in reversed(range(B)):          # Kronecker order: the most significant bit first
        per_bit = (decay @ flip) if bit < I else flip
        matrix = np.kron(matrix, per_bit)
    return matrix


def simulate_counts(compiled: CompiledMaze, params: Params, *, netlist=None,
                    tables: WalkTables | None = None,
                    progress: Callable[[int], None] | None = None) -> History:
    """Run the ensemble in count space; returns the same :class:`History` as simulate().

    Past :data:`MAX_COUNT_BITS` state bits it follows the occupied states only
    (:mod:`._sparse`).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> h = simulate_counts(compile_maze(load_maze("two-path")), Params(cells=10**12, loops=3))
    >>> int(h.alive[-1] + h.lost[-1]) == 10**12
    True
    """
    if why := count_refuses(compiled, params):
        raise ScenarioError(why)
    if compiled.B > MAX_COUNT_BITS:          # the occupied states only
        return simulate_occupied(compiled, params, netlist=netlist, progress=progress)
    if params.scheduler == "sequential":
        batches = _expected_batches(params.cells, params.rho)
        if batches > MAX_SEQUENTIAL_BATCHES:
            raise ScenarioError(f"The sequential scheduler in count space needs about "
                                f"{batches:,.0f} batches a loop for {params.cells} cells; use "
                                f"the matching scheduler or at most about 6e8 cells")
    check_targets(compiled, params)
    walks = tables_for(compiled, params.credit, tables)
    check_resources(compiled, params, "count", walks.slots)
    cell = transition_tables(compiled, netlist)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    record = HistoryBuilder(compiled)
    current = _initial(compiled, params, np.random.default_rng(streams[0]))
    record.add_dense(current)
    physics = physics_matrix(compiled, params.p_decay, params.p_flip)
    walk = walks.index(cell.direction)
    survive = walks.survive[walk] * (1.0 - params.p_lost)
    after_detect = _detect_outcomes(cell, credit_words(StateLayout(compiled),
                                                       walks.slot_credit[walk]))
    for t in range(1, params.loops + 1):
        phys, exe, comm = (np.random.default_rng(s) for s in streams[t].spawn(3))
        current = _multinomial_step(current, physics, phys)
        targets = params.targets_at(t, compiled.maze.targets)
        detect = walks.detect_probability(targets, params.p_fp, params.p_fn)[walk]
        current = _execute(current, survive, detect, after_detect, exe)
        step = sequential_counts if params.scheduler == "sequential" else communicate_counts
        current = step(current, cell.encounter, params, comm)
        record.add_dense(current)
        if progress is not None:
            progress(t)
    return record.build(params, "count")


def _initial(compiled: CompiledMaze, params: Params, rng: np.random.Generator) -> np.ndarray:
    """Fields uniform over 0..P_i − 1, success bits uniform or zero, as counts."""
    layout = StateLayout(compiled)
    probs: np.ndarray = np.ones(1)
    for inter, width in zip(compiled.intersections, layout.widths):
        field = np.zeros(1 << width)
        field[:inter.P] = 1.0 / inter.P
        probs = np.kron(probs, field)
    SB = compiled.success_bits
    success = np.full(1 << SB, 1.0 / (1 << SB))
    if params.init_success == "zero":
        success = np.eye(1 << SB)[0]
    return rng.multinomial(params.cells, np.kron(probs, success))


def _multinomial_step(counts: np.ndarray, matrix: np.ndarray,
                      rng: np.random.Generator) -> np.ndarray:
    out = np.zeros_like(counts)
    for s in np.flatnonzero(counts):
        row = matrix[s]
        if row[s] == 1.0:
            out[s] += counts[s]
        else:
            out += rng.multinomial(int(counts[s]), row / row.sum())
    return out


def credit_words(layout: StateLayout, masks: np.ndarray) -> np.ndarray:
    """Credit masks over the I intersections (ints, intersection 1 the most significant
    bit) laid out as the success bits (:meth:`StateLayout.credit_columns`)."""
    masks = np.asarray(masks, dtype=np.int64)
    if layout.S == layout.I:
        return masks
    I, S = layout.I, layout.S
    rows = (masks.reshape(-1, 1) >> (I - 1 - np.arange(I))) & 1 == 1
    cols = layout.credit_columns(rows).astype(np.int64)
    return (cols << (S - 1 - np.arange(S))).sum(axis=1).reshape(masks.shape)


def _detect_outcomes(cell: TransitionTables, credit: np.ndarray) -> np.ndarray:
    """next[s, h]: the state after the detect pulses of the slots whose bit is set in h
    (bit n−1−k for slot k of n), in slot order as the harness pulses them; ``credit[s]``
    holds the credit masks of state s's walk."""
    S, n = credit.shape
    nxt = np.empty((S, 1 << n), dtype=np.int64)
    for h in range(1 << n):
        state = np.arange(S)
        for k in range(n):
            if h >> (n - 1 - k) & 1:
                state = cell.detect[state, credit[:, k]]
        nxt[:, h] = state
    return nxt


def _execute(counts: np.ndarray, survive: np.ndarray, detect: np.ndarray, after: np.ndarray,
             rng: np.random.Generator) -> np.ndarray:
    out = np.zeros_like(counts)
    n = detect.shape[1]          # detection slots per walk
    patterns = np.arange(1 << n)
    hit = ((patterns[:, None] >> (n - 1 - np.arange(n))[None, :]) & 1).astype(bool)
    for s in np.flatnonzero(counts):
        alive = int(rng.binomial(int(counts[s]), min(1.0, survive[s])))
        if alive == 0:
            continue
        p = np.where(hit, detect[s][None, :], 1.0 - detect[s][None, :]).prod(axis=1)
        split = rng.multinomial(alive, p / p.sum())
        np.add.at(out, after[s], split)
    return out


def communicate_counts(counts: np.ndarray, encounter: np.ndarray, params: Params,
                       rng: np.random.Generator) -> np.ndarray:
    """One loop's ``matching`` communication in count space: the counts after ⌈ρ⌉ rounds
    of uniformly random matchings (see the module docstring); ``encounter`` is
    :attr:`TransitionTables.encounter`."""
    counts = counts.copy()
    if params.rho == 0.0:
        return counts
    meet = params.rho / params.rounds
    for _ in range(params.rounds):
        n = int(counts.sum())
        if n < 2:
            return counts
        pool = counts.copy()
        if n % 2:
            left = multivariate_hypergeometric(rng, pool, 1)
            pool -= left
        first = multivariate_hypergeometric(rng, pool, int(pool.sum()) // 2)
        # Every cell is in exactly one pair but the left-out one.
        counts = (counts - pool) + _pair_up(first, pool - first, encounter, rng, meet)
    return counts


def _expected_batches(n: int, rho: float) -> float:
    # A collision-free run among n agents lasts about sqrt(pi n / 8) interactions.
    return (rho * n / 2) / max(1.0, math.sqrt(math.pi * n / 8))


def _collision_free_run(n: int, rng: np.random.Generator) -> int:
    """L: interactions before one first involves an agent already used (L >= 1)."""
    log_u = math.log(rng.random())
    log_pairs = math.log(n) + math.log(n - 1)

    def log_survival(l: int) -> float:   # log P(L >= l)
        return math.lgamma(n + 1) - math.lgamma(n - 2 * l + 1) - l * log_pairs
    low, high = 1, n // 2                 # log_survival(1) = 0 >= log_u always
    while low < high:
        mid = (low + high + 1) // 2
        if log_survival(mid) >= log_u:
            low = mid
        else:
            high = mid - 1
    return low


def _pair_up(first: np.ndarray, second: np.ndarray, encounter: np.ndarray,
             rng: np.random.Generator, meet: float = 1.0) -> np.ndarray:
    """:func:`pair_counts` in the dense space of every state."""
    return pair_counts(first, second, encounter, np.arange(len(first)), len(first), rng, meet)


def _pick(pool: np.ndarray, rng: np.random.Generator) -> int:
    return int(np.flatnonzero(multivariate_hypergeometric(rng, pool, 1))[0])


def sequential_counts(counts: np.ndarray, encounter: np.ndarray, params: Params,
                      rng: np.random.Generator) -> np.ndarray:
    """One loop's ``sequential`` communication in count space: ⌊ρn/2 + 0.5⌋ random ordered
    pairs, in collision-free batches (module docstring)."""
    n = int(counts.sum())
    if params.rho == 0.0 or n < 2:
        return counts.copy()
    remaining = math.floor(params.rho * n / 2 + 0.5)
    current = counts.copy()
    while remaining > 0:
        run = min(_collision_free_run(n, rng), remaining)
        agents = multivariate_hypergeometric(rng, current, 2 * run)
        initiators = multivariate_hypergeometric(rng, agents, run)
        used = _pair_up(initiators, agents - initiators, encounter, rng)
        unused = current - agents
        remaining -= run
        if remaining > 0:
            _collide(unused, used, encounter, rng)
            remaining -= 1
        current = unused + used
    return current


def _collide(unused: np.ndarray, used: np.ndarray, encounter: np.ndarray,
             rng: np.random.Generator) -> None:
    """The interaction that ends a batch: a random ordered pair with at least one agent
    already used; both end up in ``used`` (updated in place)."""
    u, f = int(used.sum()), int(unused.sum())
    weights = np.array([u * f, f * u, u * (u - 1)], dtype=float)
    case = int(rng.choice(3, p=weights / weights.sum()))
    pools = {0: (used, unused), 1: (unused, used), 2: (used, used)}[case]
    a = _pick(pools[0], rng)
    pools[0][a] -= 1
    b = _pick(pools[1], rng)
    pools[1][b] -= 1
    listen = rng.random() < 0.5
    used[encounter[a, b, int(listen)]] += 1
    used[encounter[b, a, int(not listen)]] += 1
