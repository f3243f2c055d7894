"""What a gate backend reads of its netlist, worked out once per netlist and faults: the
nets of every port and register, and each protocol step's plan (:mod:`._plans`)."""

from __future__ import annotations

import weakref
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import Netlist, synthesized_netlist

from ._plans import WORD_OPS, GatePlan, plan_of, specialized
from ._rows import packed

__all__ = ["Wiring", "wiring_for", "clear_wiring_cache", "STEP_INPUTS"]

#: The inputs each protocol step drives; every other input is 0 throughout the step (the
#: reset edge holds ``rst`` at 1).
STEP_INPUTS = {
    "direction": ("region",),
    "detect": ("detect", "credit"),
    "encounter": ("rx_valid", "rx_policy", "rx_success", "listen"),
    "reset": (),
    "tx": (),
    "tick": ("tick",),
    "home": ("home", "rand_policy"),
}


@dataclass(frozen=True)
class Wiring:
    """A netlist as the gate backend uses it.

    ``state_nets`` the state word's flip-flops, least significant bit first (success then
    policy); ``wires`` every port's and register's nets, bit 0 first; ``plans`` each step's
    plan (:data:`STEP_INPUTS`; ``all``: every gate and flip-flop, for traces, where each net
    keeps a row); ``direction_nets`` where the direction output is after the ``direction``
    plan, and ``tx_nets`` where the tx ports are after the ``tx`` plan (the flip-flops
    themselves in every synthesized cell, so that plan is then empty); ``faulted`` the
    faulted nets, each mapped to its row among them; ``rows`` the rows of lanes a backend
    holds.

    Where nets are **packed** (:mod:`._rows`; never with faults), each of those names a row
    of lanes rather than a net: the constants rows 0 and 1, the state's flip-flops rows 2
    to B + 1 in the state word's order (so that the state's bit planes are one slice of
    the lanes), then each step's input ports on rows that every step shares (a step
    drives its own before its plan reads them), then the rows the plans' other nets
    share. Otherwise row n is net n.
    """

    netlist: Netlist
    faulted: dict[int, int]
    state_nets: np.ndarray
    wires: dict[str, np.ndarray]
    plans: dict[str, GatePlan]
    direction_nets: np.ndarray
    tx_nets: np.ndarray
    rows: int
    _layout: dict[str, dict[int, int]] | None = None
    _first: int = 0
    _queries: dict[int, tuple[GatePlan, np.ndarray]] = field(default_factory=dict)
    _direction_cone: tuple[int, ...] = ()
    _detects: dict[bytes, GatePlan] = field(default_factory=dict)

    @property
    def is_packed(self) -> bool:
        return self._layout is not None

    def detect(self, credited: np.ndarray) -> GatePlan:
        """The plan of a detection edge whose credit sets hold only the success columns
        ``credited`` ((S,) bool, column 0 the most significant): the other credit bits held
        at 0 too, so that only those success bits' flip-flops are evaluated and copied
        (made when first asked)."""
        key = np.packbits(credited).tobytes()
        if key not in self._detects:
            credit = self.netlist.inputs["credit"]       # bit j is success column S − 1 − j
            held = _held(self.netlist, STEP_INPUTS["detect"], rst=0)
            held.update({credit[j]: 0 for j in range(len(credit))
                         if not credited[len(credit) - 1 - j]})
            plan, _ = specialized(self.netlist, held, (), flops=True, faulted=self.faulted)
            self._detects[key], _ = self._onto_rows("detect", plan, ())
        return self._detects[key]

    @property
    def word_operations(self) -> int:
        """Word operations of one evaluation of every gate (a bench's unit of work)."""
        return sum(WORD_OPS[g.kind] for g in self.netlist.gates)

    @classmethod
    def of(cls, netlist: Netlist, faulted: tuple[int, ...] = (), packed: bool = False
           ) -> Wiring:
        """The wiring of ``netlist`` with nets ``faulted``, its nets ``packed`` onto shared
        rows where asked and there are no faults (a flip-flop's clear as its clock edge
        samples it: :meth:`~cellsynth.hdl.Netlist.clocked`)."""
        netlist = netlist.clocked()
        rows = {net: j for j, net in enumerate(faulted)}
        wires = {name: np.array(bits, dtype=np.int64) for name, bits in netlist.names.items()}
        plans = {"all": plan_of(((g.kind, g.inputs, g.output) for g in netlist.gates),
                                ((f.d, f.q) for f in netlist.flops), rows)}
        tx = netlist.outputs["tx_policy"] + netlist.outputs["tx_success"]
        outputs = {"direction": netlist.outputs["direction"], "tx": tx}
        resolved: dict[str, dict[int, int]] = {}
        for step, driven in _steps(netlist):
            held = _held(netlist, driven, rst=1 if step == "reset" else 0)
            plans[step], resolved[step] = specialized(
                netlist, held, outputs.get(step, ()), flops=step not in outputs, faulted=rows)
        state = np.array(netlist.registers["success"] + netlist.registers["policy"],
                         dtype=np.int64)
        direction, tx_nets = (np.array([resolved[step][n] for n in nets], dtype=np.int64)
                              for step, nets in outputs.items())
        cone = netlist.cone(netlist.outputs["direction"])
        wiring = cls(netlist, rows, state, wires, plans, direction, tx_nets, netlist.nets,
                     _direction_cone=cone)
        return wiring._packed() if packed and not faulted else wiring

    def _packed(self) -> Wiring:
        """This wiring with its nets packed onto rows (see the class docstring)."""
        n = self.netlist
        fixed = {0: 0, 1: 1}
        for net in (*self.state_nets, *(f.q for f in n.flops)):
            fixed.setdefault(int(net), len(fixed))
        layout, width = {}, 0
        for step, driven in _steps(n):
            nets = [net for name in driven for net in n.inputs[name]]
            layout[step] = {**fixed, **{net: len(fixed) + k for k, net in enumerate(nets)}}
            width = max(width, len(nets))
        wiring = replace(self, _layout=layout, _first=len(fixed) + width,
                         state_nets=np.arange(2, 2 + len(self.state_nets), dtype=np.int64))
        plans, where = {}, {}
        for step, _ in _steps(n):
            keep = {"direction": self.direction_nets, "tx": self.tx_nets}.get(step, ())
            plans[step], where[step] = wiring._onto_rows(step, self.plans[step], keep)
        wires = {name: np.array([layout[step][net] for net in n.inputs[name]], dtype=np.int64)
                 for step, driven in _steps(n) for name in driven}
        wires.update({name: np.array([fixed[net] for net in nets], dtype=np.int64)
                      for name, nets in n.registers.items()})
        direction = np.array([where["direction"][net] for net in self.direction_nets],
                             dtype=np.int64)
        tx_nets = np.array([where["tx"][net] for net in self.tx_nets], dtype=np.int64)
        wires["direction"] = direction
        width_tx = len(n.outputs["tx_policy"])
        wires["tx_policy"], wires["tx_success"] = tx_nets[:width_tx], tx_nets[width_tx:]
        return replace(wiring, plans=plans, wires=wires, direction_nets=direction,
                       tx_nets=tx_nets,
                       rows=max([wiring._first, *(p.rows for p in plans.values())]))

    def _onto_rows(self, step: str, plan: GatePlan, keep: Iterable[int]
                   ) -> tuple[GatePlan, dict[int, int]]:
        """A plan of ``step`` made for this wiring: packed where its nets are."""
        if self._layout is None:
            return plan, {net: net for net in keep}
        return packed(plan, self._layout[step], self._first, keep)

    def query(self, region: int) -> tuple[GatePlan, np.ndarray] | None:
        """The plan of a direction query with every cell's region ``region``, and the rows
        that then hold the direction output, bit 0 first (made when first asked); None
        where the netlist is too large to make one a region (then the region is driven
        and the ``direction`` plan evaluated)."""
        cone = self._direction_cone
        if len(cone) * (1 << len(self.netlist.inputs["region"])) > _SPECIALIZED:
            return None
        if region not in self._queries:
            held = _held(self.netlist, (), rst=0)
            for j, net in enumerate(self.netlist.inputs["region"]):
                held[net] = (region >> j) & 1
            outputs = self.netlist.outputs["direction"]
            plan, resolved = specialized(self.netlist, held, outputs, flops=False,
                                         faulted=self.faulted, gates=cone)
            ports = [resolved[n] for n in outputs]
            plan, where = self._onto_rows("direction", plan, ports)
            self._queries[region] = plan, np.array([where[n] for n in ports], dtype=np.int64)
        return self._queries[region]


