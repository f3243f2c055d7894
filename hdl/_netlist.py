"""The gate netlist: an immutable IR read from Yosys JSON, checked on construction.

A :class:`Netlist` has nets numbered 0..n−1 (0 and 1 are the constants),
input and output ports as tuples of nets (least significant bit first),
:class:`Gate` records in evaluation order (every gate after the gates that
drive its inputs) and :class:`Flop` records. Registers are named as in the
RTL (``policy``, ``success``), so simulators can find and write them.

The gate library is small and documented (docs/cell.md): two-input gates,
NOT, a 2:1 MUX and a rising-edge D flip-flop, plain or with an asynchronous clear (the
cell's ``--reset async``). :data:`TRANSISTORS` gives each a static-CMOS transistor cost.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cellsynth.compiler import InputFileError, read_input

from ._emit import TOP
from ._errors import SynthesisError

__all__ = ["Gate", "Flop", "Netlist", "parse_netlist", "read_netlist", "GATE_INPUTS", "TRANSISTORS",
           "FLOP_PINS"]

#: Input pins of each gate type, in the order :class:`Gate` stores them.
#: ``ANDNOT`` is A & ~B, ``ORNOT`` A | ~B, ``MUX`` is S ? B : A (Yosys' conventions).
GATE_INPUTS: dict[str, tuple[str, ...]] = {
    "NOT": ("A",), "AND": ("A", "B"), "NAND": ("A", "B"), "OR": ("A", "B"),
    "NOR": ("A", "B"), "XOR": ("A", "B"), "XNOR": ("A", "B"), "ANDNOT": ("A", "B"),
    "ORNOT": ("A", "B"), "MUX": ("A", "B", "S"),
}

#: Static-CMOS transistor counts, Yosys' own (``stat -tech cmos``, CellCosts::cmos_gate_cost):
#: NAND2/NOR2 4, NOT 2, AND2/OR2 a NAND/NOR plus an inverter (6), ANDNOT/ORNOT likewise 6,
#: XOR2/XNOR2 and MUX2 12, a D flip-flop 16. Synthesis reads Yosys' figure for its own
#: netlist and checks that it equals this table's. Yosys has no figure for a flip-flop with
#: an asynchronous clear (``DFFR``): 20 is its 16-transistor flip-flop with one inverter of
#: each latch a NOR2 that the clear also drives.
TRANSISTORS: dict[str, int] = {
    "NOT": 2, "NAND": 4, "NOR": 4, "AND": 6, "OR": 6, "ANDNOT": 6, "ORNOT": 6,
    "XOR": 12, "XNOR": 12, "MUX": 12, "DFF": 16, "DFFR": 20,
}

#: The flip-flops a netlist may have, by Yosys' type, with their pins (D and Q first): the
#: gate library's plain one and its one with a clear, and the one with a set and a clear
#: (both active high, the clear first) that a library's flip-flop flattens into
#: (:func:`~cellsynth.hdl.library_gates`).
FLOP_PINS: dict[str, tuple[str, ...]] = {"DFF_P": ("D", "Q"), "DFF_PP0": ("D", "Q", "R"),
                                         "DFFSR_PPP": ("D", "Q", "R", "S")}


@dataclass(frozen=True)
class Gate:
    """A combinational gate: ``kind`` (a key of :data:`GATE_INPUTS`), input nets, output net."""

    kind: str
    inputs: tuple[int, ...]
    output: int


@dataclass(frozen=True)
class Flop:
    """A rising-edge D flip-flop: ``d`` is sampled into ``q`` on every clock edge; with a
    ``clear`` net, ``q`` is 0 at once while that net is 1 (an asynchronous clear), else with
    a ``preset`` net 1 while that one is."""

    d: int
    q: int
    clear: int | None = None
    preset: int | None = None


@dataclass(frozen=True)
class Netlist:
    """A checked, levelized gate netlist (see the module docstring)."""

    nets: int
    inputs: Mapping[str, tuple[int, ...]]
    outputs: Mapping[str, tuple[int, ...]]
    gates: tuple[Gate, ...]
    flops: tuple[Flop, ...]
    registers: Mapping[str, tuple[int, ...]]
    levels: tuple[int, ...]
    names: Mapping[str, tuple[int, ...]] = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.names is None:
            object.__setattr__(self, "names", {**self.inputs, **self.outputs, **self.registers})
        _sanity_check(self)

    def net(self, name: str, bit: int = 0) -> int:
        """The net of bit ``bit`` of the wire called ``name`` (ports, registers, internals)."""
        try:
            if bit < 0:
                raise IndexError(bit)
            return self.names[name][bit]
        except KeyError:
            raise SynthesisError(f"The netlist has no wire {name!r}") from None
        except IndexError:
            raise SynthesisError(f"Wire {name!r} has {len(self.names[name])} bits; there is "
                                 f"no bit {bit!r}") from None

    def cone(self, nets: Iterable[int]) -> tuple[int, ...]:
        """The gates that ``nets`` depend on within one evaluation (their fan-in cone,
        up to inputs and flip-flops), as indices into :attr:`gates`, in evaluation order:
        all a simulator must evaluate to know those nets.

        >>> n = Netlist(5, {"a": (2,)}, {"y": (3,), "z": (4,)},
        ...             (Gate("NOT", (2,), 3), Gate("NOT", (3,), 4)), (), {}, (1, 2))
        >>> n.cone(n.outputs["y"]), n.cone(n.outputs["z"]), n.cone(n.inputs["a"])
        ((0,), (0, 1), ())
        """
        # Backwards over the levelized gates: a gate is needed when a needed net is its own.
        needed, cone = set(nets), []
        for g in range(len(self.gates) - 1, -1, -1):
            if self.gates[g].output in needed:
                cone.append(g)
                needed.update(self.gates[g].inputs)
        return tuple(reversed(cone))

    @property
    def depth(self) -> int:
        """Logic depth: gates on the longest path between ports and flip-flops."""
        return max(self.levels, default=0)

    def gate_counts(self) -> dict[str, int]:
        """Number of gates of each type, sorted by type."""
        counts: dict[str, int] = {}
        for gate in self.gates:
            counts[gate.kind] = counts.get(gate.kind, 0) + 1
        return dict(sorted(counts.items()))

    def transistors(self) -> int:
        """Transistor estimate from :data:`TRANSISTORS`."""
        return (sum(TRANSISTORS[g.kind] for g in self.gates)
                + sum(TRANSISTORS["DFF" if f.clear is None and f.preset is None else "DFFR"]
                      for f in self.flops))

    def clocked(self) -> Netlist:
        """The netlist as its clock edges see it, for a simulator that steps from edge to
        edge: each flip-flop's asynchronous clear and preset as if sampled on the edge (its
        D through an OR with the preset and an ANDNOT with the clear, into a plain
        flip-flop). Where the clear is held over an
        edge, as the harness holds ``rst``, the states after every edge are the netlist's
        own; only the outputs between the clear and the edge differ, which no simulator
        reads. A netlist without clears is itself.

        >>> n = Netlist(5, {"d": (2,), "rst": (3,)}, {"q": (4,)}, (), (Flop(2, 4, 3),), {}, ())
        >>> c = n.clocked()
        >>> [(g.kind, g.inputs) for g in c.gates], [(f.d, f.clear) for f in c.flops]
        ([('ANDNOT', (2, 3))], [(5, None)])
        """
        if all(f.clear is None and f.preset is None for f in self.flops):
            return self
        gates, flops, nets = list(self.gates), [], self.nets
        for f in self.flops:
            d = f.d
            if f.preset is not None:
                gates.append(Gate("OR", (d, f.preset), nets))
                d, nets = nets, nets + 1
            if f.clear is not None:
                gates.append(Gate("ANDNOT", (d, f.clear), nets))
                d, nets = nets, nets + 1
            flops.append(Flop(d, f.q))
        ordered, levels = _levelize(gates, nets)
        return Netlist(nets, self.inputs, self.outputs, tuple(ordered), tuple(flops),
                       self.registers, tuple(levels), self.names)

    def statistics(self) -> dict[str, Any]:
        """Flip-flops, gates by type, gate count, logic depth and transistors."""
        return {"flip_flops": len(self.flops), "gates": self.gate_counts(),
                "gate_count": len(self.gates), "logic_depth": self.depth,
                "transistors": self.transistors()}


def _sanity_check(netlist: Netlist) -> None:
    """Every net driven exactly once where used, gates in evaluation order, known types."""
    driven = [False] * netlist.nets
    driven[0] = driven[1] = True
    for bits in netlist.inputs.values():
        for b in bits:
            _drive(driven, b, "an input port")
    for flop in netlist.flops:
        _drive(driven, flop.q, "a flip-flop")
    for gate in netlist.gates:
        if gate.kind not in GATE_INPUTS or len(gate.inputs) != len(GATE_INPUTS[gate.kind]):
            raise SynthesisError(f"Gate {gate!r} is not in the gate library")
        for b in gate.inputs:
            if not 0 <= b < netlist.nets or not driven[b]:
                raise SynthesisError(f"Gate {gate!r} reads net {b}, which nothing before it "
                                     f"drives (a combinational loop or a dangling net)")
        _drive(driven, gate.output, "a gate")
    used = ([b for bits in netlist.outputs.values() for b in bits] + [f.d for f in netlist.flops]
            + [n for f in netlist.flops for n in (f.clear, f.preset) if n is not None])
    for b in used:
        if not driven[b]:
            raise SynthesisError(f"Net {b} is read by an output or flip-flop but never driven")
    if len(netlist.levels) != len(netlist.gates):
        raise SynthesisError("Every gate needs a level")


def _drive(driven: list[bool], net: int, what: str) -> None:
    if driven[net]:
        raise SynthesisError(f"Net {net} is driven twice (again by {what})")
    driven[net] = True


def read_netlist(path: str | Path, top: str = TOP) -> Netlist:
    """The netlist in the Yosys JSON file at ``path`` (``cellsynth compile``'s
    ``netlist.json``); an unreadable file raises :class:`SynthesisError`."""
    try:
        text = read_input(path, "netlist")
    except InputFileError as error:
        raise SynthesisError(str(error)) from None
    return parse_netlist(text, top)


def parse_netlist(text: str, top: str = TOP) -> Netlist:
    """Read the gate netlist of module ``top`` from Yosys JSON, levelize and check it.

    The text is untrusted (a user may pass any file): every way it can be malformed ends
    in one :class:`SynthesisError`.

    >>> parse_netlist('{"modules": {"cellsynth_cell": {"ports": {"a": {"bits": [[2]]}}}}}')
    Traceback (most recent call last):
    ...
    cellsynth.hdl._errors.SynthesisError: Malformed Yosys JSON netlist: port 'a': ...
    """
    try:
        module = json.loads(text)["modules"][top]
    except (ValueError, KeyError, TypeError, RecursionError):
        raise SynthesisError(f"Not a Yosys JSON netlist with module {top!r}") from None
    if not isinstance(module, dict):
        raise SynthesisError(f"Not a Yosys JSON netlist with module {top!r}")
    try:
        return _parse_module(module)
    except _Malformed as error:
        raise SynthesisError(f"Malformed Yosys JSON netlist: {error}") from None


class _Malformed(Exception):
    """Where a netlist's structure is not Yosys JSON's."""


def _section(module: dict[str, Any], key: str) -> dict[str, Any]:
    value = module.get(key)
    if not isinstance(value, dict):
        raise _Malformed(f"{key!r} is missing or not an object")
    return value


def _bits(where: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not all(
            (isinstance(b, int) and not isinstance(b, bool) and b >= 0)
            or b in ("0", "1", "x", "z") for b in value):
        raise _Malformed(f"{where}: bits must be a list of net numbers or '0', '1', 'x', 'z'")
    return value


def _parse_module(module: dict[str, Any]) -> Netlist:
    numbering = _Numbering()
    inputs: dict[str, tuple[int, ...]] = {}
    outputs: dict[str, tuple[int, ...]] = {}
    for name, port in _section(module, "ports").items():
        if not isinstance(port, dict) or port.get("direction") not in ("input", "output"):
            raise _Malformed(f"port {name!r}: not an object with direction input or output")
        bits = tuple(numbering(b) for b in _bits(f"port {name!r}", port.get("bits")))
        (inputs if port["direction"] == "input" else outputs)[name] = bits
    raw_gates, flops = [], []
    for name, cell in _section(module, "cells").items():
        if not isinstance(cell, dict) or not isinstance(cell.get("type"), str):
            raise _Malformed(f"cell {name!r}: not an object with a type")
        kind = cell["type"].strip("$_")
        pins = FLOP_PINS.get(kind) or (*GATE_INPUTS.get(kind, ()), "Y")
        if kind not in FLOP_PINS and kind not in GATE_INPUTS:
            raise SynthesisError(f"Cell {name!r} has type {cell['type']!r}, which is not in "
                                 f"the gate library")
        conn = cell.get("connections")
        if not isinstance(conn, dict):
            raise _Malformed(f"cell {name!r}: 'connections' is missing or not an object")
        net = {p: _pin(name, p, conn, numbering) for p in pins}
        if kind in FLOP_PINS:
            flops.append(Flop(net["D"], net["Q"], net.get("R"), net.get("S")))
        else:
            raw_gates.append(Gate(kind, tuple(net[p] for p in GATE_INPUTS[kind]), net["Y"]))
    names = {name: tuple(numbering(b) for b in _bits(f"netname {name!r}", net.get("bits")
                                                     if isinstance(net, dict) else None))
             for name, net in sorted(_section(module, "netnames").items())}
    registers: dict[str, tuple[int, ...]] = {
        name: names[name] for name in ("policy", "success") if name in names}
    gates, levels = _levelize(raw_gates, numbering.count)
    return Netlist(numbering.count, inputs, outputs, tuple(gates), tuple(flops), registers,
                   tuple(levels), names)


def _pin(cell: str, pin: str, conn: dict[str, Any], numbering: _Numbering) -> int:
    bits = _bits(f"cell {cell!r} pin {pin!r}", conn.get(pin))
    if len(bits) != 1:
        raise _Malformed(f"cell {cell!r} pin {pin!r}: one bit expected, not {len(bits)}")
    return numbering(bits[0])


class _Numbering:
    """Yosys numbers nets from 2 and writes constants as strings; we number densely."""

    def __init__(self) -> None:
        self.ids: dict[Any, int] = {"0": 0, "1": 1, "x": 0, "z": 0}
        self.count = 2

    def __call__(self, bit: Any) -> int:
        if bit not in self.ids:
            self.ids[bit] = self.count
            self.count += 1
        return self.ids[bit]


def _levelize(gates: list[Gate], nets: int) -> tuple[list[Gate], list[int]]:
    """Gates sorted so that each follows its drivers, with each gate's logic level."""
    driver = {g.output: g for g in gates}
    level: dict[int, int] = {}   # output net -> level
    visiting: set[int] = set()
    order: list[Gate] = []
    for root in gates:
        stack = [(root, False)]
        while stack:
            gate, expanded = stack.pop()
            if gate.output in level:
                continue
            if expanded:
                visiting.discard(gate.output)
                level[gate.output] = 1 + max((level.get(b, 0) for b in gate.inputs), default=0)
                order.append(gate)
                continue
            visiting.add(gate.output)
            stack.append((gate, True))
            for b in gate.inputs:
                if b in driver and b not in level:
                    if b in visiting:
                        raise SynthesisError(f"Combinational loop through net {b}")
                    stack.append((driver[b], False))
    return order, [level[g.output] for g in order]
