"""The cell mapped onto a user's standard-cell library (a Liberty file), and proved.

:func:`map_to_liberty` synthesizes the cell's RTLIL as :mod:`._synth` does, then
maps the flip-flops with ``dfflibmap`` and the logic with ``abc -liberty`` onto
the library's cells, and reads back what Yosys reports: the area by
``stat -liberty`` (the library's own units, µm² by convention), the count of
every library cell, and the longest path in library cells between ports and flip-flops
(:func:`mapped_depth`, what a timing analysis walks). A fresh Yosys then proves the
mapped netlist equivalent to the RTL, the library's cells read with their Liberty
functions (``read_liberty``).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

import networkx as nx

from ._emit import TOP
from ._errors import EquivalenceError, SynthesisError
from ._yosys import run_yosys

__all__ = ["LibraryMapping", "map_to_liberty", "liberty_name", "missing_cells", "LIBERTY_SCRIPT",
           "LIBERTY_EQUIV_SCRIPT", "LIBRARY_GATES_SCRIPT", "library_gates", "library_pins",
           "mapped_depth", "UNKNOWN_CELL", "asynchronous_reset"]

LIBERTY_SCRIPT = f"""\
read_rtlil cell.il
hierarchy -check -top {TOP}
proc
synth -flatten -top {TOP} -noabc
dfflegalize -cell $_DFF_P_ 01 -cell $_DFF_PP0_ 01
dfflibmap -liberty cells.lib
abc -liberty cells.lib
opt_clean
rename -enumerate
write_json mapped.json
attrmap -remove init
write_verilog -noattr mapped.v
tee -q -o stat.txt stat -liberty cells.lib
read_liberty -lib cells.lib
check -assert
"""

LIBERTY_EQUIV_SCRIPT = f"""\
read_rtlil cell.il
proc
rename {TOP} gold
read_liberty cells.lib
read_json mapped.json
rename {TOP} gate
flatten gate
async2sync
equiv_make gold gate equiv
hierarchy -top equiv
equiv_simple -seq 2
equiv_induct -seq 2
equiv_status -assert
"""


#: The mapped cell with every library cell replaced by its Liberty ``function`` (and its
#: ``ff`` group), flattened into Yosys' own gates: a netlist the gate backend simulates
#: (``simulate --netlist``), so that a gate-level ensemble runs the library mapping itself.
#: Its port and register names are the mapped cell's; ``opt_clean`` without ``-purge``
#: keeps the ``policy`` and ``success`` wires the gate backend finds the state by.
LIBRARY_GATES_SCRIPT = f"""\
read_liberty -ignore_miss_func cells.lib
read_json mapped.json
hierarchy -top {TOP}
flatten -noscopeinfo
techmap
opt_clean
write_json gates.json
"""


@dataclass(frozen=True)
class LibraryMapping:
    """The cell in a library's cells: netlist, area, cells by name, depth and proof."""

    library: str
    verilog: str
    netlist_json: str
    area: float
    sequential_area: float
    cells: dict[str, int]
    depth: int
    equivalence: str
    log: str
    #: Its timing constraints (``cell.sdc``), where a clock was given.
    sdc: str = ""
    #: The mapping as Yosys' gates, each library cell its function (:func:`library_gates`).
    gates_json: str = ""
    #: Whether its flip-flops have a clear that ``rst`` drives (``--reset async``).
    asynchronous_reset: bool = False

    def report(self) -> dict[str, Any]:
        """JSON-ready figures (``report.json``'s ``liberty``)."""
        return {"library": self.library, "area": self.area,
                "sequential_area": self.sequential_area, "cells": self.cells,
                "cell_count": sum(self.cells.values()), "depth": self.depth,
                "equivalence": self.equivalence}


def liberty_name(liberty: str) -> str:
    """The ``library(NAME)`` a Liberty text declares; raises when it declares none."""
    match = re.search(r"^\s*library\s*\(\s*\"?([\w.\-]+)\"?\s*\)", liberty, re.MULTILINE)
    if match is None:
        raise SynthesisError("The Liberty file declares no library(NAME) group")
    return match.group(1)


