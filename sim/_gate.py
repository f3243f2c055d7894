"""The ``gate`` backend: the synthesized netlist evaluated bit-parallel over all cells.

The netlist (Yosys JSON, as ``cellsynth compile`` writes it) is read into the
compiler's checked :class:`~cellsynth.compiler._netlist.Netlist` and
compiled once into an evaluation plan: its gates, already in evaluation
order, are grouped by (logic level, gate type) so that one numpy operation
evaluates a whole group. Every net is a row of ⌈M/64⌉ uint64 words, 64 cells
a word (:mod:`._lanes`); flip-flops are rows too, and a clock edge copies
every D row into its Q row at once. Nothing here knows the cell's rule: every
output bit comes from evaluating gates.

Faults are manufacturing defects: a :class:`StuckAt` holds one net at 0 or 1
in a chosen set of cells; it is applied wherever the net is driven, so every
gate downstream sees it. Flip-flop upsets are the harness's ``p_flip``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from cellsynth.compiler import CompiledMaze, ScenarioError
from cellsynth.compiler._netlist import Netlist, parse_netlist

from ._lanes import pack, unpack, words_for
from ._vcd import CellTrace

__all__ = ["GateBackend", "StuckAt", "GatePlan", "gate_backend", "synthesized_netlist"]

_ONES = np.uint64(0xFFFF_FFFF_FFFF_FFFF)


@dataclass(frozen=True)
class StuckAt:
    """Net ``net`` of the netlist stuck at ``value`` (0 or 1) in the cells of ``cells``."""

    net: int
    value: int
    cells: np.ndarray

    def __post_init__(self) -> None:
        if self.value not in (0, 1):
            raise ScenarioError(f"A stuck-at fault holds 0 or 1, not {self.value!r}")


@dataclass(frozen=True)
class GatePlan:
    """Gates grouped for vectorized evaluation: (kind, outputs, inputs…) per group."""

    groups: tuple[tuple[str, np.ndarray, tuple[np.ndarray, ...]], ...]
    flop_d: np.ndarray
    flop_q: np.ndarray

    @classmethod
    def of(cls, netlist: Netlist) -> "GatePlan":
        buckets: dict[tuple[int, str], list] = {}
        for gate, level in zip(netlist.gates, netlist.levels):
            buckets.setdefault((level, gate.kind), []).append(gate)
        groups = []
        for (_, kind), gates in sorted(buckets.items()):
            outs = np.array([g.output for g in gates])
            ins = tuple(np.array([g.inputs[i] for g in gates]) for i in range(len(gates[0].inputs)))
            groups.append((kind, outs, ins))
        return cls(tuple(groups), np.array([f.d for f in netlist.flops], dtype=np.int64),
                   np.array([f.q for f in netlist.flops], dtype=np.int64))


def _gate(kind: str, x: tuple[np.ndarray, ...]) -> np.ndarray:
    a = x[0]
    if kind == "NOT":
        return ~a
    b = x[1]
    if kind == "AND":
        return a & b
    if kind == "NAND":
        return ~(a & b)
    if kind == "OR":
        return a | b
    if kind == "NOR":
        return ~(a | b)
    if kind == "XOR":
        return a ^ b
    if kind == "XNOR":
        return ~(a ^ b)
    if kind == "ANDNOT":
        return a & ~b
    if kind == "ORNOT":
        return a | ~b
    return (a & ~x[2]) | (b & x[2])   # MUX: S ? B : A


@functools.lru_cache(maxsize=16)
def synthesized_netlist(compiled: CompiledMaze) -> Netlist:
    """The proved gate netlist of ``compiled``'s cell (synthesized once per maze)."""
    from cellsynth.compiler._build import build_cell

    return build_cell(compiled).netlist


