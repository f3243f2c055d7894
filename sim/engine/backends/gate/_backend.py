"""The ``gate`` backend: the synthesized netlist evaluated bit-parallel over all cells.

The netlist (Yosys JSON, as ``cellsynth compile`` writes it) is read into the checked
:class:`~cellsynth.hdl.Netlist` and turned once into an evaluation plan per protocol step
(:mod:`._wiring`, :mod:`._plans`): the netlist partially evaluated with the inputs the
step does not drive at 0, its gates in evaluation order as arrays a compiled kernel runs
block by block over the lanes (:mod:`._kernels`). Nets live in rows of ⌈M/64⌉ uint64
words, 64 cells a word; flip-flops are rows too, and a clock edge copies the D rows that
change into their Q rows in the evaluation's own pass. Nets whose values do not outlive
a plan share rows (:mod:`._rows`), so a cell costs about its flip-flops, its widest
step's inputs and that step's widest moment, not a row a net. Ports move between integers per
cell and rows in compiled code (:mod:`._planes`: 64 cells a vector operation), and an
encounter reads every cell's ``tx`` bits as a word, hands each cell its partner's as its
``rx`` word with ``rx_valid`` and ``listen`` above (:mod:`._exchange`), and transposes
them back into rows. Nothing here knows the cell's rule: every output bit comes from
evaluating gates.

Faults are manufacturing defects: a :class:`StuckAt` holds one net at 0 or 1 in a chosen
set of cells; it is forced wherever the net is written (by its gate, a load or a clock
edge), so every gate downstream sees it. Flip-flop upsets are the harness's ``p_flip``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import INPUTS, Netlist, cell_ports, port_widths, read_netlist

from ..._errors import ScenarioError
from ..._execution import Execution
from ...state._lanes import pack, unpack, words_for
from ...state._layout import StateLayout, States, state_dtype
from ...state._transpose import limbs_to_rows
from .._vcd import CellTrace
from ._exchange import exchange_plan, exchange_rows, exchange_words_of
from ._kernels import (
    ONES,
    compared,
    drive_rows,
    evaluate,
    pack_columns,
    pack_sets,
    pack_values,
    pack_words,
    unpack_columns,
    unpack_values,
)
from ._plans import Faults, GatePlan
from ._steps import Encounter, credit_edge, exchange_edge, query, query_cells
from ._wiring import STEP_INPUTS, Wiring, wiring_for

__all__ = ["GateBackend", "StuckAt", "gate_backend"]

_NONE = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class StuckAt:
    """Net ``net`` of the netlist stuck at ``value`` (0 or 1) in the cells of ``cells``."""

    net: int
    value: int
    cells: np.ndarray

    def __post_init__(self) -> None:
        if self.value not in (0, 1):
            raise ScenarioError(f"A stuck-at fault holds 0 or 1, not {self.value!r}")


def gate_backend(netlist: Netlist | str | Path | None = None, *,
                 faults: Sequence[StuckAt] = (), trace: tuple[Path, Sequence[int]] | None = None):
    """A backend factory for :func:`~cellsynth.sim.simulate` bound to a netlist (a
    :class:`Netlist`, or a path to ``netlist.json``), faults and a VCD trace."""
    if isinstance(netlist, (str, Path)):
        netlist = read_netlist(netlist)

    def factory(compiled: CompiledMaze, cells: int, *, execution: Execution | None = None,
                packed: bool = True) -> GateBackend:
        return GateBackend(compiled, cells, netlist=netlist, faults=faults, trace=trace,
                           execution=execution, packed=packed)
    factory.name = "gate"  # type: ignore[attr-defined]
    return factory


@dataclass(frozen=True)
class _CreditTable:
    """A slot's table of credit sets ((K, S) bool, laid out as the success bits) as a
    detection edge packs it into the credit and detect ports (``ports``: the credit port's
    bits, bit j success column S − 1 − j, then ``detect``): ``credited`` the columns any set
    has; ``words`` each set as the ports' value (None past 62 bits); ``rows`` the port
    rows any set drives, and each set e's rows ``members[starts[e]:starts[e + 1]]``."""

    credited: np.ndarray
    words: np.ndarray | None
    rows: np.ndarray
    starts: np.ndarray
    members: np.ndarray

    @classmethod
    def of(cls, sets: np.ndarray, ports: np.ndarray) -> _CreditTable:
        K, S = sets.shape
        bits = sets[:, ::-1]                       # port bit j is column S − 1 − j
        drives = np.concatenate([bits, bits.any(axis=1, keepdims=True)], axis=1)
        words = None
        if S <= 62:
            weights = np.uint64(1) << np.arange(S + 1, dtype=np.uint64)
            # (uint64 whatever S: a table of a few entries, and the edge's kernel compiled
            # once, not once for every width of word.)
            words = (drives.astype(np.uint64) * weights).sum(axis=1, dtype=np.uint64)
        counts = drives.sum(axis=1)
        members = ports[np.nonzero(drives)[1]]
        return cls(np.asarray(sets.any(axis=0)), words, ports[drives.any(axis=0)].copy(),
                   np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                   np.ascontiguousarray(members, dtype=np.int64))