def map_to_liberty(rtlil: str, liberty: str, *, prove: bool = True) -> LibraryMapping:
    """Map the cell onto the Liberty library ``liberty`` (its text); see the module docstring.

    A failed proof raises :class:`EquivalenceError`; a library Yosys cannot map onto (no
    inverter, no flip-flop, a parse error) raises :class:`SynthesisError` with Yosys' error.
    """
    name = liberty_name(liberty)
    try:
        outputs, log = run_yosys(LIBERTY_SCRIPT, {"cell.il": rtlil, "cells.lib": liberty},
                                 ("mapped.json", "mapped.v", "stat.txt"))
    except SynthesisError as error:
        missing = missing_cells(liberty, clear=asynchronous_reset(rtlil))
        if missing:           # the real problem, before Yosys' (ABC's temporary file)
            raise SynthesisError(f"The library {name!r} has no {' and no '.join(missing)}, "
                                 f"which mapping onto it needs ({error})") from None
        raise
    area, sequential, cells = _stat(outputs["stat.txt"])
    equivalence = "not checked"
    if prove:
        _, proof = run_yosys(LIBERTY_EQUIV_SCRIPT, {"cell.il": rtlil, "cells.lib": liberty,
                                                   "mapped.json": outputs["mapped.json"]},
                             error=EquivalenceError)
        log += proof
        equivalence = "proved"
    return LibraryMapping(name, outputs["mapped.v"], outputs["mapped.json"], area, sequential,
                          cells, mapped_depth(outputs["mapped.json"], liberty), equivalence,
                          log, gates_json=library_gates(outputs["mapped.json"], liberty),
                          asynchronous_reset=asynchronous_reset(rtlil))


def asynchronous_reset(rtlil: str) -> bool:
    """Whether the cell's RTLIL (``--reset async``) has flip-flops with a clear."""
    return re.search(r"^\s*cell \$adff\b", rtlil, re.MULTILINE) is not None


def library_gates(netlist_json: str, liberty: str) -> str:
    """The mapped cell ``netlist_json`` (Yosys JSON of library cells) as Yosys' own gates,
    each library cell its ``function`` (:data:`LIBRARY_GATES_SCRIPT`): Yosys JSON that
    :func:`~cellsynth.hdl.parse_netlist` reads."""
    outputs, _ = run_yosys(LIBRARY_GATES_SCRIPT, {"cells.lib": liberty,
                                                  "mapped.json": netlist_json}, ("gates.json",))
    return outputs["gates.json"]


#: What each kind of cell the mapping needs is, as :func:`missing_cells` names it.
_NEEDED = {"buffer": "buffer (a cell whose output is its one input)",
           "inverter": "inverter (a cell whose output is its one input negated)",
           "flip-flop": "D flip-flop (a cell with an ff group)"}


#: The flip-flop ``--reset async`` needs, as :func:`missing_cells` names it.
_CLEAR = "flip-flop with a clear (an ff group with a clear, for --reset async)"


def missing_cells(liberty: str, clear: bool = False) -> list[str]:
    """The kinds of cell the mapping needs that ``liberty`` (its text) lacks: a buffer and
    an inverter (ABC maps onto a library only with both) and a D flip-flop (``dfflibmap``),
    with ``clear`` one with a clear (``--reset async``). A cell is read from its pins'
    ``function`` attributes and its ``ff`` group; a library
    that writes them in ways this does not read is never refused for it, only not
    diagnosed.

    >>> missing_cells('library(l) { cell(I) { pin(A) { direction : input; } '
    ...               'pin(Y) { direction : output; function : "!A"; } } }')
    ['buffer (a cell whose output is its one input)', 'D flip-flop (a cell with an ff group)']
    """
    have = set()
    for body in _groups(liberty, "cell"):
        if re.search(r"\bff\s*\(", body):
            have.add("flip-flop")
            if re.search(r"\bclear\s*:", body):
                have.add("clear")
        inputs = re.findall(r"\bpin\s*\(\s*\"?(\w+)\"?\s*\)\s*\{[^{}]*direction\s*:\s*"
                            r"\"?input", body)
        if len(inputs) != 1:
            continue
        for function in re.findall(r"function\s*:\s*\"([^\"]*)\"", body):
            f = re.sub(r"[\s()]", "", function)
            if f == inputs[0]:
                have.add("buffer")
            elif f in (f"!{inputs[0]}", f"{inputs[0]}'"):
                have.add("inverter")
    needed = {**_NEEDED, **({"clear": _CLEAR} if clear else {})}
    return [text for kind, text in needed.items() if kind not in have]


def _groups(text: str, kind: str) -> list[str]:
    """The bodies of every ``kind(...) { ... }`` group of a Liberty text, braces matched."""
    return list(_named_groups(text, kind).values())