def gate_backend(netlist: Netlist | str | Path | None = None, *,
                 faults: Sequence[StuckAt] = (), trace: tuple[Path, Sequence[int]] | None = None):
    """A backend factory for :func:`~cellsynth.sim.simulate` bound to a netlist (a
    :class:`Netlist`, or a path to ``netlist.json``), faults and a VCD trace."""
    if isinstance(netlist, (str, Path)):
        try:
            netlist = parse_netlist(Path(netlist).read_text())
        except OSError as error:
            raise ScenarioError(f"Cannot read netlist {str(netlist)!r}: {error.strerror}") from None

    def factory(compiled: CompiledMaze, cells: int) -> "GateBackend":
        return GateBackend(compiled, cells, netlist, faults=faults, trace=trace)
    factory.name = "gate"  # type: ignore[attr-defined]
    return factory


class GateBackend:
    """M cells as one bit-parallel gate netlist (see the module docstring).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> gate = GateBackend(compile_maze(load_maze("two-path")), 3)
    >>> gate.load(np.array([0b01, 0b10, 0b00], dtype=np.uint8))
    >>> gate.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> gate.read().tolist()
    [1, 0, 0]
    """

    name = "gate"

    def __init__(self, compiled: CompiledMaze, cells: int, netlist: Netlist | None = None, *,
                 faults: Sequence[StuckAt] = (), trace: tuple[Path, Sequence[int]] | None = None
                 ) -> None:
        self.compiled, self.cells = compiled, cells
        self.netlist = synthesized_netlist(compiled) if netlist is None else netlist
        self._check_ports()
        self.plan = GatePlan.of(self.netlist)
        self.nets = np.zeros((self.netlist.nets, words_for(cells)), dtype=np.uint64)
        self.nets[1] = _ONES
        self.state_nets = np.array(self.netlist.registers["success"]
                                   + self.netlist.registers["policy"], dtype=np.int64)
        self._faults(faults)
        self.trace = None if trace is None else CellTrace(trace[0], compiled, trace[1])

    def _check_ports(self) -> None:
        n, cm = self.netlist, self.compiled
        want = {"policy": cm.policy_bits, "success": cm.I, "rx_policy": cm.policy_bits,
                "region": cm.region_bits, "direction": cm.direction_bits}
        for name, width in want.items():
            if len(n.names.get(name, ())) != width:
                raise ScenarioError(f"The netlist's {name!r} is {len(n.names.get(name, ()))} "
                                    f"bits wide; maze {cm.maze.name!r} needs {width}")

    def _faults(self, faults: Sequence[StuckAt]) -> None:
        masks: dict[int, list[np.ndarray]] = {}
        for fault in faults:
            lanes = pack(np.asarray(fault.cells, dtype=bool)[None, :], self.cells)[0]
            pair = masks.setdefault(fault.net, [np.zeros_like(lanes), np.zeros_like(lanes)])
            pair[fault.value] |= lanes
        self.fault_nets = np.array(sorted(masks), dtype=np.int64)
        self.fault_clear = np.array([~(masks[n][0] | masks[n][1]) for n in sorted(masks)])
        self.fault_set = np.array([masks[n][1] for n in sorted(masks)])
        # Per evaluation group, which faulted nets it drives (applied right after it).
        self.group_faults = [np.flatnonzero(np.isin(self.fault_nets, outs))
                             for _, outs, _ in self.plan.groups]

    def _apply_faults(self, which: np.ndarray | None = None) -> None:
        if len(self.fault_nets) == 0:
            return
        idx = np.arange(len(self.fault_nets)) if which is None else which
        if len(idx):
            nets = self.fault_nets[idx]
            self.nets[nets] = (self.nets[nets] & self.fault_clear[idx]) | self.fault_set[idx]

    # -- evaluation -------------------------------------------------------------

    def _drive(self, **ports: np.ndarray | int) -> None:
        """Set input ports: an int drives every cell alike, a (bits, M) bool array per cell."""
        for name in ("region", "detect", "rx_valid", "rx_policy", "rx_success", "listen",
                     "rst", "clk"):
            nets = np.array(self.netlist.inputs.get(name, ()), dtype=np.int64)
            if not len(nets):
                continue
            value = ports.get(name, 0)
            if isinstance(value, (int, np.integer)):
                self.nets[nets] = np.where(((int(value) >> np.arange(len(nets))) & 1)[:, None]
                                           .astype(bool), _ONES, np.uint64(0))
            else:
                self.nets[nets] = pack(value, self.cells)

    def _evaluate(self) -> None:
        self._apply_faults()
        nets = self.nets
        for (kind, outs, ins), faulted in zip(self.plan.groups, self.group_faults):
            nets[outs] = _gate(kind, tuple(nets[i] for i in ins))
            if len(faulted):
                self._apply_faults(faulted)

    def _clock(self) -> None:
        self.nets[self.plan.flop_q] = self.nets[self.plan.flop_d]
        self._apply_faults()

    def _port(self, name: str) -> np.ndarray:
        """An output or register as integers per cell."""
        bits = unpack(self.nets[list(self.netlist.names[name])], self.cells)
        weights = (1 << np.arange(len(bits), dtype=np.int64))[:, None]
        return (bits * weights).sum(axis=0)

    def _edge(self, **ports) -> None:
        self._drive(**ports)
        self._evaluate()
        outputs = None
        if self.trace is not None:
            outputs = {n: self._port(n)[self.trace.cells] for n in ("direction", "tx_policy",
                                                                     "tx_success")}
        self._clock()
        if self.trace is not None:
            self._sample(ports, outputs)

    def _sample(self, ports: dict, outputs: dict) -> None:
        cells = self.trace.cells
        values = dict(outputs)
        for name in ("region", "detect", "rx_valid", "rx_policy", "rx_success", "listen"):
            value = ports.get(name, 0)
            if isinstance(value, (int, np.integer)):
                values[name] = np.full(len(cells), int(value))
            else:
                weights = (1 << np.arange(value.shape[0], dtype=np.int64))[:, None]
                values[name] = (value[:, cells] * weights).sum(axis=0)
        values["policy"], values["success"] = (self._port("policy")[cells],
                                               self._port("success")[cells])
        self.trace.sample(values)

    # -- the backend protocol -----------------------------------------------------

    def load(self, states: np.ndarray) -> None:
        states = np.asarray(states, dtype=np.uint64)
        bits = ((states[None, :] >> np.arange(self.compiled.B, dtype=np.uint64)[:, None]) & 1)
        self.nets[self.state_nets] = pack(bits.astype(bool), self.cells)
        self._apply_faults()

    def read(self) -> np.ndarray:
        bits = unpack(self.nets[self.state_nets], self.cells).astype(np.uint64)
        return (bits << np.arange(self.compiled.B, dtype=np.uint64)[:, None]).sum(
            axis=0, dtype=np.uint64)

    def directions(self) -> np.ndarray:
        out = np.empty((self.compiled.I, self.cells), dtype=np.int64)
        for k in range(1, self.compiled.I + 1):
            self._drive(region=k)
            self._evaluate()
            out[k - 1] = self._port("direction")
        return out

    def detect(self, hits: np.ndarray) -> None:
        for k in range(1, self.compiled.I + 1):
            self._edge(region=k, detect=hits[:, k - 1][None, :])

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        self._drive()
        self._evaluate()
        tx_p = unpack(self.nets[list(self.netlist.outputs["tx_policy"])], self.cells)
        tx_s = unpack(self.nets[list(self.netlist.outputs["tx_success"])], self.cells)
        rx_p, rx_s = np.zeros_like(tx_p), np.zeros_like(tx_s)
        rx_p[:, a], rx_p[:, b] = tx_p[:, b], tx_p[:, a]
        rx_s[:, a], rx_s[:, b] = tx_s[:, b], tx_s[:, a]
        valid = np.zeros((1, self.cells), dtype=bool)
        valid[0, a] = valid[0, b] = True
        listen = np.zeros((1, self.cells), dtype=bool)
        listen[0, a], listen[0, b] = listen_a, ~np.asarray(listen_a, dtype=bool)
        self._edge(rx_valid=valid, rx_policy=rx_p, rx_success=rx_s, listen=listen)

    def close(self) -> None:
        if self.trace is not None:
            self.trace.close()
