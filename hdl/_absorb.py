"""Inverters absorbed into the gates that read them, on a Yosys JSON gate netlist.

ABC maps a cell's logic gate by gate and keeps an inverter where one feeds several gates
(the synchronous reset's ``NOT rst`` feeds every policy flip-flop's ``AND``), although
the gate library's ``ANDNOT`` and ``ORNOT`` take an inverted input for free. A NOT all of
whose readers can take its input inverted is removed, each reader rewritten:
``AND(a, NOT b)`` is ``ANDNOT(a, b)``, ``NAND(NOT a, b)`` is ``ORNOT(a, b)``, a MUX's
inverted select swaps its data inputs, and so on (:data:`_ABSORB`). The result is a
candidate netlist like ABC's, proved equivalent to the RTL before it is kept.
"""

from __future__ import annotations

import copy
import json
from typing import Any

__all__ = ["absorb_inverters"]

#: (gate, the input driven by a NOT) -> (the gate that reads the NOT's input instead,
#: whether its A and B swap). A & ~B is ANDNOT(A, B), A | ~B is ORNOT(A, B).
_ABSORB: dict[tuple[str, str], tuple[str, bool]] = {
    ("$_AND_", "B"): ("$_ANDNOT_", False), ("$_AND_", "A"): ("$_ANDNOT_", True),
    ("$_OR_", "B"): ("$_ORNOT_", False), ("$_OR_", "A"): ("$_ORNOT_", True),
    ("$_ANDNOT_", "B"): ("$_AND_", False), ("$_ANDNOT_", "A"): ("$_NOR_", False),
    ("$_ORNOT_", "B"): ("$_OR_", False), ("$_ORNOT_", "A"): ("$_NAND_", False),
    ("$_NAND_", "A"): ("$_ORNOT_", False), ("$_NAND_", "B"): ("$_ORNOT_", True),
    ("$_NOR_", "A"): ("$_ANDNOT_", False), ("$_NOR_", "B"): ("$_ANDNOT_", True),
    ("$_XOR_", "A"): ("$_XNOR_", False), ("$_XOR_", "B"): ("$_XNOR_", False),
    ("$_XNOR_", "A"): ("$_XOR_", False), ("$_XNOR_", "B"): ("$_XOR_", False),
    ("$_MUX_", "S"): ("$_MUX_", True),
}


def absorb_inverters(netlist_json: str, top: str) -> str | None:
    """The netlist ``netlist_json`` (Yosys JSON, module ``top``) with every NOT whose
    readers can all absorb it removed (see the module docstring), or None where none can.

    >>> cells = {"n": {"type": "$_NOT_", "connections": {"A": [2], "Y": [4]}},
    ...          "g": {"type": "$_AND_", "connections": {"A": [4], "B": [3], "Y": [5]}}}
    >>> text = json.dumps({"modules": {"m": {"ports": {}, "netnames": {}, "cells": cells}}})
    >>> json.loads(absorb_inverters(text, "m"))["modules"]["m"]["cells"]
    {'g': {'type': '$_ANDNOT_', 'connections': {'A': [3], 'B': [2], 'Y': [5]}}}
    """
    data = json.loads(netlist_json)
    module = data["modules"][top]
    cells: dict[str, Any] = module["cells"]
    outputs = {bit for port in module["ports"].values() if port["direction"] == "output"
               for bit in port["bits"]}
    removed = False
    for name in [n for n, c in cells.items() if c["type"] == "$_NOT_"]:
        [inverted], [source] = cells[name]["connections"]["Y"], cells[name]["connections"]["A"]
        readers = {other: copy.deepcopy(cell) for other, cell in cells.items() if other != name
                   and any(inverted in bits for bits in cell["connections"].values())}
        if inverted in outputs or not readers or not all(
                _rewrite(cell, inverted, source) for cell in readers.values()):
            continue
        cells.update(readers)
        del cells[name]
        module["netnames"] = {n: net for n, net in module["netnames"].items()
                              if inverted not in net["bits"]}
        removed = True
    return json.dumps(data, indent=2) + "\n" if removed else None


def _rewrite(cell: dict[str, Any], inverted: int, source: int) -> bool:
    """``cell`` rewritten in place to read ``source`` wherever it read ``inverted`` (its
    inverse), one port at a time; False where a port cannot take it (the cell is then
    left half rewritten: callers pass a copy)."""
    connections = cell["connections"]
    while True:
        ports = [port for port, bits in connections.items() if port != "Y" and inverted in bits]
        if not ports:
            return True
        if (cell["type"], ports[0]) not in _ABSORB:
            return False
        kind, swap = _ABSORB[(cell["type"], ports[0])]
        connections[ports[0]] = [source]
        cell["type"] = kind
        if swap:
            connections["A"], connections["B"] = connections["B"], connections["A"]