class GateBackend:
    """M cells as one bit-parallel gate netlist (see the module docstring).

    ``nets`` (rows, ⌈M/64⌉) uint64 holds the lanes and ``wiring`` the netlist's ports and
    plans, for tools that drive the lanes themselves; ``packed=False`` (the bench) keeps a
    row a net, as evaluating every gate at once needs (faults and traces keep one too).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> gate = GateBackend(cm, 3)
    >>> gate.load(StateLayout(cm).from_words(np.array([0b01, 0b10, 0b00])))
    >>> gate.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> StateLayout(cm).words(gate.read()).tolist()
    [1, 0, 0]
    """

    name = "gate"

    def __init__(self, compiled: CompiledMaze, cells: int, *, netlist: Netlist | None = None,
                 faults: Sequence[StuckAt] = (), trace: tuple[Path, Sequence[int]] | None = None,
                 execution: Execution | None = None, packed: bool = True) -> None:
        self.compiled, self.cells = compiled, cells
        self.layout = StateLayout(compiled)
        self.block = (execution or Execution()).block_words
        fault_nets = sorted({f.net for f in faults})
        self.wiring: Wiring = wiring_for(compiled, netlist, tuple(fault_nets),
                                         packed=packed and trace is None)
        if netlist is not None:
            self._check_ports()
        self.faults = self._faults(faults, fault_nets)
        self.nets = np.zeros((self.wiring.rows, words_for(cells)), dtype=np.uint64)
        self.nets[1] = ONES
        self.wires = self.wiring.wires
        w = self.wires
        self._tx = self.wiring.tx_nets
        self._rx = np.concatenate([w["rx_policy"], w["rx_success"]])
        self._heard = np.concatenate([self._rx, w["rx_valid"], w["listen"]])
        self._heard_listen = np.concatenate([self._rx, w["listen"]])    # rx_valid set apart
        self._credit_detect = np.concatenate([w["credit"], w["detect"]])
        self._driven: list[np.ndarray] = []      # with faults: input rows to clear
        self._credit_words: dict[tuple, _CreditTable] = {}
        # Past 64 bits, the words' planes (nets unpacked) and the wide exchange's limbs, kept
        # between calls.
        self._planes = np.empty((0, 0), dtype=np.uint64)
        self._limbs = np.empty((0, 0), dtype=np.uint64)
        self.trace = None if trace is None else CellTrace(trace[0], compiled, trace[1])

    def _check_ports(self) -> None:
        n, cm = self.wiring.netlist, self.compiled
        has = {*cell_ports(cm), "policy", "success"}
        for name, width in port_widths(cm).items():
            if name not in has:
                if name in n.names:
                    raise ScenarioError(f"The netlist has a {name!r} port that maze "
                                        f"{cm.maze.name!r}'s cell does not")
                continue
            if len(n.names.get(name, ())) != width:
                raise ScenarioError(f"The netlist's {name!r} is {len(n.names.get(name, ()))} "
                                    f"bits wide; maze {cm.maze.name!r} needs {width}")

    def _faults(self, faults: Sequence[StuckAt], nets: list[int]) -> Faults:
        W = words_for(self.cells)
        clear = np.full((len(nets), W), ONES, dtype=np.uint64)
        stuck = np.zeros((len(nets), W), dtype=np.uint64)
        for fault in faults:
            lanes = pack(np.asarray(fault.cells, dtype=bool)[None, :], self.cells)[0]
            row = nets.index(fault.net)
            clear[row] &= ~lanes
            if fault.value:
                stuck[row] |= lanes
        return Faults(np.array(nets, dtype=np.int64), clear, stuck)

    # -- driving and evaluating ---------------------------------------------------------

    def _step(self, *inputs: np.ndarray) -> None:
        """Begin a step that drives input rows ``inputs``. A step's plan reads no input it
        does not drive, so rows left from the last step do not matter, except where a
        fault makes a plan read one: then the last step's rows are cleared first."""
        if len(self.faults.nets):
            if self._driven:
                drive_rows(self.nets, np.concatenate(self._driven), _NONE)
            self._driven = list(inputs)

    def _apply_faults(self) -> None:
        """Force every faulted net (after writes that bypass the gates: loads)."""
        f = self.faults
        if len(f.nets):
            self.nets[f.nets] &= f.clear
            self.nets[f.nets] |= f.set

    def _evaluate(self, plan: GatePlan) -> None:
        evaluate(self.nets, plan, self.faults, self.block)
        if len(plan.d):
            self._apply_faults()            # a faulted Q is held after the clock edge too

    def _edge(self, plan: str, **ports: Any) -> None:
        """One clock edge with the per-cell ``ports`` given as (bits, M) bool arrays or
        ints (every cell alike), the others 0: the step's plan, or with a trace every gate,
        sampled."""
        # (Traced, every gate is evaluated, so every input is driven; else the step's own,
        # whose rows other steps' inputs may share.)
        names = INPUTS if self.trace is not None else STEP_INPUTS[plan]
        values = {name: ports.get(name, 0) for name in names if name in self.wires}
        inputs = [self.wires[name] for name in values]
        self._step(*inputs)
        for name, value in values.items():
            nets = self.wires[name]
            if isinstance(value, (int, np.integer)):
                self.nets[nets] = np.where((int(value) >> np.arange(len(nets))) & 1 == 1,
                                           ONES, np.uint64(0))[:, None]
            else:
                self.nets[nets] = pack(value, self.cells)
        if self.trace is None:
            self._evaluate(self.wiring.plans[plan])
            return
        self.nets[self.wires["rst"]] = ONES if ports.get("rst") else np.uint64(0)
        self._evaluate(self.wiring.plans["all"].without_clock())
        outputs = {n: self._port(n)[self.trace.cells]
                   for n in ("direction", "tx_policy", "tx_success")}
        clock = self.wiring.plans["all"]
        self.nets[clock.q] = self.nets[clock.d]
        self._apply_faults()
        self.nets[self.wires["rst"]] = 0
        self._sample(self.trace, ports, outputs)

    def _port(self, name: str) -> np.ndarray:
        """An output or register as integers per cell."""
        if len(self.wires[name]) <= 64:
            out = np.empty(self.cells, dtype=state_dtype(max(1, len(self.wires[name]))))
            unpack_values(self.nets, self.wires[name], out)
            return out
        bits = unpack(self.nets[self.wires[name]], self.cells)
        weights = (1 << np.arange(len(bits), dtype=np.int64))[:, None]
        return (bits * weights).sum(axis=0)

    def _sample(self, trace: CellTrace, ports: dict[str, Any],
                outputs: dict[str, np.ndarray]) -> None:
        cells = trace.cells
        values = dict(outputs)
        for name in INPUTS:
            value = ports.get(name, 0)
            if isinstance(value, (int, np.integer)):
                values[name] = np.full(len(cells), int(value))
            else:
                weights = (1 << np.arange(value.shape[0], dtype=np.int64))[:, None]
                values[name] = (value[:, cells] * weights).sum(axis=0)
        values["rst"] = np.full(len(cells), int(ports.get("rst", 0)))
        values["policy"], values["success"] = (self._port("policy")[cells],
                                               self._port("success")[cells])
        trace.sample(values)

    # -- the backend protocol -----------------------------------------------------------

    def initialize(self, states: States) -> None:
        # Through the ports, as hardware starts a cell (docs/cell.md): reset; an encounter
        # with a partner claiming success on every field, listening, so the whole policy
        # word is taken (invalid codes too); a detect pulse with the success bits as credit.
        states = self.layout.coerce(states)
        M = self.cells
        self._edge("reset", rst=1)
        if self.trace is not None:
            self.meet(States(states.fields, np.ones_like(states.success)),
                      np.ones(M, dtype=bool))
            self._uncharge()
            self._edge("detect", detect=np.ones((1, M), dtype=bool),
                       credit=self.layout.successful(states.success)[:, ::-1].T)
            return
        # The same two edges with the per-cell ports packed in compiled code, from the
        # state words (past 64 bits, their limbs): the policy word above the success bits,
        # which are the credit's.
        state = self._state_words(states)
        policy = (state >> state.dtype.type(self.layout.S) if state.ndim == 1
                  else self.layout.policy_limbs(state))
        w = self.wires
        self._step(self._heard)
        drive_rows(self.nets, _NONE, np.concatenate([w["rx_valid"], w["listen"],
                                                    w["rx_success"]]))
        self._pack_words(w["rx_policy"], policy)
        self._evaluate(self.wiring.plans["encounter"])
        self._uncharge()
        if self.layout.t > 1:                # a timer set is credited: the detection loads L
            self._edge("detect", detect=np.ones((1, M), dtype=bool),
                       credit=self.layout.successful(states.success)[:, ::-1].T)
            return
        self._step(self._credit_detect)
        drive_rows(self.nets, _NONE, w["detect"])
        self._pack_words(w["credit"], state)                     # its low S bits
        self._evaluate(self.wiring.plans["detect"])

    def _uncharge(self) -> None:
        """A charged cell's programming encounter set every success bit (it took every
        field): they are cleared as decay clears them, written into the flip-flops."""
        if self.compiled.charge and self.layout.S:
            self.decay(np.ones((1, self.layout.F), dtype=bool))

    def _state_words(self, states: States) -> np.ndarray:
        """Every cell's state word (B <= 64) or its limbs."""
        if self.layout.B <= 64:
            return self.layout.words(states, state_dtype(self.layout.B))
        return self.layout.limbs(states)

    def meet(self, partner: States, listen: np.ndarray) -> None:
        """One clock edge on which every cell meets the partner state in its row of
        ``partner`` (``rx_valid`` = 1), with ``listen``: how a programmer starts a cell,
        and how count space tabulates encounters."""
        partner = self.layout.coerce(partner)
        pw = self.compiled.policy_bits
        self._edge("encounter", rx_valid=np.ones((1, self.cells), dtype=bool),
                   listen=np.asarray(listen, dtype=bool)[None, :],
                   rx_policy=self.layout.bits(partner)[:, :pw][:, ::-1].T,   # LSB first
                   rx_success=partner.success[:, ::-1].T)

    def load(self, states: States) -> None:
        # The state word's bits, least significant first, are the success then the policy
        # register's flip-flops (as :meth:`words` reads them): a pass each 64.
        self._pack_words(self.wiring.state_nets, self._state_words(self.layout.coerce(states)))
        self._apply_faults()

    def _pack_words(self, ids: np.ndarray, words: np.ndarray) -> None:
        """Rows ``ids`` (bit 0 first) from one word per cell, (M,) or limbs (M, L)."""
        if words.ndim == 1:
            pack_words(self.nets, ids, words)
        else:
            limbs_to_rows(self.nets, ids, np.ascontiguousarray(words))

    def read(self) -> States:
        # Every field from its own rows and every success bit, each in one compiled pass
        # block by block (any B), so that a block's rows of the states stay in cache.
        states = self.layout.empty(self.cells)
        inters = self.compiled.intersections
        policy = self.wires["policy"]
        fields = np.concatenate([policy[i.lsb:i.lsb + i.bits] for i in inters]
                                or [_NONE]).astype(np.int64)
        unpack_columns(self.nets, fields, np.cumsum([0] + [i.bits for i in inters]),
                       states.fields)
        unpack_columns(self.nets, self.wires["success"][::-1].copy(),
                       np.arange(self.layout.S + 1), states.success.view(np.uint8))
        return states    # (success flip-flop j is column S − 1 − j)

    def words(self) -> np.ndarray:
        # The state word's bits, least significant first, are the success then the policy
        # register's flip-flops: up to 64, one pass over their rows; past, the rows
        # themselves are the planes (where nets are packed, one slice of the lanes).
        nets = self.wiring.state_nets
        if self.layout.B > 64 and self.wiring.is_packed:
            return self.nets[nets[0]:nets[0] + len(nets)]
        if self.layout.B > 64:
            if self._planes.shape != (len(nets), self.nets.shape[1]):
                self._planes = np.empty((len(nets), self.nets.shape[1]), dtype=np.uint64)
            return np.take(self.nets, nets, axis=0, out=self._planes)
        out = np.empty(self.cells, dtype=state_dtype(self.layout.B))
        unpack_values(self.nets, nets, out)
        return out

    def decay(self, clear: np.ndarray) -> None:
        # (A success field of t bits is t flip-flops, all cleared.)
        clear = np.repeat(np.asarray(clear, dtype=bool), self.layout.t, axis=1)
        success = self.wires["success"]
        if clear.shape[0] == 1:                      # every cell alike: an AND per row
            drive_rows(self.nets, success[::-1][clear[0]].copy(), _NONE)
        else:                                        # (bit j is success column S − 1 − j)
            masks = np.zeros((len(success), self.nets.shape[1]), dtype=np.uint64)
            pack_columns(masks, np.arange(len(success))[::-1].copy(), clear)
            self.nets[success] &= ~masks
        self._apply_faults()

    def direction(self, region: np.ndarray | int) -> np.ndarray:
        out = np.empty(self.cells, dtype=state_dtype(max(1, len(self.wires["direction"]))))
        if self.trace is not None:
            self._step()
            regions = np.broadcast_to(np.asarray(region, dtype=np.int64), (self.cells,))
            pack_values(self.nets, self.wires["region"], np.ascontiguousarray(regions), 0)
            self._evaluate(self.wiring.plans["all"].without_clock())
            unpack_values(self.nets, self.wires["direction"], out)
            return out
        fixed = (self.wiring.query(int(region)) if isinstance(region, (int, np.integer))
                 else None)
        if fixed is not None:                  # the plan of that one region
            plan, port = fixed
            self._fit(plan)
            self._step()
            query(self.nets, plan, self.faults, self.block, port, out)
            return out
        values = np.ascontiguousarray(np.broadcast_to(region, (self.cells,)))
        if values.dtype.kind != "u":
            values = values.astype(np.uint64)
        self._step(self.wires["region"])
        query_cells(self.nets, self.wires["region"], values, self.wiring.plans["direction"],
                    self.faults, self.block, self.wiring.direction_nets, out)
        return out

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        credit, sets = np.asarray(credit), np.asarray(sets, dtype=bool)
        if self.trace is not None:
            # The credit port's bit j is success bit j: intersection I − j (docs/cell.md).
            rows = sets[credit]
            self._edge("detect", detect=np.any(rows, axis=1)[None, :], credit=rows[:, ::-1].T)
            return
        # The edge's plan holds the credit bits no set of the table has at 0, so that only
        # the success bits the slot can set are evaluated and copied.
        index = np.ascontiguousarray(credit)
        table = self._credit_table(sets)
        plan = self.wiring.detect(table.credited)
        self._fit(plan)
        ports = self._credit_detect
        self._step(ports)
        if table.words is not None and compared(table.words, index):
            # The credit rows compared per entry and the clock edge in one call.
            credit_edge(self.nets, ports, table.words, index, plan, self.faults, self.block)
            if len(self.faults.nets):
                self._apply_faults()
            return
        if index.dtype.kind != "u":
            index = index.astype(np.uint64)
        pack_sets(self.nets, table.rows, table.starts, table.members, index)
        self._evaluate(plan)

    def _fit(self, plan: GatePlan) -> None:
        """Rows enough for a plan made after the backend (a query's, a detection's)."""
        if plan.rows > len(self.nets):
            grown = np.zeros((plan.rows, self.nets.shape[1]), dtype=np.uint64)
            grown[:len(self.nets)] = self.nets
            self.nets = grown

    def _credit_table(self, sets: np.ndarray) -> _CreditTable:
        """A slot's credit sets as the detection edge packs them (:class:`_CreditTable`);
        kept, as a run passes the same tables loop after loop."""
        key = (sets.shape, np.packbits(sets).tobytes())
        if key not in self._credit_words:
            if len(self._credit_words) > 64:
                self._credit_words.clear()
            self._credit_words[key] = _CreditTable.of(sets, self._credit_detect)
        return self._credit_words[key]

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        a, b, listen_a = np.asarray(a), np.asarray(b), np.asarray(listen_a, dtype=np.bool_)
        if self.trace is not None:
            self._traced_encounter(a, b, listen_a)
            return
        if len(self.wiring.plans["tx"].kind):      # (the flip-flops, in synthesized cells)
            self._evaluate(self.wiring.plans["tx"])
        plan = self.wiring.plans["encounter"]
        if len(self._heard) > 64:
            # Ports past a word: each cell's tx rows gathered from its partner's.
            self._step(self._heard)
            if self._limbs.shape != (self.cells, -(-len(self._tx) // 64)):
                self._limbs = np.empty((self.cells, -(-len(self._tx) // 64)), dtype=np.uint64)
            exchange_rows(self.nets, self.cells, self._tx, self._rx, self._heard[-2:], a, b,
                          listen_a, self._limbs)
            self._evaluate(plan)
            return
        # Every cell's tx bits as a word; its partner's, with rx_valid and listen above,
        # as its rx word; then the clock edge. When every cell but one at most meets (no
        # cell lost, every pair meeting: the default), rx_valid is that, so the words
        # carry listen only.
        everyone = 2 * len(a) >= self.cells - 1
        heard = self._heard_listen if everyone else self._heard
        words = exchange_words_of(self.cells, len(self._tx), len(heard))
        exchange = exchange_plan(a, b, listen_a, words.nbytes, len(self._tx), not everyone,
                                 words.paired)
        valid, alone = -1, -1
        if everyone:
            valid = int(self.wires["rx_valid"][0])
            if 2 * len(a) < self.cells:              # the one who met no one
                alone = self.cells * (self.cells - 1) // 2 - int(a.sum(dtype=np.int64)) \
                    - int(b.sum(dtype=np.int64))
        self._step(self._heard)
        exchange_edge(self.nets, Encounter(self._tx, heard, valid, alone), words, exchange,
                      plan, self.faults, self.block)
        if len(self.faults.nets):
            self._apply_faults()

    def tick(self) -> None:
        if self.compiled.timer:
            self._edge("tick", tick=1)

    def home(self, cells: np.ndarray, codes: np.ndarray) -> None:
        if not self.compiled.rerandomize:
            return
        cells = np.asarray(cells, dtype=np.int64)
        at = np.zeros((1, self.cells), dtype=bool)
        at[0, cells] = True
        rand = np.zeros((self.compiled.policy_bits, self.cells), dtype=bool)
        codes = np.asarray(codes, dtype=np.int64)
        for k, inter in enumerate(self.compiled.intersections):   # rand's bit 0 first
            for j in range(inter.bits):
                rand[inter.lsb + j, cells] = (codes[:, k] >> j) & 1 == 1
        self._edge("home", home=at, rand_policy=rand)

    def _traced_encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        tx_p = unpack(self.nets[self.wires["tx_policy"]], self.cells)
        tx_s = unpack(self.nets[self.wires["tx_success"]], self.cells)
        rx_p, rx_s = np.zeros_like(tx_p), np.zeros_like(tx_s)
        rx_p[:, a], rx_p[:, b] = tx_p[:, b], tx_p[:, a]
        rx_s[:, a], rx_s[:, b] = tx_s[:, b], tx_s[:, a]
        valid = np.zeros((1, self.cells), dtype=bool)
        valid[0, a] = valid[0, b] = True
        listen = np.zeros((1, self.cells), dtype=bool)
        listen[0, a], listen[0, b] = listen_a, ~listen_a
        self._edge("encounter", rx_valid=valid, rx_policy=rx_p, rx_success=rx_s,
                   listen=listen)

    def close(self) -> None:
        if self.trace is not None:
            self.trace.close()