def _named_groups(text: str, kind: str) -> dict[str, str]:
    """Every ``kind(NAME) { ... }`` group of a Liberty text: its body by NAME, braces
    matched."""
    bodies = {}
    for match in re.finditer(rf"\b{kind}\s*\(\s*\"?([^)\"]*?)\"?\s*\)\s*\{{", text):
        depth, at = 1, match.end()
        while depth and at < len(text):
            depth += {"{": 1, "}": -1}.get(text[at], 0)
            at += 1
        bodies[match.group(1).strip()] = text[match.end():at - 1]
    return bodies


#: What :func:`library_pins` says of a cell type the library lacks: no known outputs, logic.
UNKNOWN_CELL: tuple[frozenset[str], bool] = (frozenset(), False)


def library_pins(liberty: str) -> dict[str, tuple[frozenset[str], bool]]:
    """Each cell of a Liberty text: its output pins, and whether it is sequential (an
    ``ff`` or ``latch`` group).

    >>> library_pins('library(l) { cell(I) { pin(A) { direction : input; } '
    ...              'pin(Y) { direction : output; function : "!A"; } } }')
    {'I': (frozenset({'Y'}), False)}
    """
    cells = {}
    for name, body in _named_groups(liberty, "cell").items():
        outputs = frozenset(re.findall(r"\bpin\s*\(\s*\"?(\w+)\"?\s*\)\s*\{[^{}]*direction"
                                       r"\s*:\s*\"?output", body))
        cells[name] = (outputs, bool(re.search(r"\b(ff|latch)\s*\(", body)))
    return cells


def mapped_depth(netlist_json: str, liberty: str) -> int:
    """Library cells on the longest path of a mapped netlist (Yosys JSON) between its
    ports and its flip-flops: a sequential cell (:func:`library_pins`) ends a path and
    starts one, so no path runs through it (Yosys' ``ltp`` sees a library's flip-flop as
    one more cell and does). A cell of a type the library lacks counts as logic.

    >>> nets = {"cells": {"f": {"type": "DFF", "connections": {"D": [3], "Q": [2]}},
    ...                   "a": {"type": "INV", "connections": {"A": [2], "Y": [4]}},
    ...                   "b": {"type": "INV", "connections": {"A": [4], "Y": [3]}}}}
    >>> lib = ('library(l) { cell(INV) { pin(A) { direction : input; } pin(Y) '
    ...        '{ direction : output; } } cell(DFF) { ff(IQ, IQN) { } pin(D) { direction : '
    ...        'input; } pin(Q) { direction : output; } } }')
    >>> mapped_depth(json.dumps({"modules": {"m": nets}}), lib)
    2
    """
    pins = library_pins(liberty)
    modules = json.loads(netlist_json)["modules"]
    module = modules[TOP] if TOP in modules else next(iter(modules.values()))
    # Each logic cell's output pins (a sequential cell is no node: paths end at it).
    logic = {name: (cell, outputs) for name, cell in module["cells"].items()
             for outputs, sequential in [pins.get(cell["type"], UNKNOWN_CELL)]
             if not sequential}
    drivers = {bit: name for name, (cell, outputs) in logic.items()
               for port, bits in cell["connections"].items() if port in outputs
               for bit in bits if isinstance(bit, int)}
    graph = nx.DiGraph()
    graph.add_nodes_from(logic)
    graph.add_edges_from((drivers[bit], name) for name, (cell, outputs) in logic.items()
                         for port, bits in cell["connections"].items() if port not in outputs
                         for bit in bits if bit in drivers)
    return nx.dag_longest_path_length(graph) + 1 if len(graph) else 0


def _stat(text: str) -> tuple[float, float, dict[str, int]]:
    """Chip area, its sequential part and the count of each library cell, from Yosys'
    ``stat -liberty`` output."""
    area = re.search(r"Chip area for module '[^']*': ([\d.]+)", text)
    if area is None:
        raise SynthesisError("Yosys' stat -liberty reported no chip area (is the library "
                             "empty of combinational cells?)")
    sequential = re.search(r"used for sequential elements: ([\d.]+)", text)
    cells: dict[str, int] = {}
    for count, _, cell in re.findall(r"^\s+(\d+)\s+([\d.]+)\s+(\S+)\s*$", text, re.MULTILINE):
        if cell != "cells":
            cells[cell] = int(count)
    return (float(area.group(1)), float(sequential.group(1)) if sequential else 0.0,
            dict(sorted(cells.items())))
