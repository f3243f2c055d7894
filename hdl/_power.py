"""Power and energy of the cell mapped onto a library, from each net's measured activity.

:func:`cell_power` takes the mapped cell (:class:`~cellsynth.hdl.LibraryMapping`), its
library's text and, per net of the mapping, how often it toggles per clock cycle (a
gate-level ensemble measures that: :class:`~cellsynth.sim.Activity`), and sums, from the
library's own tables (docs/cell.md, "Activity and power"):

- **switching**: ½·C·V² a toggle of each net, C the input capacitances of the pins it
  drives (the library's ``capacitance``; no wire load), V the library's ``nom_voltage``;
- **internal**: each output pin's ``internal_power`` energy a transition (the mean of its
  ``rise_power`` and ``fall_power`` and of its related pins), at the net's load and the
  sharpest input transition the table has; each input pin's own (a flip-flop's ``CLK``:
  a rise and a fall every cycle);
- **leakage**: every instance's ``cell_leakage_power``.

Energies are in joules and powers in watts at the given clock; the library is
characterised at its nominal voltage, and the figures hold there.
"""

from __future__ import annotations

import json
import re
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ._emit import TOP
from ._errors import SynthesisError
from ._liberty import LibraryMapping, _named_groups

__all__ = ["Power", "cell_power", "mapped_nets", "mapped_wires"]

_SCALE = {"f": 1e-15, "p": 1e-12, "n": 1e-9, "u": 1e-6, "m": 1e-3, "": 1.0}


