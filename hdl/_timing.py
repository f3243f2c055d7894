"""Static timing of the cell on a standard-cell library: the SDC and OpenSTA.

:func:`cell_sdc` writes the constraints a flow times the cell with: the clock on ``clk``
at ``--clock-ns``, every other input arriving and every output required at the clock
edge (delay 0: the cell's neighbours are the same cells, clocked together).
:func:`static_timing` runs OpenSTA (Debian's ``opensta``, command ``sta``) on the cell
mapped onto the library (:func:`~cellsynth.hdl.map_to_liberty`) and reads its worst path:
start and end points (a flip-flop named by the register it holds), arrival, slack at the
clock, the least period the path allows and so the highest clock. Where OpenSTA is not
installed nothing is timed, and the report says how to get it.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from ._emit import TOP
from ._errors import SynthesisError
from ._liberty import UNKNOWN_CELL, LibraryMapping, library_pins

__all__ = ["Timing", "cell_sdc", "sta_script", "static_timing", "find_opensta", "STA_TOOLS",
           "OPENSTA_INSTALL", "time_unit_ns", "DEFAULT_CLOCK_NS"]

#: ``--sta``: OpenSTA where installed (``auto``), OpenSTA or refuse (``opensta``), none.
STA_TOOLS = ("auto", "opensta", "none")
#: The clock period the constraints set and the timing is reported at unless told (ns).
DEFAULT_CLOCK_NS = 10.0
#: How to install OpenSTA, for the messages that need it.
OPENSTA_INSTALL = "on Debian or Ubuntu: apt-get install opensta"

_UNITS_NS = {"1ns": 1.0, "10ps": 0.01, "100ps": 0.1, "1ps": 0.001}


@dataclass(frozen=True)
class Timing:
    """The worst path of the cell at a clock, times in ns."""

    tool: str
    clock_ns: float
    startpoint: str
    endpoint: str
    arrival_ns: float
    slack_ns: float
    min_period_ns: float
    max_mhz: float

    def report(self) -> dict[str, Any]:
        """JSON-ready figures (``report.json``'s ``liberty.timing``)."""
        return asdict(self)


def find_opensta() -> str | None:
    """The path of OpenSTA's ``sta`` command, or None."""
    return shutil.which("sta")


def _ports(netlist_json: str) -> dict[str, tuple[str, int]]:
    modules = json.loads(netlist_json)["modules"]
    return {name: (port["direction"], len(port["bits"]))
            for name, port in modules[TOP]["ports"].items()}


def _selection(ports: dict[str, tuple[str, int]], direction: str) -> str:
    return " ".join(name if width == 1 else f"{name}[*]" for name, (d, width) in ports.items()
                    if d == direction and name != "clk")


def time_unit_ns(liberty: str) -> float:
    """The library's time unit in ns (its ``time_unit``; 1 ns where it names none)."""
    found = re.search(r"\btime_unit\s*:\s*\"?\s*(\w+)\s*\"?", liberty)
    unit = found.group(1) if found else "1ns"
    if unit not in _UNITS_NS:
        raise SynthesisError(f"The Liberty file's time_unit {unit!r} is not one of "
                             f"{', '.join(_UNITS_NS)}")
    return _UNITS_NS[unit]


def cell_sdc(netlist_json: str, clock_ns: float, unit_ns: float = 1.0,
             asynchronous_reset: bool = False) -> str:
    """The SDC of the mapped cell (Yosys JSON) at a clock of ``clock_ns`` ns, written in
    the library's time unit ``unit_ns`` (ns a unit), as the timing tools read it; with
    ``asynchronous_reset`` (``--reset async``), ``rst`` a false path: it clears the
    flip-flops at once, and its release is for the design around the cell to synchronize."""
    ports = _ports(netlist_json)
    period = f"{clock_ns / unit_ns:g}"
    text = (f"# cellsynth: the cell clocked at {clock_ns:g} ns; inputs arrive and outputs are\n"
            f"# required at the clock edge (its neighbours are cells on the same clock).\n"
            f"create_clock -name clk -period {period} [get_ports clk]\n"
            f"set_input_delay 0 -clock clk [get_ports {{{_selection(ports, 'input')}}}]\n"
            f"set_output_delay 0 -clock clk [get_ports {{{_selection(ports, 'output')}}}]\n")
    if asynchronous_reset:
        text += ("# rst clears the flip-flops asynchronously; its release is synchronized "
                 "outside the cell.\nset_false_path -from [get_ports rst]\n")
    return text


def sta_script(liberty_file: str, verilog_file: str, sdc_file: str) -> str:
    """OpenSTA's script over the three files: the worst setup path, to three digits."""
    return (f"read_liberty {liberty_file}\nread_verilog {verilog_file}\n"
            f"link_design {TOP}\nread_sdc {sdc_file}\n"
            f"report_checks -path_delay max -digits 3\nexit\n")


def static_timing(mapping: LibraryMapping, liberty: str, clock_ns: float,
                  sta: str = "auto") -> Timing | None:
    """The worst path of ``mapping`` (on the library ``liberty``, its text) at a clock of
    ``clock_ns`` ns, by OpenSTA; None with ``sta="none"``, or with ``auto`` where OpenSTA
    is not installed; ``opensta`` where it is not raises :class:`SynthesisError`."""
    if sta not in STA_TOOLS:
        raise SynthesisError(f"--sta is one of {', '.join(STA_TOOLS)}, not {sta!r}")
    if not clock_ns > 0:
        raise SynthesisError(f"The clock period must be positive ns, not {clock_ns!r}")
    tool = find_opensta() if sta != "none" else None
    if tool is None:
        if sta == "opensta":
            raise SynthesisError(f"OpenSTA (command 'sta') is not installed; "
                                 f"{OPENSTA_INSTALL}")
        return None
    unit = time_unit_ns(liberty)
    with tempfile.TemporaryDirectory(prefix="cellsynth-sta-") as scratch:
        folder = Path(scratch)
        (folder / "cells.lib").write_text(liberty)
        (folder / "cell.v").write_text(mapping.verilog)
        (folder / "cell.sdc").write_text(cell_sdc(mapping.netlist_json, clock_ns, unit,
                                                  mapping.asynchronous_reset))
        (folder / "sta.tcl").write_text(sta_script("cells.lib", "cell.v", "cell.sdc"))
        done = subprocess.run([tool, "-no_init", "-exit", "sta.tcl"], cwd=folder,
                              capture_output=True, text=True, timeout=600)
    return _worst_path(done.stdout + done.stderr, clock_ns, unit,
                       _registers(mapping.netlist_json, liberty))


def _worst_path(text: str, clock_ns: float, unit: float, registers: dict[str, str]) -> Timing:
    """The :class:`Timing` of OpenSTA's ``report_checks`` output ``text``."""
    start = re.search(r"^Startpoint: (\S+)", text, re.MULTILINE)
    end = re.search(r"^Endpoint: (\S+)", text, re.MULTILINE)
    arrival = re.search(r"(-?[\d.]+)\s+data arrival time", text)
    slack = re.search(r"(-?[\d.]+)\s+slack \((?:MET|VIOLATED)\)", text)
    version = re.search(r"OpenSTA (\S+)", text)
    if not (start and end and arrival and slack):
        errors = [line for line in text.splitlines() if line.startswith("Error")]
        raise SynthesisError(f"OpenSTA reported no timed path: "
                             f"{errors[0] if errors else text.strip()[-300:]!r}")
    slack_ns = float(slack.group(1)) * unit
    period = clock_ns - slack_ns
    return Timing(f"OpenSTA {version.group(1)}" if version else "OpenSTA", clock_ns,
                  registers.get(start.group(1), start.group(1)),
                  registers.get(end.group(1), end.group(1)), float(arrival.group(1)) * unit,
                  slack_ns, period, 1000.0 / period if period > 0 else float("inf"))


def _registers(netlist_json: str, liberty: str) -> dict[str, str]:
    """Each flip-flop instance of the mapped netlist, named by the register bit it holds
    (the named net its output drives: ``tx_policy[3]``), with the instance beside it."""
    pins = library_pins(liberty)
    module = json.loads(netlist_json)["modules"][TOP]
    names: dict[int, str] = {}
    for name, net in module.get("netnames", {}).items():
        if net.get("hide_name"):
            continue
        for i, bit in enumerate(net["bits"]):
            names.setdefault(bit, name if len(net["bits"]) == 1 else f"{name}[{i}]")
    found = {}
    for instance, cell in module["cells"].items():
        outputs, sequential = pins.get(cell["type"], UNKNOWN_CELL)
        bits = [b for port, bs in cell["connections"].items() if port in outputs for b in bs]
        if sequential and bits and bits[0] in names:
            found[instance] = f"{names[bits[0]]} ({instance})"
    return found
