"""``cellsynth compile``: the cell generated, synthesized, proved and written out.

:func:`build_cell` runs the whole chain for one encoding: the Amaranth cell
from :mod:`cellsynth.hdl`, RTLIL, Yosys synthesis to gates, the equivalence
proof. :func:`write_artifacts` writes the RTL (``cell.il``, ``cell.v``), the gate
netlist (``netlist.json``, and as gate-level Verilog ``cell_gates.v`` and BLIF
``cell.blif``), the exact Yosys scripts (``synth.ys``, ``equiv.ys``) and their log
(``yosys.log``), ``report.json`` and ``report.md`` (docs/cell.md).
Every file depends only on the maze and the tool versions: compiling twice
gives byte-identical files.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from cellsynth.compiler import (
    SCHEMA_VERSION,
    CellsynthError,
    CompiledMaze,
    budget_json,
    budget_report,
    check_format,
    encoding_of,
    format_table,
    si,
)

from ._cell import policy_layout
from ._cell_encodings import make_cell
from ._emit import generate_rtlil
from ._errors import EquivalenceError, SynthesisError
from ._exact import MAX_EXACT_INPUTS, exact_report
from ._liberty import LIBERTY_EQUIV_SCRIPT, LIBERTY_SCRIPT, LibraryMapping, map_to_liberty
from ._netlist import Netlist, parse_netlist
from ._spice import library_transistors
from ._synth import PROVE_SCRIPT, SYNTH_SCRIPT, Synthesis, prove_equivalent, synthesize
from ._timing import (
    DEFAULT_CLOCK_NS,
    OPENSTA_INSTALL,
    cell_sdc,
    sta_script,
    static_timing,
    time_unit_ns,
)

__all__ = ["build_cell", "synthesized_netlist", "clear_caches", "prove_netlist", "compile_cell",
           "write_artifacts",
           "compile_report", "add_liberty", "PACKED_LIMIT", "ONE_HOT_LIMIT"]

#: The packed encoding divides by constants up to Π P_i; past this many policy bits
#: that logic is too large to be worth synthesizing, and the comparison skips it.
PACKED_LIMIT = 24
#: One-hot stores one flip-flop per branch; past this many the comparison is skipped (a
#: 4 096-way intersection alone would need 4 096).
ONE_HOT_LIMIT = 1024


def build_cell(compiled: CompiledMaze, encoding: str = "fields", *,
               prove: bool = True, cmos: bool = True) -> Synthesis:
    """Generate, synthesize and (with ``prove``) prove the cell in one encoding (with
    ``cmos``, also its CMOS complex-gate mapping)."""
    return synthesize(generate_rtlil(make_cell(compiled, encoding)), prove=prove, cmos=cmos)


@functools.lru_cache(maxsize=16)
def synthesized_netlist(compiled: CompiledMaze) -> Netlist:
    """The proved gate netlist of ``compiled``'s cell, synthesized once per maze and process.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> synthesized_netlist(compile_maze(load_maze("two-path"))).statistics()["flip_flops"]
    2
    """
    return build_cell(compiled, cmos=False).netlist


def clear_caches() -> None:
    """Forget the netlists :func:`synthesized_netlist` has kept (each is synthesized again,
    the same, when next asked for)."""
    synthesized_netlist.cache_clear()


def prove_netlist(compiled: CompiledMaze, netlist_json: str) -> None:
    """Prove a gate netlist given as Yosys JSON (a file a user passes, maybe hand-edited or
    stale) equivalent to ``compiled``'s cell, or raise :class:`EquivalenceError` saying so."""
    parse_netlist(netlist_json)          # malformed text: a one-line SynthesisError first
    try:
        prove_equivalent(generate_rtlil(make_cell(compiled)), netlist_json)
    except EquivalenceError as error:
        raise EquivalenceError(f"The netlist is not the cell of maze {compiled.maze.name!r}"
                               f"{_reset_hint(compiled, netlist_json)}: {error}") from None


