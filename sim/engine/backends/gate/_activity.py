"""Switching activity: every net's toggles over a gate-level run, counted over all cells.

A designer's power and energy figures need, per net, how often it changes and how long
it is 1. The gate backend evaluates only what each protocol step needs (:mod:`._plans`),
so the nets a step does not read are not in its lanes; :class:`Activity` keeps the
flip-flops as they are while the cell waits between steps (``state``), and after each step
the backend has taken it evaluates the whole netlist over all cells in compiled code, from
that rest through the step, and counts, per net, the lanes that changed.

The cell is modelled as the harness drives it (docs/cell.md, "Activity and power"): zero
delay (no glitches), and every input at 0 between steps. So a step is a transaction from
rest: its inputs driven (nets settle), its clock edge where it has one (the flip-flops
take their new values, nets settle), its inputs released (nets settle back to the rest of
the new state). A direction query is the same without an edge: ``region`` driven to the
intersection and released, only in the cells that are alive (each cell is asked at the
intersections of its walk, so a run that counts activity walks by path). Physics' writes
(decay, flips) change flip-flops without an edge; their fan-out settles. Counting starts
after :meth:`~cellsynth.sim.engine.CellBackend.initialize`.

The time a net is 1 (for a flow's static probability) is sampled at the end of each loop
from the rest lanes of the alive cells and held for that loop's clock cycles.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np

from ..._errors import ScenarioError
from ..._execution import shares
from ..._jit import jit, popcount, shared
from ...state._lanes import pack, words_for
from ...state._layout import States
from ._backend import GateBackend
from ._kernels import ONES, _gate
from ._plans import GatePlan

__all__ = ["Activity"]

#: Words a transaction evaluates at once (two buffers of a row a net stay in cache).
_WORDS = 32
#: Words of lanes past which a transaction is shared among the run's threads.
_PART = 256


class Stages(NamedTuple):
    """One transaction's shape: ``driven`` (k,) int64 the input rows read from the
    backend's lanes, ``fixed`` (j,) int64 input rows set to ``values`` (j,) uint64 (every
    cell alike), ``edge`` whether the flip-flops take the backend's values, ``release``
    whether the inputs return to 0 and the result becomes the rest, ``weight`` how many
    times the drive's toggles count (2: driven and released, when it is not evaluated)."""

    driven: np.ndarray
    fixed: np.ndarray
    values: np.ndarray
    edge: bool
    release: bool
    weight: int


class Activity:
    """Per-net toggle counts of a gate-level run (see the module docstring), filled by
    :func:`~cellsynth.sim.simulate` when it is passed one.

    After the run: ``netlist`` the netlist the run evaluated; ``toggles`` (N,) int64 each
    net's changes summed over every alive cell; ``high`` (N,) int64 each net's cycles at 1
    summed over the alive cells; ``cycles`` the clock cycles the alive cells saw, summed
    (a cell's cycle: one clock edge of the run); ``cell_loops`` the alive cells at each
    loop's start, summed; ``detections`` the detections they made; ``queries`` the
    direction queries; ``edges`` the run's clock edges.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, gate_backend, simulate
    >>> activity = Activity()
    >>> _ = simulate(compile_maze(load_maze("two-path")), Params(cells=64, loops=3),
    ...              gate_backend(), activity=activity)
    >>> activity.cell_loops, int(activity.toggles.sum()) > 0
    (192, True)
    """

    def __init__(self) -> None:
        self.netlist: Any = None
        self.toggles = np.zeros(0, dtype=np.int64)
        self.high = np.zeros(0, dtype=np.int64)
        self.cycles = self.cell_loops = self.detections = self.queries = self.edges = 0

    def counting(self, backend: Any) -> _Counting:
        """The backend ``backend`` (a gate backend with a row a net) with every step it
        takes counted here."""
        if not isinstance(backend, GateBackend) or backend.wiring.is_packed:
            raise ScenarioError("Activity is counted on the gate backend's nets (backend "
                                "'gate')")
        if len(backend.faults.nets) or backend.trace is not None:
            raise ScenarioError("Activity is counted on a fault-free run without a VCD trace")
        self.netlist = backend.wiring.netlist
        self.toggles = np.zeros(self.netlist.nets, dtype=np.int64)
        self.high = np.zeros(self.netlist.nets, dtype=np.int64)
        return _Counting(backend, self)

    def rates(self) -> np.ndarray:
        """(N,) float: each net's toggles per cell per clock cycle (0 before a run)."""
        return self.toggles / max(self.cycles, 1)

    def duty(self) -> np.ndarray:
        """(N,) float: the fraction of the cycles each net is 1."""
        return self.high / max(self.cycles, 1)

    def as_json(self) -> dict[str, int]:
        """The run's totals (JSON-ready)."""
        return {"cycles": self.cycles, "cell_loops": self.cell_loops,
                "detections": self.detections, "queries": self.queries, "edges": self.edges,
                "toggles": int(self.toggles.sum())}


