"""The ``gate`` backend: the synthesized netlist evaluated bit-parallel over all cells.

The netlist (Yosys JSON, as ``cellsynth compile`` writes it) is read into the
checked :class:`~cellsynth.hdl.Netlist` and compiled once into an evaluation plan:
its gates, already in evaluation order, as arrays of gate codes and net numbers
that a compiled kernel (:mod:`._kernels`) runs block by block over the lanes, on
several threads. Every net is a row of ⌈M/64⌉ uint64 words, 64 cells a word
(:mod:`._lanes`); flip-flops are rows too, and a clock edge copies every D row
into its Q row, block by block in the evaluation's own pass. Ports move between
integers per cell and rows in compiled code too (:mod:`._planes`: 64 cells a vector
operation), and an encounter reads every cell's ``tx`` bits as a word, hands each cell
its partner's as its ``rx`` word with ``rx_valid`` and ``listen`` above
(:mod:`._exchange`), and transposes them back into rows. Nothing here knows the cell's
rule: every output bit comes from evaluating gates.

Faults are manufacturing defects: a :class:`StuckAt` holds one net at 0 or 1
in a chosen set of cells; it is forced wherever the net is written (by its
gate, a load or a clock edge), so every gate downstream sees it. Flip-flop upsets
are the harness's ``p_flip``.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import INPUTS, Netlist, port_widths, read_netlist, synthesized_netlist

from ._errors import ScenarioError
from ._exchange import exchange_plan, exchange_rows, exchange_words_of
from ._kernels import (
    BLOCK_WORDS,
    GATE_CODES,
    ONES,
    compared,
    evaluate_any,
    evaluate_each,
    evaluate_repeatedly,
    pack_columns,
    pack_lookup,
    pack_values,
    pack_words,
    unpack_columns,
    unpack_values,
    zero_rows,
)
from ._lanes import pack, unpack, words_for
from ._state import StateLayout, States, state_dtype
from ._steps import credit_edge, exchange_edge, query
from ._vcd import CellTrace

__all__ = ["GateBackend", "StuckAt", "GatePlan", "gate_backend"]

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


#: Word operations each gate kind costs as in-place numpy operations on lane rows (MUX,
#: S ? B : A, as A ^ ((A ^ B) & S)): the benchmark's unit of work.
_WORD_OPS = {"NOT": 1, "AND": 1, "NAND": 2, "OR": 1, "NOR": 2, "XOR": 1, "XNOR": 2,
             "ANDNOT": 2, "ORNOT": 2, "MUX": 3}


@dataclass(frozen=True)
class GatePlan:
    """The netlist as arrays for the compiled kernel (:func:`~._kernels.evaluate`).

    ``gates`` holds, in evaluation order, each gate's code
    (:data:`~._kernels.GATE_CODES`), input nets a, b, s (0 where unused) and output
    net; ``fault_of`` each gate's row among the faulted nets (-1: none), so that a
    faulted net is forced right after its gate computes it. Given ``outputs``, the plan
    holds only their cone (:meth:`~cellsynth.hdl.Netlist.cone`): the gates that an
    evaluation for those nets needs.
    """

    flop_d: np.ndarray
    flop_q: np.ndarray
    #: Word operations per evaluation (the benchmark's unit of work), faults not counted.
    word_operations: int
    gates: tuple[np.ndarray, ...]
    fault_of: np.ndarray

    @classmethod
    def of(cls, netlist: Netlist, faulted: Sequence[int] = (),
           outputs: Iterable[int] | None = None) -> GatePlan:
        slot = {net: j for j, net in enumerate(faulted)}
        gates = (netlist.gates if outputs is None
                 else [netlist.gates[g] for g in netlist.cone(outputs)])
        rows = [(GATE_CODES[g.kind], *g.inputs, *(0,) * (3 - len(g.inputs)), g.output)
                for g in gates]
        table = np.array(rows, dtype=np.int64).reshape(len(gates), 5).T.copy()
        fault_of = np.array([slot.get(g.output, -1) for g in gates], dtype=np.int64)
        return cls(np.array([f.d for f in netlist.flops], dtype=np.int64),
                   np.array([f.q for f in netlist.flops], dtype=np.int64),
                   sum(_WORD_OPS[g.kind] for g in gates), tuple(table), fault_of)


@dataclass(frozen=True)
class _Wiring:
    """What a backend reads of its netlist, as index arrays made once (never written):
    the state's flip-flops (success then policy, the state word's bits), every named
    wire's nets, the registers', the port groups the protocol moves at once, and the
    evaluation plans."""

    state_nets: np.ndarray
    wires: dict[str, np.ndarray]
    registers: dict[str, np.ndarray]
    ids: dict[str, np.ndarray]
    plans: dict[str, GatePlan]
    #: Whether every tx net is a flip-flop's Q (or a constant): then the tx ports hold the
    #: current state after any clock edge, with no evaluation.
    tx_registered: bool

    @classmethod
    def of(cls, netlist: Netlist, faulted: tuple[int, ...]) -> _Wiring:
        w = {name: np.array(bits, dtype=np.int64) for name, bits in netlist.names.items()}
        # The port groups, their nets in order, bit 0 first.
        tx = np.concatenate([w["tx_policy"], w["tx_success"]])
        rx = np.concatenate([w["rx_policy"], w["rx_success"]])
        ids = {"tx": tx, "rx": rx, "heard": np.concatenate([rx, w["rx_valid"], w["listen"]]),
               "heard_listen": np.concatenate([rx, w["listen"]]),
               "credit_detect": np.concatenate([w["credit"], w["detect"]])}
        # The cones an evaluation needs: for the direction output, the tx ports, and
        # every flip-flop's D (a clock edge). Other nets are left as they were; only a
        # trace, which samples every output, evaluates all gates.
        every = GatePlan.of(netlist, faulted)
        plans = {"all": every, "direction": GatePlan.of(netlist, faulted, w["direction"]),
                 "tx": GatePlan.of(netlist, faulted, tx),
                 "state": GatePlan.of(netlist, faulted, every.flop_d)}
        return cls(np.array(netlist.registers["success"] + netlist.registers["policy"],
                            dtype=np.int64), w,
                   {name: np.array(netlist.registers[name], dtype=np.int64)
                    for name in ("policy", "success")}, ids, plans,
                   set(tx.tolist()) <= {f.q for f in netlist.flops} | {0, 1})


#: Per compiled maze (held weakly): its synthesized netlist and that netlist's fault-free
#: wiring. A run builds its backend anew, and working the wiring out took most of a
#: small run's start (a tenth of a millisecond); one look-up here also spares the
#: netlist cache's own hashing of the maze.
_SYNTHESIZED: weakref.WeakKeyDictionary[CompiledMaze, tuple[Netlist, _Wiring]] = (
    weakref.WeakKeyDictionary())


def gate_backend(netlist: Netlist | str | Path | None = None, *,
                 faults: Sequence[StuckAt] = (), trace: tuple[Path, Sequence[int]] | None = None):
    """A backend factory for :func:`~cellsynth.sim.simulate` bound to a netlist (a
    :class:`Netlist`, or a path to ``netlist.json``), faults and a VCD trace."""
    if isinstance(netlist, (str, Path)):
        netlist = read_netlist(netlist)

    def factory(compiled: CompiledMaze, cells: int) -> GateBackend:
        return GateBackend(compiled, cells, netlist, faults=faults, trace=trace)
    factory.name = "gate"  # type: ignore[attr-defined]
    return factory


class GateBackend:
    """M cells as one bit-parallel gate netlist (see the module docstring).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> gate = GateBackend(cm, 3)
    >>> gate.load(StateLayout(cm).from_words(np.array([0b01, 0b10, 0b00])))
    >>> gate.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> StateLayout(cm).words(gate.read()).tolist()
    [1, 0, 0]
    """

    name = "gate"
    #: Words per block of the compiled evaluation (a block's nets stay in cache; blocks run
    #: on several threads).
    block_words = BLOCK_WORDS

    def __init__(self, compiled: CompiledMaze, cells: int, netlist: Netlist | None = None, *,
                 faults: Sequence[StuckAt] = (), trace: tuple[Path, Sequence[int]] | None = None
                 ) -> None:
        self.compiled, self.cells = compiled, cells
        self.layout = StateLayout(compiled)
        self._faults(faults)
        faulted = tuple(self.fault_nets.tolist())
        known = _SYNTHESIZED.get(compiled) if netlist is None and not faulted else None
        if known is not None:
            self.netlist, wiring = known
        else:
            self.netlist = synthesized_netlist(compiled) if netlist is None else netlist
            self._check_ports()
            wiring = _Wiring.of(self.netlist, faulted)
            if netlist is None and not faulted:
                _SYNTHESIZED[compiled] = (self.netlist, wiring)
        self.nets = np.zeros((self.netlist.nets, words_for(cells)), dtype=np.uint64)
        self.nets[1] = ONES
        self._written: list[np.ndarray] = []      # input rows that may be set
        self.state_nets, self.wires, self.registers = (wiring.state_nets, wiring.wires,
                                                       wiring.registers)
        self._ids, self._plans, self.plan = wiring.ids, wiring.plans, wiring.plans["all"]
        self._tx_registered = wiring.tx_registered
        self.trace = None if trace is None else CellTrace(trace[0], compiled, trace[1])
        self._credit_cache: dict[tuple, np.ndarray] = {}
        self._ones_of: dict[tuple[str, int], np.ndarray] = {}
        # A query's plan and faults as every query passes them (gathered anew: half its cost).
        plan = self._plans["direction"]
        self._query_plan = (*plan.gates, self.fault_nets, plan.fault_of, self.fault_clear,
                            self.fault_set)
        self._direction_dtype = state_dtype(max(1, len(self.wires["direction"])))

    def _check_ports(self) -> None:
        n, cm = self.netlist, self.compiled
        for name, width in port_widths(cm).items():
            if len(n.names.get(name, ())) != width:
                raise ScenarioError(f"The netlist's {name!r} is {len(n.names.get(name, ()))} "
                                    f"bits wide; maze {cm.maze.name!r} needs {width}")

    def _faults(self, faults: Sequence[StuckAt]) -> None:
        masks: dict[int, list[np.ndarray]] = {}
        for fault in faults:
            lanes = pack(np.asarray(fault.cells, dtype=bool)[None, :], self.cells)[0]
            pair = masks.setdefault(fault.net, [np.zeros_like(lanes), np.zeros_like(lanes)])
            pair[fault.value] |= lanes
        nets, W = sorted(masks), words_for(self.cells)
        self.fault_nets = np.array(nets, dtype=np.int64)
        # Per faulted net, lanes to clear (stuck at either value) and lanes to set (at 1).
        self.fault_clear = np.array([~(masks[n][0] | masks[n][1]) for n in nets],
                                    dtype=np.uint64).reshape(-1, W)
        self.fault_set = np.array([masks[n][1] for n in nets], dtype=np.uint64).reshape(-1, W)

    def _apply_faults(self) -> None:
        """Force every faulted net (after writes that bypass the gates: loads, clock edges)."""
        if len(self.fault_nets):
            self.nets[self.fault_nets] &= self.fault_clear
            self.nets[self.fault_nets] |= self.fault_set

    # -- evaluation -------------------------------------------------------------

    def _drive(self, **ports: np.ndarray | int) -> None:
        """Set input ports: an int drives every cell alike, a (bits, M) bool array per cell;
        every port not named is driven to 0 (those written since the last drive: clearing
        them all would cost a row each)."""
        zero_rows(self.nets, self._take_written())
        for name, value in ports.items():
            nets = self.wires.get(name) if name in self.netlist.inputs else None
            if nets is None or not len(nets):
                continue
            if isinstance(value, (int, np.integer)):
                ones = self._ones(name, int(value))
                if len(ones):
                    self._written.append(ones)
                    self.nets[ones] = ONES
            else:
                self._written.append(nets)
                self.nets[nets] = pack(value, self.cells)

    def _ones(self, name: str, value: int) -> np.ndarray:
        """The nets of port ``name`` that are 1 when it carries ``value`` (remembered per
        backend: a loop drives the same few values)."""
        key = (name, value)
        if key not in self._ones_of:
            nets = self.wires[name]
            self._ones_of[key] = nets[((value >> np.arange(len(nets))) & 1) == 1]
        return self._ones_of[key]

    def _take_written(self) -> np.ndarray:
        """The input rows written since the last drive, as one array, to be cleared now."""
        written, self._written = self._written, []
        if len(written) < 2:
            return written[0] if written else _NONE
        return np.concatenate(written)

    def _input(self, nets: np.ndarray) -> np.ndarray:
        """``nets``, input rows about to be written outside :meth:`_drive` (the next drive
        clears them)."""
        self._written.append(nets)
        return nets

    def _evaluate(self, cone: str = "all", clock: bool = False) -> None:
        """Evaluate the gates of ``cone`` (``all``, or the cone of ``direction``, ``tx`` or
        the ``state``'s D nets); with ``clock``, then a clock edge (without faults, in the
        same pass, block by block)."""
        plan = self._plans[cone]
        kind, a, b, s, y = plan.gates
        fused = clock and not len(self.fault_nets)
        d, q = (plan.flop_d, plan.flop_q) if fused else (_NONE, _NONE)
        evaluate_any(self.nets, kind, a, b, s, y, self.fault_nets, plan.fault_of,
                     self.fault_clear, self.fault_set, d, q, self.block_words)
        if clock and not fused:
            self._clock()

    def _clock(self) -> None:
        self.nets[self.plan.flop_q] = self.nets[self.plan.flop_d]
        self._apply_faults()

    def _port(self, name: str) -> np.ndarray:
        """An output or register as integers per cell."""
        if len(self.wires[name]) <= 64:
            out = np.empty(self.cells, dtype=state_dtype(max(1, len(self.wires[name]))))
            unpack_values(self.nets, self.wires[name], out)
            return out
        bits = unpack(self.nets[self.wires[name]], self.cells)
        weights = (1 << np.arange(len(bits), dtype=np.int64))[:, None]
        return (bits * weights).sum(axis=0)

    def _edge(self, **ports) -> None:
        self._drive(**ports)
        if self.trace is None:
            self._evaluate("state", clock=True)
            return
        self._evaluate()
        outputs = {n: self._port(n)[self.trace.cells] for n in ("direction", "tx_policy",
                                                                 "tx_success")}
        self._clock()
        self._sample(self.trace, ports, outputs)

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

    def time_evaluations(self, repeats: int) -> float:
        """Seconds for ``repeats`` evaluations of every gate over all the lanes, block by
        block as the backend evaluates, looped in compiled code on one thread (no ports, no
        clock, no faults): the benchmark's kernel figure."""
        kind, a, b, s, y = self.plan.gates
        evaluate_repeatedly(self.nets, kind, a, b, s, y, 1, self.block_words)
        start = time.perf_counter()
        evaluate_repeatedly(self.nets, kind, a, b, s, y, repeats, self.block_words)
        return time.perf_counter() - start

    def time_block_evaluations(self, repeats: int, copies: int) -> float:
        """Seconds for ``repeats`` evaluations of every gate over each of ``copies`` copies
        of the first block of lanes, each copy on a thread of its own at once (numba's
        threads permitting; no ports, no clock, no faults): with the block in each core's
        cache, the benchmark's measure of how the cores scale."""
        kind, a, b, s, y = self.plan.gates
        block = np.ascontiguousarray(self.nets[:, :self.block_words])
        nets = np.stack([block] * copies)
        evaluate_each(nets, kind, a, b, s, y, 1)
        start = time.perf_counter()
        evaluate_each(nets, kind, a, b, s, y, repeats)
        return time.perf_counter() - start

    def step(self, lanes: dict[str, np.ndarray]) -> None:
        """One clock edge with inputs given as ready lane words, (bits, W) per port
        (the benchmark's path: no packing, no tracing; every gate evaluated, outputs
        too, as the simulators it is compared with do)."""
        for name, words in lanes.items():
            self.nets[self._input(self.wires[name])] = words
        self._evaluate("all", clock=True)

    # -- the backend protocol -----------------------------------------------------

    def initialize(self, states: States) -> None:
        # Through the ports, as hardware starts a cell (docs/cell.md): reset; an encounter
        # with a partner claiming success on every field, listening, so the whole policy
        # word is taken (invalid codes too); a detect pulse with the success bits as credit.
        states = self.layout.coerce(states)
        M = self.cells
        self._edge(rst=1)
        if self.trace is not None:
            self.meet(States(states.fields, np.ones_like(states.success)),
                      np.ones(M, dtype=bool))
            self._edge(detect=np.ones((1, M), dtype=bool), credit=states.success[:, ::-1].T)
            return
        # The same two edges with the per-cell ports packed in compiled code, from the
        # state words (past 64 bits, their limbs): the policy word above the success bits,
        # which are the credit's.
        if self.layout.B <= 64:
            state = self.layout.words(states, state_dtype(self.layout.B))
            policy = state >> state.dtype.type(self.layout.S)
        else:
            state = self.layout.limbs(states)
            policy = self.layout.policy_limbs(state)
        self._drive(rx_valid=1, listen=1)
        self.nets[self._input(self.wires["rx_success"])] = ONES
        pack_words(self.nets, self._input(self.wires["rx_policy"]), policy)
        self._evaluate("state", clock=True)
        self._drive(detect=1)
        pack_words(self.nets, self._input(self.wires["credit"]), state)   # its low S bits
        self._evaluate("state", clock=True)

    def meet(self, partner: States, listen: np.ndarray) -> None:
        """One clock edge on which every cell meets the partner state in its row of
        ``partner`` (``rx_valid`` = 1), with ``listen``: how a programmer starts a cell,
        and how count space tabulates encounters."""
        partner = self.layout.coerce(partner)
        pw = self.compiled.policy_bits
        self._edge(rx_valid=np.ones((1, self.cells), dtype=bool),
                   listen=np.asarray(listen, dtype=bool)[None, :],
                   rx_policy=self.layout.bits(partner)[:, :pw][:, ::-1].T,   # LSB first
                   rx_success=partner.success[:, ::-1].T)

    def load(self, states: States) -> None:
        states = self.layout.coerce(states)
        # The state word's bits, least significant first, are the success then the policy
        # register's flip-flops (as :meth:`words` reads them): a pass each 64.
        pack_words(self.nets, self.state_nets,
                   self.layout.words(states, state_dtype(self.layout.B))
                   if self.layout.B <= 64 else self.layout.limbs(states))
        self._apply_faults()

    def read(self) -> States:
        # Every field from its own rows and every success bit, each in one compiled pass
        # block by block (any B): per field over the whole ensemble, each field's column
        # write passed all of the states (on a maze of 40 intersections, 10 times slower).
        states = self.layout.empty(self.cells)
        policy, inters = self.registers["policy"], self.compiled.intersections
        fields = np.concatenate([policy[i.lsb:i.lsb + i.bits] for i in inters]
                                or [_NONE]).astype(np.int64)
        unpack_columns(self.nets, fields, np.cumsum([0] + [i.bits for i in inters]),
                       states.fields)
        unpack_columns(self.nets, self.registers["success"][::-1].astype(np.int64),
                       np.arange(self.layout.S + 1), states.success.view(np.uint8))
        return states    # (success flip-flop j is column S − 1 − j)

    def words(self) -> np.ndarray:
        # The state word's bits, least significant first, are the success then the policy
        # register's flip-flops: one pass over their rows.
        out = np.empty(self.cells, dtype=state_dtype(self.layout.B))
        unpack_values(self.nets, self.state_nets, out)
        return out

    def decay(self, clear: np.ndarray) -> None:
        clear = np.asarray(clear, dtype=bool)
        success = self.registers["success"]          # bit j is success column S − 1 − j
        if clear.shape[0] == 1:                      # every cell alike: an AND per row
            zero_rows(self.nets, success[::-1][clear[0]])
        else:
            masks = np.zeros((len(success), self.nets.shape[1]), dtype=np.uint64)
            pack_columns(masks, np.arange(len(success))[::-1].copy(), clear)
            self.nets[success] &= ~masks
        self._apply_faults()

    def direction(self, region: np.ndarray | int) -> np.ndarray:
        port = self.wires["direction"]
        if isinstance(region, (int, np.integer)) and len(port) <= 64:
            # The drive, the direction cone and the port's rows in one compiled call.
            ones = self._ones("region", int(region)) if "region" in self.wires else _NONE
            clear = self._take_written()
            self._written.append(ones)
            out = np.empty(self.cells, dtype=self._direction_dtype)
            query(self.nets, clear, ones, *self._query_plan, self.block_words, port, out)
            return out
        if isinstance(region, (int, np.integer)):          # (a direction port past a word)
            self._drive(region=int(region))
        else:
            self._drive()
            pack_values(self.nets, self._input(self.wires["region"]),
                        np.asarray(region, dtype=np.int64))
        self._evaluate("direction")
        return self._port("direction")

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        credit, sets = np.asarray(credit), np.asarray(sets, dtype=bool)
        S = self.layout.S
        if self.trace is not None:
            # The credit port's bit j is success bit j: intersection I − j (docs/cell.md).
            rows = sets[credit]
            self._edge(detect=np.any(rows, axis=1)[None, :], credit=rows[:, ::-1].T)
            return
        ports = self._ids["credit_detect"]
        table = self._credit_words(sets) if S <= 62 else None
        index = np.ascontiguousarray(credit)
        if table is not None and compared(table, index):
            # The drive, the credit rows compared per entry and the clock edge in one call.
            clear = self._take_written()
            self._written.append(ports)
            plan, d, q = self._edge_plan()
            credit_edge(self.nets, clear, ports, table, index, *plan.gates, self.fault_nets,
                        plan.fault_of, self.fault_clear, self.fault_set, d, q,
                        self.block_words)
            if not len(d):
                self._clock()
            return
        self._drive()
        if table is not None:
            # Each set as the credit port's value with detect above it, looked up per cell
            # while the values are transposed into rows.
            pack_lookup(self.nets, self._input(ports), table, index)
        else:
            rows = sets[credit]
            pack_columns(self.nets, self._input(ports)[:S][::-1].copy(), rows)
            self.nets[ports[S]] = np.bitwise_or.reduce(self.nets[ports[:S]], axis=0)
        self._evaluate("state", clock=True)

    def _credit_words(self, sets: np.ndarray) -> np.ndarray:
        """Each credit set (a row of ``sets``) as the credit port's value with ``detect``
        above it; remembered, as a run passes the same sets loop after loop."""
        key = (sets.shape, sets.tobytes())
        if key not in self._credit_cache:
            S = self.layout.S
            words = (sets.astype(np.uint64) << np.arange(S - 1, -1, -1, dtype=np.uint64)).sum(
                axis=1, dtype=np.uint64)
            words |= (words != 0).astype(np.uint64) << np.uint64(S)
            if len(self._credit_cache) > 64:
                self._credit_cache.clear()
            self._credit_cache[key] = words.astype(state_dtype(S + 1))
        return self._credit_cache[key]

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        a, b, listen_a = np.asarray(a), np.asarray(b), np.asarray(listen_a, dtype=np.bool_)
        if self.trace is None and len(self._ids["heard"]) <= 64:
            self._exchange_edge(a, b, listen_a)
            return
        if self.trace is None:
            self._drive()
            if not self._tx_registered:       # else the tx rows are the flip-flops' own
                self._evaluate("tx")
            self._exchange(a, b, listen_a)
            self._evaluate("state", clock=True)
            return
        self._drive()
        self._evaluate()
        tx_p = unpack(self.nets[self.wires["tx_policy"]], self.cells)
        tx_s = unpack(self.nets[self.wires["tx_success"]], self.cells)
        rx_p, rx_s = np.zeros_like(tx_p), np.zeros_like(tx_s)
        rx_p[:, a], rx_p[:, b] = tx_p[:, b], tx_p[:, a]
        rx_s[:, a], rx_s[:, b] = tx_s[:, b], tx_s[:, a]
        valid = np.zeros((1, self.cells), dtype=bool)
        valid[0, a] = valid[0, b] = True
        listen = np.zeros((1, self.cells), dtype=bool)
        listen[0, a], listen[0, b] = listen_a, ~listen_a
        self._edge(rx_valid=valid, rx_policy=rx_p, rx_success=rx_s, listen=listen)

    def _edge_plan(self) -> tuple[GatePlan, np.ndarray, np.ndarray]:
        """The clock edge's plan, and the flip-flops its evaluation copies (none with
        faults: :meth:`_clock` then copies and forces them)."""
        plan = self._plans["state"]
        if len(self.fault_nets):
            return plan, _NONE, _NONE
        return plan, plan.flop_d, plan.flop_q

    def _exchange_edge(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        """An encounter of ports up to a word: every cell's tx bits as a word; its
        partner's, with rx_valid and listen above, as its rx word, packed into the rx rows
        and the two flags'; then the clock edge. Where both fit in half a word, a cell's
        two are one paired word (:func:`~._exchange.exchange_paired`). When every cell but
        one at most meets (no cell lost, every pair meeting: the default), rx_valid is
        that, so the words carry listen only: a bit fewer, often a byte a cell where two
        would be."""
        tx, heard = self._ids["tx"], self._ids["heard"]
        clear = self._take_written()
        if not self._tx_registered:           # else the tx rows are the flip-flops' own
            zero_rows(self.nets, clear)
            clear = _NONE
            self._evaluate("tx")
        everyone = 2 * len(a) >= self.cells - 1
        words = exchange_words_of(self.cells, len(tx), len(heard) - everyone)
        exchange = exchange_plan(a, b, listen_a, words.nbytes, len(tx), not everyone,
                                 words.paired)
        valid, alone = -1, -1
        if everyone:
            heard, valid = self._ids["heard_listen"], int(self.wires["rx_valid"][0])
            self._written.append(self.wires["rx_valid"])
            if 2 * len(a) < self.cells:              # the one who met no one
                alone = self.cells * (self.cells - 1) // 2 - int(a.sum(dtype=np.int64)) \
                    - int(b.sum(dtype=np.int64))
        self._written.append(heard)
        plan, d, q = self._edge_plan()
        exchange_edge(self.nets, clear, tx, heard, valid, alone, *words, *exchange,
                      *plan.gates, self.fault_nets, plan.fault_of,
                      self.fault_clear, self.fault_set, d, q, self.block_words)
        if not len(d):
            self._clock()

    def _exchange(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        """Every met cell's rx ports from its partner's tx ports, with rx_valid and listen,
        for ports wider than a word."""
        heard = self._input(self._ids["heard"])
        exchange_rows(self.nets, self.cells, self._ids["tx"], self._ids["rx"], heard[-2:], a,
                      b, listen_a)

    def close(self) -> None:
        if self.trace is not None:
            self.trace.close()