def _reset_hint(compiled: CompiledMaze, netlist_json: str) -> str:
    """Where a netlist that is not ``compiled``'s cell is that cell under another
    ``--reset``, the option that says so (its flip-flops tell: a clear, or not)."""
    cleared = any(f.clear is not None for f in parse_netlist(netlist_json).flops)
    for style in ("async",) if cleared else ("none", "sync"):
        if style == compiled.reset_style or (style == "none" and compiled.charge):
            continue
        try:
            prove_equivalent(generate_rtlil(make_cell(compiled.with_reset(style))),
                             netlist_json)
        except EquivalenceError:
            continue
        return f" with its reset (it is the cell under --reset {style}: give that option)"
    return ""


def compile_cell(compiled: CompiledMaze, *, encodings: Sequence[str] = ("fields", "packed",
                 "one-hot"), prove: bool = True,
                 stage: Callable[[str], None] | None = None) -> tuple[Synthesis, dict[str, Any]]:
    """The paper's cell synthesized, plus a report comparing the other ``encodings``;
    ``stage`` is told each step as it begins (for progress)."""
    say = stage or (lambda name: None)
    say("synthesizing and proving the fields encoding" if prove else
        "synthesizing the fields encoding")
    main = build_cell(compiled, "fields", prove=prove)
    compared = []
    for encoding in encodings:
        if encoding != "fields" and _too_large(compiled, encoding) is None:
            say(f"synthesizing the {encoding} encoding")
        if encoding == "fields":
            synthesis = main
        elif (why := _too_large(compiled, encoding)) is not None:
            compared.append({"encoding": encoding, "skipped": why})
            continue
        else:
            synthesis = build_cell(compiled, encoding, prove=prove, cmos=False)
        compared.append({"encoding": encoding, **synthesis.netlist.statistics(),
                         "equivalence": synthesis.equivalence})
    say("exact lower bounds per output cone")
    report = {"schema_version": SCHEMA_VERSION, "maze": compiled.maze.name, "B": compiled.B,
              "rule": compiled.rule, "charge": compiled.charge, "timer": compiled.timer,
              "rerandomize": compiled.rerandomize, "reset": compiled.reset_style,
              "encoding": "fields",
              **main.report(),
              "exact": exact_report(main.netlist),
              "encodings": compared, "budget": budget_json(compiled)}
    return main, report


def _too_large(compiled: CompiledMaze, encoding: str) -> str | None:
    """Why a comparison encoding is not synthesized, estimated before any Yosys run: the
    packed word's dividers grow with its width, one-hot's flip-flops with Σ P_i."""
    if encoding == "packed" and compiled.rerandomize:
        return "a packed word has no fields for a fresh code to replace (rerandomize)"
    bits = encoding_of(compiled, encoding).policy_bits
    limit = {"packed": PACKED_LIMIT, "one-hot": ONE_HOT_LIMIT}.get(encoding)
    if limit is None or bits <= limit:
        return None
    return f"the {encoding} word would be {bits} bits, over {limit}"


def add_liberty(synthesis: Synthesis, report: dict[str, Any], liberty: str, file: str, *,
                prove: bool = True, clock_ns: float = DEFAULT_CLOCK_NS, sta: str = "auto",
                spice: tuple[str, str] | None = None) -> LibraryMapping:
    """Map the synthesized cell onto the Liberty library ``liberty`` (text, read from
    ``file``), write its constraints at ``clock_ns`` (:func:`cell_sdc`) and time it
    (:func:`static_timing`, with ``sta``), count its transistors from the library's SPICE
    subcircuits where given (``spice``: file name and text), and add the figures to
    ``report`` as ``liberty`` (``timing`` and ``transistors`` None where not known)."""
    mapping = map_to_liberty(synthesis.rtlil, liberty, prove=prove)
    note = None
    try:
        timing = static_timing(mapping, liberty, clock_ns, sta)
    except SynthesisError as error:
        if sta == "opensta":
            raise
        # A library without timing data (no tables, no thresholds) still maps and proves.
        timing, note = None, f"OpenSTA could not time the library: {error}"
    mapping = replace(mapping, sdc=cell_sdc(mapping.netlist_json, clock_ns,
                                            time_unit_ns(liberty), mapping.asynchronous_reset))
    spice_file, transistors = None, None
    if spice is not None:
        transistors = library_transistors(mapping.cells, spice[1])
        spice_file = None if transistors is None else spice[0]
    report["liberty"] = {"file": file, **mapping.report(),
                         "transistors": transistors, "transistors_from": spice_file,
                         "clock_ns": clock_ns,
                         "timing": None if timing is None else timing.report(),
                         **({} if timing else {"timing_note": note or _untimed(sta)})}
    return mapping


