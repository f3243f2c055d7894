"""The names this package exports and the modules they come from, for type checkers
and for the package's lazy loading (``__init__.py``)."""

from ._artifacts import (
    ONE_HOT_LIMIT,
    PACKED_LIMIT,
    add_liberty,
    build_cell,
    clear_caches,
    compile_cell,
    compile_report,
    prove_netlist,
    synthesized_netlist,
    write_artifacts,
)
from ._cell import (
    INPUTS,
    OPTIONAL_PORTS,
    PORTS,
    Cell,
    cell_ports,
    cell_signature,
    link_signature,
    policy_layout,
    port_widths,
)
from ._cell_encodings import ENCODINGS, OneHotCell, PackedCell, make_cell
from ._emit import TOP, generate_rtlil, generate_verilog
from ._errors import EquivalenceError, SynthesisError
from ._exact import (
    CONFLICT_BUDGET,
    MAX_EXACT_INPUTS,
    Cone,
    essential_inputs,
    exact_minimum,
    exact_report,
    output_cones,
)
from ._liberty import (
    LIBERTY_EQUIV_SCRIPT,
    LIBERTY_SCRIPT,
    LibraryMapping,
    liberty_name,
    library_pins,
    map_to_liberty,
    mapped_depth,
)
from ._netlist import GATE_INPUTS, TRANSISTORS, Flop, Gate, Netlist, parse_netlist, read_netlist
from ._power import Power, cell_power, mapped_nets, mapped_wires
from ._spice import library_transistors, subckt_transistors
from ._synth import (
    ABC_SCRIPTS,
    CMOS_SETS,
    EQUIV_SCRIPT,
    PROVE_SCRIPT,
    SYNTH_SCRIPT,
    Synthesis,
    prove_equivalent,
    synthesize,
    yosys_transistors,
)
from ._testbench import TESTBENCH_TOP, Vector, cell_testbench
from ._timing import (
    DEFAULT_CLOCK_NS,
    OPENSTA_INSTALL,
    STA_TOOLS,
    Timing,
    cell_sdc,
    find_opensta,
    sta_script,
    static_timing,
    time_unit_ns,
)
from ._yosys import MIN_YOSYS, find_verilator, run_yosys, yosys_prepared, yosys_version

__all__ = [
    # errors
    "SynthesisError", "EquivalenceError",
    # the cell
    "Cell", "PackedCell", "OneHotCell", "ENCODINGS", "make_cell", "PORTS", "INPUTS",
    "OPTIONAL_PORTS", "cell_ports",
    "cell_signature", "link_signature", "policy_layout", "port_widths",
    # text forms
    "TOP", "generate_rtlil", "generate_verilog",
    # synthesis, the netlist IR and the proof
    "Synthesis", "synthesize", "prove_equivalent", "yosys_transistors", "SYNTH_SCRIPT",
    "ABC_SCRIPTS", "PROVE_SCRIPT", "CMOS_SETS",
    "EQUIV_SCRIPT",
    "clear_caches",
    "Netlist", "Gate", "Flop", "parse_netlist", "read_netlist", "GATE_INPUTS", "TRANSISTORS",
    "run_yosys", "yosys_version", "yosys_prepared", "find_verilator", "MIN_YOSYS",
    # compile artifacts
    "build_cell", "synthesized_netlist", "prove_netlist", "compile_cell", "compile_report",
    "write_artifacts",
    "PACKED_LIMIT", "ONE_HOT_LIMIT",
    # how far from minimal
    "Cone", "output_cones", "exact_minimum", "exact_report", "essential_inputs",
    "MAX_EXACT_INPUTS",
    "CONFLICT_BUDGET",
    # the testbench
    "Vector", "cell_testbench", "TESTBENCH_TOP",
    # standard-cell libraries
    "LibraryMapping", "map_to_liberty", "liberty_name", "LIBERTY_SCRIPT", "LIBERTY_EQUIV_SCRIPT",
    "add_liberty", "library_pins", "mapped_depth",
    # power and energy
    "Power", "cell_power", "mapped_nets", "mapped_wires",
    # static timing
    "Timing", "cell_sdc", "sta_script", "static_timing", "find_opensta", "time_unit_ns",
    "STA_TOOLS", "OPENSTA_INSTALL", "DEFAULT_CLOCK_NS",
    # transistors from a library's SPICE
    "subckt_transistors", "library_transistors",
]