@dataclass(frozen=True)
class Power:
    """The cell's power at a clock (W) and its energy a clock cycle (J), one cell."""

    clock_ns: float
    supply_v: float
    switching_w: float
    internal_w: float
    leakage_w: float

    @property
    def total_w(self) -> float:
        return self.switching_w + self.internal_w + self.leakage_w

    @property
    def cycle_j(self) -> float:
        """Energy a clock cycle, leakage over the cycle included."""
        return self.total_w * self.clock_ns * 1e-9

    def report(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {**asdict(self), "total_w": self.total_w, "cycle_j": self.cycle_j}


def _unit(liberty: str, attribute: str, base: str) -> float:
    """A Liberty unit attribute (``leakage_power_unit : "1nW"``) as a factor to SI units;
    1 where the library sets none."""
    found = re.search(rf"\b{attribute}\s*:\s*\"?\s*([\d.]+)\s*([fpnum]?){base}\b",
                      liberty, re.IGNORECASE)
    return 1.0 if found is None else float(found.group(1)) * _SCALE[found.group(2).lower()]


def _capacitance_unit(liberty: str) -> float:
    found = re.search(r"capacitive_load_unit\s*\(\s*([\d.]+)\s*,\s*([fpnu]?)f\s*\)", liberty,
                      re.IGNORECASE)
    if found is None:
        raise SynthesisError("The Liberty file sets no capacitive_load_unit")
    return float(found.group(1)) * _SCALE[found.group(2).lower()]


def _numbers(text: str, key: str) -> list[float]:
    found = re.search(rf"\b{key}\s*\(\s*\"([^)]*)\"\s*\)", text)
    if found is None:
        return []
    return [float(v) for v in re.split(r"[,\s\\\"]+", found.group(1)) if v]


def _table_energy(body: str, load: float) -> float:
    """A ``rise_power``/``fall_power`` table's value at output load ``load`` (in the
    library's units) and its first (sharpest) input transition: linear in the load between
    the table's indices, flat past them. A one-dimensional table is read at its first entry
    (an input pin's energy at its sharpest transition)."""
    table = re.search(r"values\s*\((.*?)\)\s*;", body, re.S)
    if table is None:
        raise SynthesisError("A power table of the Liberty file has no values")
    values = [float(v) for v in re.findall(r"-?[\d.]+(?:[eE][-+]?\d+)?", table.group(1))]
    index_1, index_2 = _numbers(body, "index_1"), _numbers(body, "index_2")
    if not index_2 or not index_1:
        return values[0]
    column = values[::len(index_2)]                 # every load, the first transition
    return float(np.interp(load, index_1[:len(column)], column))


def _pin_energies(pin: str, load: float) -> float:
    """A pin's internal energy a transition (library units), its groups' mean."""
    energies = []
    for power in _blocks(pin, "internal_power"):
        edges = [_table_energy(body, load) for kind in ("rise_power", "fall_power")
                 for body in _blocks(power, kind)]
        if edges:
            energies.append(sum(edges) / len(edges))
    return sum(energies) / len(energies) if energies else 0.0


def _blocks(text: str, kind: str) -> list[str]:
    """The bodies of every ``kind(...) { ... }`` group in ``text``, braces matched."""
    bodies = []
    for match in re.finditer(rf"\b{kind}\s*\([^)]*\)\s*\{{", text):
        depth, at = 1, match.end()
        while depth and at < len(text):
            depth += {"{": 1, "}": -1}.get(text[at], 0)
            at += 1
        bodies.append(text[match.end():at - 1])
    return bodies


class _Library:
    """The figures of a Liberty text that power needs, per cell type."""

    def __init__(self, liberty: str) -> None:
        voltage = re.search(r"\bnom_voltage\s*:\s*([\d.]+)", liberty)
        if voltage is None:
            raise SynthesisError("The Liberty file sets no nom_voltage, which power needs")
        self.voltage = float(voltage.group(1))
        self.capacitance = _capacitance_unit(liberty)
        self.leakage_unit = _unit(liberty, "leakage_power_unit", "W")
        self.energy = self.capacitance * _unit(liberty, "voltage_unit", "V") ** 2
        self.cells = _named_groups(liberty, "cell")
        self.pins = {name: _named_groups(body, "pin") for name, body in self.cells.items()}

    def leakage(self, cell: str) -> float:
        found = re.search(r"\bcell_leakage_power\s*:\s*([-\d.eE+]+)", self.cells[cell])
        return 0.0 if found is None else float(found.group(1)) * self.leakage_unit

    def input_capacitance(self, cell: str, pin: str) -> float:
        found = re.search(r"\bcapacitance\s*:\s*([-\d.eE+]+)", self.pins[cell].get(pin, ""))
        return 0.0 if found is None else float(found.group(1))

    def direction(self, cell: str, pin: str) -> str:
        found = re.search(r"\bdirection\s*:\s*\"?(\w+)", self.pins[cell].get(pin, ""))
        return "" if found is None else found.group(1)


def mapped_nets(mapping: LibraryMapping) -> dict[int, tuple[str, int]]:
    """Each net of the mapped cell (its bit in ``mapping.netlist_json``) by a wire and bit
    the library-gates netlist (``mapping.gates_json``) has: a port's (``("listen", 0)``)
    or an instance pin's (``("_29_.Y", 0)``), as flattening names them."""
    module = json.loads(mapping.netlist_json)["modules"][TOP]
    names: dict[int, tuple[str, int]] = {}
    for name, port in module["ports"].items():
        for i, bit in enumerate(port["bits"]):
            if isinstance(bit, int):
                names.setdefault(bit, (name, i))
    for instance, cell in module["cells"].items():
        for pin, bits in cell["connections"].items():
            if len(bits) == 1 and isinstance(bits[0], int):
                names.setdefault(bits[0], (f"{instance}.{pin}", 0))
    return names


def mapped_wires(mapping: LibraryMapping) -> dict[str, tuple[int | str, ...]]:
    """The named wires of the mapped cell (as its Verilog names them), each its bits in
    ``mapping.netlist_json`` (a constant bit as "0" or "1")."""
    module = json.loads(mapping.netlist_json)["modules"][TOP]
    return {name: tuple(net["bits"]) for name, net in sorted(module["netnames"].items())
            if not net.get("hide_name")}


def cell_power(mapping: LibraryMapping, liberty: str, rates: Mapping[int, float],
               clock_ns: float) -> Power:
    """The power of one cell of ``mapping`` at a clock of ``clock_ns`` ns whose nets
    toggle ``rates[bit]`` times a clock cycle (by their bits in ``mapping.netlist_json``;
    a net not given does not toggle), from the library ``liberty`` (its text)."""
    lib = _Library(liberty)
    module = json.loads(mapping.netlist_json)["modules"][TOP]
    loads: dict[int, float] = defaultdict(float)
    for cell in module["cells"].values():
        for pin, bits in cell["connections"].items():
            if lib.direction(cell["type"], pin) == "input":
                for bit in bits:
                    if isinstance(bit, int):
                        loads[bit] += lib.input_capacitance(cell["type"], pin)
    rates = dict(rates)
    for bit in module["ports"].get("clk", {}).get("bits", ()):
        rates[bit] = 2.0                               # a rise and a fall every cycle
    period = clock_ns * 1e-9
    switching = sum(0.5 * loads[b] * lib.capacitance * lib.voltage ** 2 * rate
                    for b, rate in rates.items())
    internal = leakage = 0.0
    for cell in module["cells"].values():
        kind = cell["type"]
        if kind not in lib.cells:
            raise SynthesisError(f"The mapped cell uses {kind!r}, which the library lacks")
        leakage += lib.leakage(kind)
        for pin, bits in cell["connections"].items():
            body = lib.pins[kind].get(pin, "")
            if not bits or not isinstance(bits[0], int) or "internal_power" not in body:
                continue
            is_clock = re.search(r"\bclock\s*:\s*true", body) is not None
            rate = 2.0 if is_clock else rates.get(bits[0], 0.0)
            internal += _pin_energies(body, loads[bits[0]]) * lib.energy * rate
    return Power(clock_ns, lib.voltage, switching / period, internal / period, leakage)