def _untimed(sta: str) -> str:
    return ("not asked for (--sta none)" if sta == "none" else
            f"OpenSTA is not installed ({OPENSTA_INSTALL})")


def write_artifacts(compiled: CompiledMaze, synthesis: Synthesis, report: dict[str, Any],
                    out: Path, mapping: LibraryMapping | None = None,
                    testbench: str | None = None, activity: str | None = None) -> list[Path]:
    """Write the compile artifacts into folder ``out`` (created if needed); with a
    ``mapping`` onto a Liberty library also ``cell_<library>.v``, its JSON and scripts;
    with a ``testbench`` (:func:`cell_testbench`'s text) ``cell_tb.v``; with an
    ``activity`` (a SAIF text) ``activity.saif``."""
    files = {"cell.il": synthesis.rtlil, "cell.v": synthesis.verilog,
             "netlist.json": synthesis.netlist_json, "cell_gates.v": synthesis.gates_verilog,
             "cell.blif": synthesis.blif,
             **({"cell_cmos.v": synthesis.cmos_verilog, "cmos.json": synthesis.cmos_json}
                if synthesis.cmos_verilog else {}),
             "synth.ys": SYNTH_SCRIPT, "equiv.ys": PROVE_SCRIPT,
             "report.json": json.dumps(report, indent=2) + "\n",
             "report.md": compile_report(compiled, report, "markdown") + "\n",
             "yosys.log": _stable_log(synthesis.log + (mapping.log if mapping else ""))}
    if testbench is not None:
        files["cell_tb.v"] = testbench
    if activity is not None:
        files["activity.saif"] = activity
    if mapping is not None:
        name = f"cell_{mapping.library}"
        # The scripts as they rerun in this folder, the library beside them as cells.lib.
        files.update({f"{name}.v": mapping.verilog, f"{name}.json": mapping.netlist_json,
                      f"{name}_gates.json": mapping.gates_json,
                      "liberty.ys": LIBERTY_SCRIPT,
                      "liberty_equiv.ys": LIBERTY_EQUIV_SCRIPT.replace("mapped.json",
                                                                       f"{name}.json"),
                      "cell.sdc": mapping.sdc,
                      "sta.tcl": sta_script("cells.lib", f"{name}.v", "cell.sdc")})
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            (out / name).write_text(text)
    except OSError as error:
        raise CellsynthError(f"Cannot write into {str(out)!r}: {error.strerror}") from None
    return [out / name for name in files]


def _candidates_section(report: dict[str, Any]) -> list[str]:
    rows = [(c["script"], str(c["gate_count"]), str(c["transistors"]),
             "kept" if c["chosen"] else "") for c in report.get("abc_candidates", [])]
    if not rows:
        return []
    return ["## The logic search", "", "Every ABC script below mapped the same logic; the "
            "smallest proved netlist is kept.", "",
            format_table(("ABC script", "gates", "transistors", ""), rows, True, "lrrl"), ""]


def _exact_section(report: dict[str, Any]) -> list[str]:
    cones = report.get("exact")
    if not cones:
        return []
    rows = [(c["output"], str(c["inputs"]), "-" if c.get("essential") is None
             else str(c["essential"]), str(c["netlist"]),
             "-" if c["bound"] is None else ("" if c["exact"] else ">= ") + str(c["bound"]),
             "-" if c["gap"] is None else str(c["gap"]),
             "yes" if c.get("minimal") else "not proved") for c in cones]
    return ["## How far from minimal", "", "Per output of the logic: its inputs (and those it "
            "depends on), its gates in the netlist as two-input gates (MUX 3, NOT 0), and the "
            "fewest two-input gates that can compute it: the larger of SAT-based exact "
            f"synthesis's bound (cones of up to {MAX_EXACT_INPUTS} inputs) and the inputs' (m "
            "inputs need m - 1 gates); `>=`: a lower bound, not known to be reached; `-`: too "
            "many inputs to tabulate. Minimal only where the bound meets the netlist. Cones "
            "share gates, so the rows do not add up to the cell.", "",
            format_table(("output", "inputs", "depends on", "netlist", "least gates", "gap",
                          "minimal"), rows, True, "lrrrrrl"), ""]