class _Counting:
    """A gate backend whose every protocol step is counted into an :class:`Activity`
    (it implements :class:`~cellsynth.sim.engine.CellBackend` by delegating)."""

    name = "gate"

    def __init__(self, gate: Any, activity: Activity) -> None:
        self.gate, self.activity = gate, activity
        w = gate.wires
        self.plan: GatePlan = gate.wiring.plans["all"]
        # The flip-flops at rest: every other net at rest follows from them.
        self.state = np.zeros((len(self.plan.q), words_for(gate.cells)), dtype=np.uint64)
        self.nets = gate.wiring.netlist.nets
        self.alive = pack(np.ones((1, gate.cells), dtype=bool), gate.cells)[0]
        self._inputs = {name: np.asarray(w.get(name, ()), dtype=np.int64)
                        for name in ("region", "detect", "credit", "rx_valid", "rx_policy",
                                     "rx_success", "listen", "tick", "home", "rand_policy")}
        self._edge_cycles = 0

    def _rows(self, *names: str) -> np.ndarray:
        return np.concatenate([self._inputs[n] for n in names])

    def _count(self, stages: Stages) -> None:
        a = self.activity
        parts = shares(self.state.shape[1], _PART)
        toggles = np.zeros((parts, self.nets), dtype=np.int64)
        transaction(self.state, self.gate.nets, self.plan, stages, self.alive, toggles, parts)
        a.toggles += toggles.sum(axis=0)

    def _edge(self, *names: str) -> None:
        self._count(Stages(self._rows(*names), _NONE, _WORDS_NONE, True, True, 1))
        self.activity.edges += 1
        self._edge_cycles += 1

    def _settle(self) -> None:
        self._count(Stages(_NONE, _NONE, _WORDS_NONE, True, True, 1))

    # -- the backend protocol ------------------------------------------------------------

    def initialize(self, states: States) -> None:
        self.gate.initialize(states)
        self.state[:] = self.gate.nets[self.plan.q]                  # (not counted)

    def loop(self, alive: np.ndarray) -> None:
        """A loop begins with the cells ``alive`` (M,) bool; the last one's time at 1 is
        added (its end state held for its clock cycles)."""
        self._close_loop()
        self.alive = pack(np.asarray(alive, dtype=bool)[None, :], self.gate.cells)[0]
        self.activity.cell_loops += int(np.count_nonzero(alive))

    def _close_loop(self) -> None:
        if self._edge_cycles:
            alive = popcount_row(self.alive)
            self.activity.cycles += alive * self._edge_cycles
            high = np.zeros((1, self.nets), dtype=np.int64)
            high_counts(self.state, self.plan, self.alive, high)
            self.activity.high += high[0] * self._edge_cycles
            self._edge_cycles = 0

    def load(self, states: States) -> None:
        self.gate.load(states)
        self._settle()

    def read(self) -> States:
        return self.gate.read()

    def words(self) -> np.ndarray:
        return self.gate.words()

    def decay(self, clear: np.ndarray) -> None:
        self.gate.decay(clear)
        self._settle()

    def direction(self, region: np.ndarray | int) -> np.ndarray:
        out = self.gate.direction(region)
        rows = self._inputs["region"]
        if isinstance(region, (int, np.integer)):
            values = np.where((int(region) >> np.arange(len(rows))) & 1 == 1, ONES,
                              np.uint64(0)).astype(np.uint64)
            stages = Stages(_NONE, rows, values, False, False, 2)
            asked = int(region) != 0
            self.activity.queries += popcount_row(self.alive) if asked else 0
        else:
            stages = Stages(rows, _NONE, _WORDS_NONE, False, False, 2)
            self.activity.queries += int(any_counts(self.gate.nets, rows, self.alive))
        self._count(stages)
        return out

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        self.gate.detect(credit, sets)
        detect = self._inputs["detect"]
        self.activity.detections += int(any_counts(self.gate.nets, detect, self.alive))
        self._edge("detect", "credit")

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        self.gate.encounter(a, b, listen_a)
        self._edge("rx_valid", "rx_policy", "rx_success", "listen")

    def tick(self) -> None:
        self.gate.tick()
        if len(self._inputs["tick"]):
            self._edge("tick")

    def home(self, cells: np.ndarray, codes: np.ndarray) -> None:
        self.gate.home(cells, codes)
        if len(self._inputs["home"]):
            self._edge("home", "rand_policy")

    def close(self) -> None:
        self._close_loop()
        self.gate.close()