#: Gates a direction plan times the regions may have for a plan to be made per region (each
#: is a pass over the netlist in Python, made once and kept).
_SPECIALIZED = 1 << 20


def _steps(netlist: Netlist) -> list[tuple[str, tuple[str, ...]]]:
    """The protocol steps a netlist has: those whose inputs it has (a cell without a timer
    has no ``tick``, one that does not rerandomize no ``home``)."""
    return [(step, driven) for step, driven in STEP_INPUTS.items()
            if all(name in netlist.inputs for name in driven)]


def _held(netlist: Netlist, driven: tuple[str, ...], rst: int) -> dict[int, int]:
    """Every input net but those of ``driven`` (and the clock) held at 0, ``rst`` at
    ``rst``."""
    held = {}
    for name, nets in netlist.inputs.items():
        if name in driven or name == "clk":
            continue
        for net in nets:
            held[net] = rst if name == "rst" else 0
    return held


#: Per compiled maze (held weakly): its synthesized netlist's fault-free wiring. A run
#: builds its backend anew, and a study runs many small ensembles of one maze.
_WIRED: weakref.WeakKeyDictionary[CompiledMaze, Wiring] = weakref.WeakKeyDictionary()


def wiring_for(compiled: CompiledMaze, netlist: Netlist | None,
               faulted: tuple[int, ...], packed: bool = True) -> Wiring:
    """The wiring of ``netlist`` (None: the maze's synthesized one) with nets ``faulted``,
    its nets ``packed`` where there are no faults; the synthesized, fault-free and packed
    one kept per maze."""
    if netlist is None and not faulted and packed:
        if compiled not in _WIRED:
            _WIRED[compiled] = Wiring.of(synthesized_netlist(compiled), packed=True)
        return _WIRED[compiled]
    return Wiring.of(synthesized_netlist(compiled) if netlist is None else netlist, faulted,
                     packed)


def clear_wiring_cache() -> None:
    """Forget the wirings kept per maze."""
    _WIRED.clear()