def _cmos_section(report: dict[str, Any]) -> list[str]:
    cmos = report.get("cmos")
    if not cmos:
        return []
    gates = ", ".join(f"{kind} {n}" for kind, n in cmos["gates"].items())
    sets = ", ".join(f"{name} {t}" for name, t in cmos["sets"].items())
    return ["## In CMOS complex gates", "", f"For a designer with no cell library: the same "
            f"logic mapped onto static-CMOS gates (Yosys' `abc -g {cmos['set']}`, ABC script "
            f"{cmos.get('script', 'default')!r}), "
            f"{cmos['gate_count']} gates ({gates}) and the flip-flops, "
            f"{cmos['transistors']} transistors by `stat -tech cmos` (gate sets: {sets}); "
            f"equivalence {cmos['equivalence']}. Netlist: `cell_cmos.v`.", ""]


def _liberty_section(report: dict[str, Any]) -> list[str]:
    lib = report.get("liberty")
    if lib is None:
        return []
    cells = ", ".join(f"{name} {n}" for name, n in lib["cells"].items())
    return [f"## In library {lib['library']!r} ({lib['file']})", "",
            format_table(("quantity", "value"), [
                ("area (library units, µm² by convention)", f"{lib['area']:g}"),
                ("of which sequential", f"{lib['sequential_area']:g}"),
                ("library cells", str(lib["cell_count"])),
                ("transistors" + (f" ({lib['transistors_from']})" if lib.get("transistors")
                                  is not None else ""),
                 "unknown: no SPICE netlist of the cells" if lib.get("transistors") is None
                 else str(lib["transistors"])),
                ("longest path (library cells)", str(lib["depth"])),
                *_timing_rows(lib), *_power_rows(lib),
                ("equivalence RTL = mapped cells", lib["equivalence"])], True, "lr"),
            "", f"Cells: {cells}. Netlist: `cell_{lib['library']}.v`; constraints `cell.sdc`, "
            f"timing script `sta.tcl` (the library beside it as `cells.lib`).", ""]


def _power_rows(lib: dict[str, Any]) -> list[tuple[str, str]]:
    power = lib.get("power")
    if power is None:
        return [("power and energy", lib["power_note"])] if "power_note" in lib else []
    run = power["run"]
    at = (f"at {power['clock_ns']:g} ns, {power['supply_v']:g} V ({run['cells']} cells x "
          f"{run['loops']} loops, seed {run['seed']})")
    return [(f"power {at}", f"switching {si(power['switching_w'], 'W')}, internal "
                            f"{si(power['internal_w'], 'W')}, leakage "
                            f"{si(power['leakage_w'], 'W')}"),
            ("energy per cell per loop", si(power["per_cell_loop_j"], "J")),
            ("energy per detection", si(power["per_detection_j"], "J"))]


def _timing_rows(lib: dict[str, Any]) -> list[tuple[str, str]]:
    timing = lib.get("timing")
    if timing is None:
        return [("static timing", lib.get("timing_note", "not run"))]
    return [(f"worst path at {lib['clock_ns']:g} ns ({timing['tool']})",
             f"{timing['startpoint']} -> {timing['endpoint']}, {timing['arrival_ns']:.3f} ns"),
            ("slack at the clock", f"{timing['slack_ns']:.3f} ns"),
            ("least period, highest clock",
             f"{timing['min_period_ns']:.3f} ns, {timing['max_mhz']:.0f} MHz")]


def _stable_log(log: str) -> str:
    # Yosys ends each log with CPU times and a hash over them; dropping those lines keeps
    # the compile output byte-identical from run to run.
    return "".join(line for line in log.splitlines(keepends=True)
                   if not line.startswith(("End of script.", "CPU:", "Time spent")))