_NONE = np.zeros(0, dtype=np.int64)
_WORDS_NONE = np.zeros(0, dtype=np.uint64)


@shared
def transaction(state, nets, plan, stages, mask, toggles, parts):  # pragma: no cover
    """One step counted (:class:`Stages`) from the rest of ``state``: per net, the lanes
    of ``mask`` that change.

    state : (F, W) uint64, the flip-flops (``plan.q``'s rows) at rest, taken from
    ``nets`` where the step has a clock edge; nets : (R, W) uint64, the backend's lanes
    after the step (a row a net: inputs and flip-flops read from it); plan : the
    netlist's every gate (``Wiring.plans["all"]``); mask : (W,) uint64, the lanes
    counted; toggles : (P, N) int64, each part's counts per net, added to; parts : P.
    """
    W = state.shape[1]
    for p in numba.prange(parts):
        lo, hi = W * p // parts, W * (p + 1) // parts
        lanes, scratch = _block_lanes(toggles.shape[1])
        for start in range(lo, hi, _WORDS):
            _transaction_block(state, nets, plan, stages, mask, toggles[p], lanes, scratch,
                               start, min(hi, start + _WORDS))


@jit()
def _block_lanes(nets):  # pragma: no cover
    """A block's lanes, every net 0 but the constant 1 (row 1), and a scratch row."""
    lanes = np.zeros((nets, _WORDS), dtype=np.uint64)
    lanes[1, :] = ONES
    return lanes, np.empty(_WORDS, dtype=np.uint64)


@jit()
def _at_rest(lanes, state, plan, driven, fixed, lo, n):  # pragma: no cover
    """The block's nets at rest: the step's inputs ``driven`` and ``fixed`` 0 (a block
    before may have left them set; every other input is 0), the flip-flops from
    ``state``, the gates settled."""
    for r in driven:
        lanes[r, :n] = 0
    for r in fixed:
        lanes[r, :n] = 0
    for f in range(len(plan.q)):
        # (Word by word, as every copy between rows here: not a slice assignment, _jit.)
        for w in range(n):
            lanes[plan.q[f], w] = state[f, lo + w]
    for g in range(len(plan.kind)):
        _gate(plan.kind[g], lanes[plan.y[g], :n], lanes[plan.a[g], :n], lanes[plan.b[g], :n],
              lanes[plan.s[g], :n])


