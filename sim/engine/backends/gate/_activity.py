"""Switching activity: every net's toggles over a gate-level run, counted over all cells.

A designer's power and energy figures need, per net, how often it changes and how long
it is 1. The gate backend evaluates only what each protocol step needs (:mod:`._plans`),
so the nets a step does not read are not in its lanes; :class:`Activity` keeps a second
set of lanes, ``rest``, every net of the netlist (a row a net) as it is while the cell
waits between steps, and after each step the backend has taken it evaluates the whole
netlist over all cells in compiled code and counts, per net, the lanes that changed.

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
from ..._jit import jit, popcount
from ...state._lanes import pack, words_for
from ...state._layout import States
from ._backend import GateBackend
from ._kernels import ONES, _gate
from ._plans import GatePlan

__all__ = ["Activity"]

#: Words a transaction evaluates at once (two buffers of a row a net stay in cache).
_WORDS = 32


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
        self.rest = np.zeros((gate.wiring.netlist.nets, words_for(gate.cells)), dtype=np.uint64)
        self.rest[1] = ONES
        self.alive = pack(np.ones((1, gate.cells), dtype=bool), gate.cells)[0]
        self._inputs = {name: np.asarray(w.get(name, ()), dtype=np.int64)
                        for name in ("region", "detect", "credit", "rx_valid", "rx_policy",
                                     "rx_success", "listen", "tick", "home", "rand_policy")}
        self._edge_cycles = 0

    def _rows(self, *names: str) -> np.ndarray:
        return np.concatenate([self._inputs[n] for n in names])

    def _count(self, stages: Stages) -> None:
        a = self.activity
        parts = max(1, min(numba.get_num_threads(), self.rest.shape[1] // 256))
        toggles = np.zeros((parts, len(self.rest)), dtype=np.int64)
        transaction(self.rest, self.gate.nets, self.plan, stages, self.alive, toggles)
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
        toggles = np.zeros((1, len(self.rest)), dtype=np.int64)    # (not counted)
        transaction(self.rest, self.gate.nets, self.plan,
                    Stages(_NONE, _NONE, _WORDS_NONE, True, True, 1), self.alive, toggles)

    def loop(self, alive: np.ndarray) -> None:
        """A loop begins with the cells ``alive`` (M,) bool; the last one's time at 1 is
        added (its end state held for its clock cycles)."""
        self._close_loop()
        self.alive = pack(np.asarray(alive, dtype=bool)[None, :], self.gate.cells)[0]
        self.activity.cell_loops += int(np.count_nonzero(alive))

    def _close_loop(self) -> None:
        if self._edge_cycles:
            alive = int(sum(popcount_row(self.alive)))
            self.activity.cycles += alive * self._edge_cycles
            self.activity.high += high_counts(self.rest, self.alive) * self._edge_cycles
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
            self.activity.queries += int(sum(popcount_row(self.alive))) if asked else 0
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


@jit(parallel=True)
def transaction(rest, nets, plan, stages, mask, toggles):  # pragma: no cover
    """One step counted (:class:`Stages`): per net, the lanes of ``mask`` that change.

    rest : (N, W) uint64, every net at rest (updated where ``stages.release``); nets :
    (R, W) uint64, the backend's lanes after the step (a row a net: inputs and flip-flops
    read from it); plan : the netlist's every gate (``Wiring.plans["all"]``); mask : (W,)
    uint64, the lanes counted; toggles : (P, N) int64, each part's counts, added to.
    """
    W = rest.shape[1]
    parts = toggles.shape[0]
    for p in numba.prange(parts):
        lo, hi = W * p // parts, W * (p + 1) // parts
        before = np.empty((rest.shape[0], _WORDS), dtype=np.uint64)
        after = np.empty((rest.shape[0], _WORDS), dtype=np.uint64)
        for start in range(lo, hi, _WORDS):
            _transaction_block(rest, nets, plan, stages, mask, toggles[p], before, after,
                               start, min(hi, start + _WORDS))


@jit()
def _transaction_block(rest, nets, plan, stages, mask, counts, before, after, lo,
                       hi):  # pragma: no cover
    n = hi - lo
    N = rest.shape[0]
    for r in range(N):
        for w in range(n):
            before[r, w] = rest[r, lo + w]
            after[r, w] = before[r, w]
    if len(stages.driven) or len(stages.fixed):
        for r in stages.driven:
            after[r, :n] = nets[r, lo:hi]
        for j in range(len(stages.fixed)):
            after[stages.fixed[j], :n] = stages.values[j]
        _settled(after, plan, n)
        _changes(before, after, mask, lo, n, counts, stages.weight)
        if stages.edge or stages.release:
            before[:, :n] = after[:, :n]
    if stages.edge:
        for q in plan.q:
            after[q, :n] = nets[q, lo:hi]
        _settled(after, plan, n)
        _changes(before, after, mask, lo, n, counts, 1)
    if stages.release:
        if len(stages.driven) or len(stages.fixed):
            before[:, :n] = after[:, :n]
            for r in stages.driven:
                after[r, :n] = 0
            for r in stages.fixed:
                after[r, :n] = 0
            _settled(after, plan, n)
            _changes(before, after, mask, lo, n, counts, 1)
        for r in range(N):
            for w in range(n):
                rest[r, lo + w] = after[r, w]


@jit(inline=True)
def _settled(lanes, plan, n):  # pragma: no cover
    """Every gate of ``plan`` in order over the first ``n`` words of ``lanes``."""
    for g in range(len(plan.kind)):
        _gate(plan.kind[g], lanes[plan.y[g], :n], lanes[plan.a[g], :n], lanes[plan.b[g], :n],
              lanes[plan.s[g], :n])


@jit(inline=True)
def _changes(before, after, mask, lo, n, counts, weight):  # pragma: no cover
    """counts[r] += weight × the lanes of ``mask`` where row r changed."""
    for r in range(before.shape[0]):
        total = 0
        for w in range(n):
            total += popcount((before[r, w] ^ after[r, w]) & mask[lo + w])
        counts[r] += weight * total


@jit()
def popcount_row(row):  # pragma: no cover
    """(1,) int64: the set lanes of ``row`` (W,) uint64."""
    out = np.zeros(1, dtype=np.int64)
    for w in range(len(row)):
        out[0] += popcount(row[w])
    return out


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
def high_counts(rest, mask):  # pragma: no cover
    """(N,) int64: per row of ``rest`` (N, W), the lanes of ``mask`` at 1."""
    out = np.zeros(rest.shape[0], dtype=np.int64)
    for r in range(rest.shape[0]):
        for w in range(rest.shape[1]):
            out[r] += popcount(rest[r, w] & mask[w])
    return out