def _encoding_rows(report: dict[str, Any]) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for row in report["encodings"]:
        if "skipped" in row:
            rows.append((row["encoding"], "-", "-", "-", "-", f"skipped: {row['skipped']}"))
        else:
            rows.append((row["encoding"], str(row["flip_flops"]), str(row["gate_count"]),
                         str(row["logic_depth"]), str(row["transistors"]), row["equivalence"]))
    return rows


_ENCODING_HEADERS = ("encoding", "flip-flops", "gates", "depth", "transistors", "equivalence")

#: How a report says each reset style (docs/cell.md, "Reset").
_RESET_NOTE = {"sync": "synchronous reset", "async": "asynchronous clear",
               "none": "policy flip-flops without reset"}


def compile_report(compiled: CompiledMaze, report: dict[str, Any], format: str = "text") -> str:
    """The ``cellsynth compile`` report: a summary (``text``), ``report.md`` (``markdown``:
    the bit budget, the register layout and the gate statistics) or ``json``."""
    if check_format(format) == "json":
        return json.dumps(report, indent=2)
    encodings = format_table(_ENCODING_HEADERS, _encoding_rows(report), format == "markdown",
                             "lrrrrl")
    if format == "text":
        text = (f"Cell for maze {report['maze']!r}: B = {report['B']}, "
                f"{report['flip_flops']} flip-flops ({_RESET_NOTE[report['reset']]}), "
                f"{report['gate_count']} gates, equivalence {report['equivalence']}\n\n"
                f"{encodings}")
        if "liberty" in report:
            lib = report["liberty"]
            text += (f"\n\nIn library {lib['library']!r}: area {lib['area']:g} "
                     f"({lib['sequential_area']:g} sequential), {lib['cell_count']} cells"
                     + (f" ({lib['transistors']} transistors)" if lib.get("transistors")
                        is not None else "") + ", "
                     f"longest path {lib['depth']} cells, equivalence {lib['equivalence']}")
            timing = lib.get("timing")
            text += (f"; static timing: {lib.get('timing_note', 'not run')}" if timing is None
                     else f"; least period {timing['min_period_ns']:.3f} ns "
                          f"({timing['max_mhz']:.0f} MHz), worst path {timing['startpoint']} "
                          f"-> {timing['endpoint']} ({timing['tool']})")
            power = lib.get("power")
            if power is not None:
                text += (f"; energy {si(power['per_cell_loop_j'], 'J')} per cell per loop, "
                         f"{si(power['per_detection_j'], 'J')} per detection at "
                         f"{power['clock_ns']:g} ns")
        return text
    gates = ", ".join(f"{kind} {n}" for kind, n in report["gates"].items())
    cell = format_table(("quantity", "value"), [
        ("flip-flops", str(report["flip_flops"])),
        ("reset (--reset)", f"{report['reset']}: {_RESET_NOTE[report['reset']]}"),
        ("gates", str(report["gate_count"])),
        ("logic depth", str(report["logic_depth"])),
        ("transistors (Yosys stat -tech cmos)", str(report["transistors"])),
        ("equivalence RTL = gates", report["equivalence"])], True, "lr")
    return "\n".join([
        budget_report(compiled, "markdown"), "", "## Register layout", "", "```",
        policy_layout(compiled), "```", "", "## The synthesized cell (paper's encoding)", "",
        cell, "", f"Gates by type: {gates}.", "", *_candidates_section(report),
        *_exact_section(report), *_cmos_section(report),
        *_liberty_section(report),
        "## Encodings in hardware", "", encodings,
        "", f"Synthesized with Yosys {report['yosys']} onto 2-input gates, NOT, MUX and "
        "D flip-flops (with a clear under --reset async); transistors as Yosys' `stat -tech "
        "cmos` counts them: NOT 2, NAND/NOR 4, AND/OR/ANDNOT/ORNOT 6, XOR/XNOR/MUX 12, DFF 16 "
        "(a flip-flop with a clear 20, which Yosys does not count)."])