@jit()
def _transaction_block(state, nets, plan, stages, mask, counts, lanes, scratch, lo,
                       hi):  # pragma: no cover
    # The rest is recomputed from the flip-flops (fewer rows to stream than every net),
    # then evaluated in place, each change counted where it is made (a driven or released
    # input, a flip-flop's edge, a gate's new output): a zero-delay settle evaluates every
    # gate once, in order, so each net changes at most once a settle.
    n = hi - lo
    keep = mask[lo:hi]
    _at_rest(lanes, state, plan, stages.driven, stages.fixed, lo, n)
    inputs = len(stages.driven) + len(stages.fixed)
    if inputs:
        for r in stages.driven:
            counts[r] += stages.weight * _assign(lanes[r, :n], nets[r, lo:hi], keep)
        for j in range(len(stages.fixed)):
            scratch[:n] = stages.values[j]
            counts[stages.fixed[j]] += stages.weight * _assign(lanes[stages.fixed[j], :n],
                                                               scratch[:n], keep)
        _settled(lanes, plan, n, keep, counts, stages.weight, scratch)
    if stages.edge:
        for q in plan.q:
            counts[q] += _assign(lanes[q, :n], nets[q, lo:hi], keep)
        # An int64 weight, as ``stages.weight`` is: a literal 1 compiles _settled again.
        _settled(lanes, plan, n, keep, counts, np.int64(1), scratch)
        for f in range(len(plan.q)):
            for w in range(n):
                state[f, lo + w] = lanes[plan.q[f], w]
    if stages.release and inputs:
        scratch[:n] = 0
        for r in stages.driven:
            counts[r] += _assign(lanes[r, :n], scratch[:n], keep)
        for r in stages.fixed:
            counts[r] += _assign(lanes[r, :n], scratch[:n], keep)
        _settled(lanes, plan, n, keep, counts, np.int64(1), scratch)


@jit(inline=True)
def _assign(row, values, keep):  # pragma: no cover
    """``row`` set to ``values``: the lanes of ``keep`` that changed."""
    total = 0
    for w in range(len(row)):
        total += popcount((row[w] ^ values[w]) & keep[w])
        row[w] = values[w]
    return total


@jit()
def _settled(lanes, plan, n, keep, counts, weight, scratch):  # pragma: no cover
    """Every gate of ``plan`` in order over the first ``n`` words of ``lanes``, each
    output's changed lanes of ``keep`` added to ``counts`` ``weight`` times.

    Called, not inlined: its three sites in a transaction would each compile every gate
    kind's loop again, for a call a block of words."""
    for g in range(len(plan.kind)):
        out = scratch[:n]
        _gate(plan.kind[g], out, lanes[plan.a[g], :n], lanes[plan.b[g], :n],
              lanes[plan.s[g], :n])
        counts[plan.y[g]] += weight * _assign(lanes[plan.y[g], :n], out, keep)


@jit()
def popcount_row(row):  # pragma: no cover
    """The set lanes of ``row`` (W,) uint64."""
    total = 0
    for w in range(len(row)):
        total += popcount(row[w])
    return total


@jit()
def any_counts(nets, rows, mask):  # pragma: no cover
    """The lanes of ``mask`` (W,) in which any of rows ``rows`` of ``nets`` is set."""
    total = 0
    for w in range(nets.shape[1]):
        acc = np.uint64(0)
        for r in rows:
            acc |= nets[r, w]
        total += popcount(acc & mask[w])
    return total


@jit()
def high_counts(state, plan, mask, high):  # pragma: no cover
    """high[0, r] += the lanes of ``mask`` (W,) in which net r is 1 at the rest of
    ``state`` (F, W) (:func:`transaction`'s)."""
    W = state.shape[1]
    lanes, _ = _block_lanes(high.shape[1])
    for lo in range(0, W, _WORDS):
        n = min(W, lo + _WORDS) - lo
        _at_rest(lanes, state, plan, plan.q[:0], plan.q[:0], lo, n)
        for r in range(high.shape[1]):
            total = 0
            for w in range(n):
                total += popcount(lanes[r, w] & mask[lo + w])
            high[0, r] += total
