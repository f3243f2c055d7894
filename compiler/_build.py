"""``cellsynth compile``: the cell generated, synthesized, proved and written out.

:func:`build_cell` runs the whole chain for one encoding: the Amaranth cell
from :mod:`cellsynth.hdl`, RTLIL, Yosys synthesis to gates, the equivalence
proof. :func:`write_artifacts` writes SPEC §8's files (``cell.il``,
``cell.v``, ``netlist.json``, ``report.json``) and ``report.md`` for people.
Every file depends only on the maze and the tool versions: compiling twice
gives byte-identical files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

from ._compile import CompiledMaze
from ._errors import CellsynthError
from ._report import budget_json, budget_report
from ._synth import Synthesis, synthesize

__all__ = ["build_cell", "compile_cell", "write_artifacts", "compile_report_md",
           "PACKED_LIMIT"]

#: The packed encoding divides by constants up to Π P_i; past this many policy bits
#: that logic is too large to be worth synthesizing, and the comparison skips it.
PACKED_LIMIT = 24


def build_cell(compiled: CompiledMaze, encoding: str = "fields", *,
               prove: bool = True) -> Synthesis:
    """Generate, synthesize and (with ``prove``) prove the cell in one encoding."""
    # hdl builds on the compiler's data model; import it only when a cell is built.
    from cellsynth.hdl import generate_rtlil, make_cell

    return synthesize(generate_rtlil(make_cell(compiled, encoding)), prove=prove)


def compile_cell(compiled: CompiledMaze, *, encodings: Sequence[str] = ("fields", "packed",
                 "one-hot"), prove: bool = True) -> tuple[Synthesis, dict[str, Any]]:
    """The paper's cell synthesized, plus a report comparing the other ``encodings``."""
    main = build_cell(compiled, "fields", prove=prove)
    compared = []
    for encoding in encodings:
        if encoding == "fields":
            synthesis = main
        elif encoding == "packed" and _packed_bits(compiled) > PACKED_LIMIT:
            compared.append({"encoding": encoding, "skipped": f"the packed word would be "
                             f"{_packed_bits(compiled)} bits, over {PACKED_LIMIT}"})
            continue
        else:
            synthesis = build_cell(compiled, encoding, prove=prove)
        compared.append({"encoding": encoding, **synthesis.netlist.statistics(),
                         "equivalence": synthesis.equivalence})
    report = {"maze": compiled.maze.name, "B": compiled.B, "encoding": "fields",
              **main.report(), "encodings": compared, "budget": budget_json(compiled)}
    return main, report


def _packed_bits(compiled: CompiledMaze) -> int:
    from ._encodings import compare_encodings

    return compare_encodings(compiled)[1].policy_bits


def write_artifacts(compiled: CompiledMaze, synthesis: Synthesis, report: dict[str, Any],
                    out: Path) -> list[Path]:
    """Write the compile artifacts into folder ``out`` (created if needed)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        files = {"cell.il": synthesis.rtlil, "cell.v": synthesis.verilog,
                 "netlist.json": synthesis.netlist_json,
                 "report.json": json.dumps(report, indent=2) + "\n",
                 "report.md": compile_report_md(compiled, report)}
        paths = []
        for name, text in files.items():
            (out / name).write_text(text)
            paths.append(out / name)
        return paths
    except OSError as error:
        raise CellsynthError(f"Cannot write into {str(out)!r}: {error.strerror}") from None


def compile_report_md(compiled: CompiledMaze, report: dict[str, Any]) -> str:
    """``report.md``: the bit budget, the cell's layout and the gate statistics."""
    from cellsynth.hdl import policy_layout

    gates = ", ".join(f"{kind} {n}" for kind, n in report["gates"].items())
    lines = [budget_report(compiled, "markdown"), "",
             "## Register layout", "", "```", policy_layout(compiled), "```", "",
             "## The synthesized cell (paper's encoding)", "",
             "| quantity | value |", "| --- | --: |",
             f"| flip-flops | {report['flip_flops']} |",
             f"| gates | {report['gate_count']} |",
             f"| logic depth | {report['logic_depth']} |",
             f"| transistors (static CMOS estimate) | {report['transistors']} |",
             f"| equivalence RTL = gates | {report['equivalence']} |", "",
             f"Gates by type: {gates}.", "",
             "## Encodings in hardware", "",
             "| encoding | flip-flops | gates | depth | transistors | equivalence |",
             "| --- | --: | --: | --: | --: | --- |"]
    for row in report["encodings"]:
        if "skipped" in row:
            lines.append(f"| {row['encoding']} | – | – | – | – | skipped: {row['skipped']} |")
        else:
            lines.append(f"| {row['encoding']} | {row['flip_flops']} | {row['gate_count']} | "
                         f"{row['logic_depth']} | {row['transistors']} | {row['equivalence']} |")
    lines += ["", f"Synthesized with Yosys {report['yosys']} onto 2-input gates, NOT, MUX and "
              "plain D flip-flops; transistor costs: NOT 2, NAND/NOR 4, AND/OR/ANDNOT/ORNOT 6, "
              "XOR/XNOR/MUX 12, DFF 24."]
    return "\n".join(lines) + "\n"
