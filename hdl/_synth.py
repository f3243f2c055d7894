"""Synthesis of a cell to gates, and the proof that the gates equal the RTL.

:func:`synthesize` takes the cell's RTLIL (from :mod:`cellsynth.hdl`) and runs
one Yosys script: elaborate processes, write the RTL as Verilog, synthesize
flat, turn every flip-flop with enable or reset into a plain D flip-flop plus
logic (``dfflegalize``), and map the logic onto the gate library with ABC. The
result is written as Yosys JSON and read back into a checked
:class:`Netlist`.

:func:`prove_equivalent` reads the RTLIL and the *written* JSON netlist in a
fresh Yosys and proves them equivalent with ``equiv_make``, ``equiv_simple``
and ``equiv_induct``: registers are matched by name and every output and
next-state function is proved equal for all inputs and all reachable states.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from ._emit import TOP
from ._errors import EquivalenceError, SynthesisError
from ._netlist import GATE_INPUTS, Netlist, parse_netlist
from ._yosys import run_yosys, yosys_version

__all__ = ["Synthesis", "synthesize", "prove_equivalent", "yosys_transistors", "SYNTH_SCRIPT",
           "EQUIV_SCRIPT"]

_ABC_GATES = ",".join(k for k in GATE_INPUTS if k != "NOT")  # ABC adds NOT by itself

SYNTH_SCRIPT = f"""\
read_rtlil cell.il
hierarchy -check -top {TOP}
proc
opt_clean
design -save rtl
attrmap -remove init
write_verilog -noattr cell.v
design -load rtl
synth -flatten -top {TOP} -noabc
dfflegalize -cell $_DFF_P_ 01
abc -g {_ABC_GATES}
opt_clean
check -assert
tee -q -o stat.txt stat -tech cmos
write_json netlist.json
attrmap -remove init
write_verilog -noattr cell_gates.v
write_blif cell.blif
"""

EQUIV_SCRIPT = f"""\
read_rtlil cell.il
proc
rename {TOP} gold
read_json netlist.json
rename {TOP} gate
equiv_make gold gate equiv
hierarchy -top equiv
equiv_simple -seq 2
equiv_induct -seq 2
equiv_status -assert
"""


@dataclass(frozen=True)
class Synthesis:
    """The outcome of synthesizing one cell."""

    rtlil: str
    verilog: str
    netlist_json: str
    netlist: Netlist
    equivalence: str
    yosys: str
    log: str = ""
    gates_verilog: str = ""
    blif: str = ""

    def report(self) -> dict[str, Any]:
        """Gate statistics, equivalence and the Yosys version, JSON-ready."""
        return {**self.netlist.statistics(), "equivalence": self.equivalence,
                "yosys": self.yosys}


def synthesize(rtlil: str, *, prove: bool = True) -> Synthesis:
    """Synthesize a cell's RTLIL (top module :data:`TOP`) to the gate library.

    With ``prove`` (the default) the gate netlist is then proved equivalent to
    the RTL; a failed proof raises :class:`EquivalenceError`.
    """
    outputs, log = run_yosys(SYNTH_SCRIPT, {"cell.il": rtlil},
                             ("cell.v", "netlist.json", "cell_gates.v", "cell.blif", "stat.txt"))
    netlist = parse_netlist(outputs["netlist.json"], TOP)
    counted = yosys_transistors(outputs["stat.txt"])
    if counted != netlist.transistors():
        raise SynthesisError(f"Yosys counts {counted} transistors in the netlist, the gate "
                             f"library's table {netlist.transistors()}")
    equivalence = "not checked"
    if prove:
        log += prove_equivalent(rtlil, outputs["netlist.json"])
        equivalence = "proved"
    major, minor = yosys_version()
    return Synthesis(rtlil, outputs["cell.v"], outputs["netlist.json"], netlist,
                     equivalence, f"{major}.{minor}", log, outputs["cell_gates.v"],
                     outputs["cell.blif"])


def yosys_transistors(stat: str) -> int:
    """The transistor count in the output of Yosys' ``stat -tech cmos``."""
    match = re.search(r"Estimated number of transistors:\s+(\d+)", stat)
    if match is None:
        raise SynthesisError("Yosys' stat -tech cmos gave no transistor count")
    return int(match.group(1))


def prove_equivalent(rtlil: str, netlist_json: str) -> str:
    """Prove the gate netlist (Yosys JSON) equivalent to the RTL and return Yosys' log, or
    raise :class:`EquivalenceError` with Yosys' count of unproven points."""
    _, log = run_yosys(EQUIV_SCRIPT, {"cell.il": rtlil, "netlist.json": netlist_json},
                       error=EquivalenceError)
    return log
