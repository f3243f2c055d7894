"""``cellsynth budget`` and ``cellsynth compile``: the bit budget and the cell's logic."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cellsynth import compiler, hdl, sim

from ._options import ProgressBar, add_report_options, add_rule, cell_options, count, output_dir

__all__ = ["add_budget", "add_compile"]

#: ``--sta``'s choices (:data:`cellsynth.hdl.STA_TOOLS`, named here so that the parser
#: needs no hardware layer).
STA_CHOICES = ("auto", "opensta", "none")


def positive_ns(text: str) -> float:
    """An argparse type: a clock period in ns, a positive finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a clock period in ns, not {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"a positive clock period in ns, not {text!r}")
    return value


def add_budget(budget: argparse.ArgumentParser) -> None:
    budget.add_argument("maze", metavar="MAZE", help="maze file or bundled maze name")
    budget.add_argument("--max-steps", type=count(1), default=200_000,
                        help="branch decisions to spend enumerating inside cycles "
                             "(default: 200000)")
    add_rule(budget)
    add_report_options(budget)
    budget.set_defaults(handler=run_budget)


def add_compile(compile_: argparse.ArgumentParser) -> None:
    compile_.add_argument("maze", metavar="MAZE", help="maze file or bundled maze name")
    compile_.add_argument("-o", "--output", metavar="DIR", type=output_dir, required=True,
                          help="folder for the RTL, the gate netlist (JSON, Verilog, BLIF), "
                               "the Yosys scripts and log, and the reports")
    compile_.add_argument("--encodings", default=",".join(compiler.ENCODING_NAMES),
                          help="encodings synthesized side by side (default: all three)")
    compile_.add_argument("--no-prove", action="store_true",
                          help="skip the equivalence proof (equivalence: 'not checked')")
    compile_.add_argument("--liberty", metavar="FILE", type=Path, default=None,
                          help="also map the cell onto this standard-cell library (Liberty): "
                               "area, cells, longest path, static timing, power and energy "
                               "per loop, proved equivalent")
    compile_.add_argument("--clock-ns", type=positive_ns, default=None,
                          help="with --liberty: the clock period the SDC sets and the timing "
                               "is reported at (default: 10)")
    compile_.add_argument("--spice", metavar="FILE", type=Path, default=None,
                          help="with --liberty: the library's cells as SPICE subcircuits, "
                               "for exact transistor counts (default: a .sp, .spi or .spice "
                               "file beside the Liberty file, where there is one)")
    compile_.add_argument("--sta", choices=STA_CHOICES, default=None,
                          help="with --liberty: static timing by OpenSTA where installed "
                               "(auto), by OpenSTA or refuse (opensta), or none (default: auto)")
    add_rule(compile_)
    add_report_options(compile_)
    compile_.set_defaults(handler=run_compile)


def run_budget(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth budget``."""
    maze = compiler.load_maze(args.maze)     # (an unknown maze fails before the compiler loads)
    compiled = compiler.compile_maze(maze, max_steps=args.max_steps, **cell_options(args))
    return compiler.budget_report(compiled, args.format), compiler.budget_json(compiled)


def _beside(liberty: Path) -> Path | None:
    """A SPICE netlist of the library's cells beside its Liberty file, as OSU ships them."""
    for suffix in (".sp", ".spi", ".spice"):
        if liberty.with_suffix(suffix).is_file():
            return liberty.with_suffix(suffix)
    return None


def run_compile(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth compile``."""
    encodings = [e.strip() for e in args.encodings.split(",") if e.strip()]
    for encoding in encodings:
        if encoding not in compiler.ENCODING_NAMES:
            raise compiler.CellsynthError(f"Unknown encoding {encoding!r}; expected some of "
                                          f"{', '.join(compiler.ENCODING_NAMES)}")
    if args.liberty is None and (args.clock_ns is not None or args.sta is not None
                                 or args.spice is not None):
        raise compiler.CellsynthError("--clock-ns, --sta and --spice go with --liberty")
    if args.sta == "opensta" and hdl.find_opensta() is None:
        raise compiler.CellsynthError(f"--sta opensta: OpenSTA (command 'sta') is not "
                                      f"installed; {hdl.OPENSTA_INSTALL}")
    # The library is read first, so that an unreadable one costs no synthesis.
    liberty = None if args.liberty is None else compiler.read_input(args.liberty, "Liberty file")
    spice_file = args.spice or (None if args.liberty is None else _beside(args.liberty))
    spice = None if spice_file is None else (
        spice_file.name, compiler.read_input(spice_file, "SPICE file"))
    compiled = compiler.compile_maze(compiler.load_maze(args.maze), **cell_options(args))
    bar = ProgressBar(0, "compile")
    try:
        synthesis, report = hdl.compile_cell(compiled, encodings=encodings,
                                             prove=not args.no_prove, stage=bar.stage)
        mapping = None
        if liberty is not None:
            bar.stage(f"mapping onto {args.liberty.name}")
            mapping = hdl.add_liberty(synthesis, report, liberty, args.liberty.name,
                                      prove=not args.no_prove,
                                      clock_ns=args.clock_ns or hdl.DEFAULT_CLOCK_NS,
                                      sta=args.sta or "auto", spice=spice)
        saif = None
        if mapping is not None and liberty is not None:
            bar.stage("power and energy on a gate-level ensemble of the mapping")
            saif = _energy(compiled, mapping, liberty, args.clock_ns or hdl.DEFAULT_CLOCK_NS,
                           report)
        # The testbench's vectors come from the behavioural model, one layer up from hdl.
        bar.stage("the testbench's vectors")
        bench = hdl.cell_testbench(compiled, sim.cell_test_vectors(compiled))
        bar.stage("writing the files")
        written = hdl.write_artifacts(compiled, synthesis, report, args.output, mapping, bench,
                                      saif)
    finally:
        bar.close()
    text = hdl.compile_report(compiled, report, args.format)
    if args.format == "text":
        text += f"\n\nWrote {', '.join(p.name for p in written)} to {args.output}"
    return text, report


def _energy(compiled: compiler.CompiledMaze, mapping: hdl.LibraryMapping, liberty: str,
            clock_ns: float, report: dict[str, Any]) -> str | None:
    """The mapped cell's power and energy (:func:`cellsynth.sim.mapped_energy`) added to
    ``report``'s ``liberty``, and its activity as SAIF; a note instead where the maze
    cannot count activity or the library has no power data."""
    try:
        activity, _, figures = sim.mapped_energy(compiled, mapping, liberty, clock_ns)
    except (sim.ScenarioError, hdl.SynthesisError) as error:
        # A maze without a path listing, or a library without power data: still mapped.
        report["liberty"]["power_note"] = f"not estimated: {error}"
        return None
    report["liberty"]["power"] = figures
    wires = sim.library_wires(mapping, activity.netlist)
    return sim.saif(activity, wires, clock_ns, hdl.TOP)
